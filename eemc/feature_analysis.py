"""Feature analysis of the LMA dataset, as the thesis did it (§4.2.1, §5.3).

Pearson correlation of every LMA feature with the Pleasure, Arousal and
Dominance labels and with every other feature, over the labelled feature sets
of the dataset (:mod:`eemc.dataset`), saved as a table and a heat-map image.
"""
from __future__ import annotations

import os
from typing import NamedTuple, Sequence

import numpy as np

from eemc.files import atomic_path, atomic_write
from eemc.lma import FEATURE_NAMES

PAD_COLUMNS = ("P", "A", "D")
REDUNDANT_ABOVE = 0.9
"""|r| between two features above which the summary calls them redundant."""


class FeatureAnalysis(NamedTuple):
    correlations: object
    """DataFrame (28, 28): Pearson r between the 25 features and P, A, D."""
    summary: object
    """DataFrame, one row per feature: r with P, A, D, mean, std."""
    redundant_pairs: list[tuple[str, str, float]]
    """Feature pairs with |r| > :data:`REDUNDANT_ABOVE`, strongest first."""
    num_rows: int


def analyse_features(frame) -> FeatureAnalysis:
    """Correlations of a dataset table (labelled rows only are used)."""
    labelled = frame[frame["emotion"] != ""]
    columns = list(FEATURE_NAMES) + list(PAD_COLUMNS)
    values = labelled[columns].astype(float)
    correlations = values.corr(method="pearson")
    summary = correlations.loc[list(FEATURE_NAMES), list(PAD_COLUMNS)].copy()
    summary["mean"] = values[list(FEATURE_NAMES)].mean()
    summary["std"] = values[list(FEATURE_NAMES)].std()
    pairs = []
    for i, a in enumerate(FEATURE_NAMES):
        for b in FEATURE_NAMES[i + 1:]:
            r = float(correlations.loc[a, b])
            if abs(r) > REDUNDANT_ABOVE:
                pairs.append((a, b, r))
    pairs.sort(key=lambda item: -abs(item[2]))
    return FeatureAnalysis(correlations, summary, pairs, int(len(labelled)))


def save_correlation_table(analysis: FeatureAnalysis, path: str | os.PathLike) -> None:
    with atomic_write(path) as handle:
        analysis.correlations.to_csv(handle, float_format="%.4f")


def plot_correlations(analysis: FeatureAnalysis, path: str | os.PathLike,
                      title: str = "LMA features and PAD: Pearson correlation") -> None:
    """A heat map (PNG) of the correlation table; no display needed."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    corr = analysis.correlations
    labels = [f"f{i + 1} {name}" for i, name in enumerate(FEATURE_NAMES)] + list(PAD_COLUMNS)
    figure, axes = plt.subplots(figsize=(14, 12), dpi=100)
    image = axes.imshow(corr.to_numpy(), cmap="RdBu_r", vmin=-1.0, vmax=1.0)
    axes.set_xticks(range(len(labels)), labels, rotation=90, fontsize=8)
    axes.set_yticks(range(len(labels)), labels, fontsize=8)
    for i in range(len(labels)):
        for j in range(len(labels)):
            value = corr.iat[i, j]
            if np.isfinite(value):
                axes.text(j, i, f"{value:.2f}".replace("0.", "."), ha="center", va="center",
                          fontsize=5, color="white" if abs(value) > 0.6 else "black")
    axes.set_title(f"{title} ({analysis.num_rows} labelled feature sets)")
    figure.colorbar(image, ax=axes, fraction=0.04)
    figure.tight_layout()
    with atomic_path(path) as tmp:
        figure.savefig(tmp, format="png")
    plt.close(figure)


def analyse_dataset_file(dataset: str | os.PathLike, table: str | os.PathLike,
                         image: str | os.PathLike, contents: Sequence[str] | None = None
                         ) -> FeatureAnalysis:
    """Read a dataset file, write its correlation table (CSV) and heat map (PNG)."""
    from eemc.dataset import read_dataset

    frame = read_dataset(dataset, labelled_only=True, contents=contents)
    analysis = analyse_features(frame)
    save_correlation_table(analysis, table)
    plot_correlations(analysis, image)
    return analysis


def format_summary(analysis: FeatureAnalysis) -> str:
    """A plain-text report: r with P, A, D per feature, and the redundant pairs."""
    lines = [f"{'feature':40s} {'r(P)':>7s} {'r(A)':>7s} {'r(D)':>7s} {'mean':>9s} {'std':>9s}"]
    for name, row in analysis.summary.iterrows():
        lines.append(f"{name:40s} {row['P']:7.3f} {row['A']:7.3f} {row['D']:7.3f} "
                     f"{row['mean']:9.4g} {row['std']:9.4g}")
    lines.append(f"feature pairs with |r| > {REDUNDANT_ABOVE}:")
    lines += [f"  {a} ~ {b}: {r:.3f}" for a, b, r in analysis.redundant_pairs] or ["  none"]
    return "\n".join(lines)
