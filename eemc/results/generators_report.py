"""The generators' training report: ``docs/generators_results.md``, its JSON report and
the figures (thesis §5.4).

Written from a :class:`eemc.generator_training.GeneratorTrainingResult` by
:func:`write_generators_report`; ``python -m eemc train generators`` trains, then calls it.
"""
from __future__ import annotations

import os
from pathlib import Path
from typing import Callable, Mapping, Sequence

import numpy as np

from eemc import generators as gen
from eemc import reports
from eemc.classifier import PAD_NAMES
from eemc.generator_training import GeneratorTrainingResult
from eemc.lma import FEATURE_NAMES, FEATURE_SET_UNITS, FEATURE_SETS

THESIS_ROUND_TRIP_MAE: dict[str, tuple[float, float, float]] = {
    "direct": (0.20, 0.30, 0.18), "ae": (0.19, 0.24, 0.14)}
"""Thesis §5.4.1 / §5.4.2: MAE (P, A, D) of the classifier's PAD of generated features."""
THESIS_RECONSTRUCTION_MAE = 0.17
"""Thesis §5.4.2: the autoencoder's mean absolute reconstruction error on its test set."""
ROUND_TRIP_TARGET = 0.10
"""Issue 5: round-trip MAE of the better method on each coordinate."""

FIGURE_FILES = {
    "feature_errors": "generators_feature_mae.png",
    "round_trip": "generators_round_trip.png",
    "autoencoder_curves": "generators_ae_validation.png",
}
"""Figure -> file name under ``docs/figures``."""
REPORT_FILE = "generators_report.json"
RESULTS_FILE = "generators_results.md"


def write_generators_report(result: GeneratorTrainingResult, docs_dir: str | os.PathLike,
                            log: Callable[[str], None] | None = None) -> None:
    """The figures under ``docs_dir/figures``, the JSON report and the results table under ``docs_dir``."""
    docs_dir = Path(docs_dir)
    figures = docs_dir / "figures"
    report, data = result.report, result.plan.data
    plot_feature_errors(report, figures / FIGURE_FILES["feature_errors"])
    plot_round_trip(report, result.recovered, data.relabelled[data.is_test], figures / FIGURE_FILES["round_trip"],
                    result.plan.seeds["figures"])
    if "ae" in report["methods"]:
        plot_autoencoder_curves(report["methods"]["ae"]["candidates_curves"],
                                figures / FIGURE_FILES["autoencoder_curves"])
    reports.write_report(docs_dir, report, REPORT_FILE, RESULTS_FILE, results_markdown, log)


def feature_names_of(report: Mapping) -> tuple[str, ...]:
    """The generators' F features, in order: the report's ``dataset.feature_names`` (reports
    written before it was recorded: the order of the first method's per-feature errors)."""
    names = report["dataset"].get("feature_names")
    if names:
        return tuple(names)
    first = next(iter(report["methods"].values()))
    return tuple(first["metrics"]["features"]["per_feature"])


# ---------------------------------------------------------------------------
# Figures
# ---------------------------------------------------------------------------

def plot_feature_errors(report: Mapping, path: str | os.PathLike) -> None:
    """Per-feature held-out MAE (standardised units) of each method, and the AE reconstruction."""
    plt = reports.pyplot()
    names = feature_names_of(report)
    methods = [m for m in ("direct", "ae") if m in report["methods"]]
    series = [(f"{gen.METHOD_NAMES[m]}: generated from PAD", [report["methods"][m]["metrics"]["features"]
                                                               ["per_feature"][n]["mae"] for n in names])
              for m in methods]
    if "ae" in report["methods"]:
        recon = report["methods"]["ae"]["metrics"]["reconstruction"]["per_feature"]
        series.append(("AutoEncoder: reconstruction of the real features", [recon[n] for n in names]))
    # 12 inches hold the thesis's 25 features' labels; more features get more width.
    figure, axis = plt.subplots(figsize=(max(12.0, 0.48 * len(names)), 5.5), constrained_layout=True)
    width = 0.8 / max(1, len(series))
    positions = np.arange(len(names))
    for i, (label, values) in enumerate(series):
        axis.bar(positions + (i - (len(series) - 1) / 2) * width, values, width, label=label)
    axis.set_xticks(positions, [f"f{i + 1} {name}" for i, name in enumerate(names)], rotation=70,
                    ha="right", fontsize=8)
    axis.set_ylabel("MAE on held-out clips (standardised units)")
    axis.set_title("PAD -> LMA: per-feature error on the held-out clips")
    axis.legend()
    axis.grid(axis="y", alpha=0.3)
    reports.save_figure(figure, path)


def plot_round_trip(report: Mapping, recovered: Mapping[str, np.ndarray], requested: np.ndarray,
                    path: str | os.PathLike, seed: int, num_points: int = 1500) -> None:
    """Requested vs recovered PAD (classifier of the generated features), per method and coordinate."""
    plt = reports.pyplot()
    methods = [m for m in ("direct", "ae") if m in recovered]
    rows = np.random.default_rng(seed).permutation(requested.shape[0])[:num_points]
    figure, axes = plt.subplots(len(methods), 3, figsize=(12, 4 * len(methods)), squeeze=False,
                                constrained_layout=True)
    for row, method in enumerate(methods):
        metrics = report["methods"][method]["metrics"]
        labels = metrics["round_trip_labels"]["emotions"]
        for column, name in enumerate(PAD_NAMES):
            axis = axes[row, column]
            axis.scatter(requested[rows, column], recovered[method][rows, column], s=4, alpha=0.35,
                         label="held-out rows (relabelled PAD)")
            axis.scatter([e["pad"][column] for e in labels], [e["recovered"][column] for e in labels], s=40,
                         marker="x", color="black", label="Table 5.1 label PADs")
            axis.plot([-1, 1], [-1, 1], color="grey", lw=1)
            axis.set_xlim(-1, 1)
            axis.set_ylim(-1, 1)
            axis.set_aspect("equal")
            axis.grid(alpha=0.3)
            mae = metrics["round_trip_heldout"][f"mae_{name}"]
            axis.set_title(f"{gen.METHOD_NAMES[method]}, {name}\nMAE held-out rows {mae:.3f}, "
                           f"label PADs {metrics['round_trip_labels'][f'mae_{name}']:.3f}", fontsize=10)
            axis.set_xlabel(f"requested {name}")
            axis.set_ylabel(f"classifier's {name} of the generated features")
    axes[0, 0].legend(fontsize=8, loc="upper left")
    reports.save_figure(figure, path, dpi=100)


def plot_autoencoder_curves(candidates: Sequence[Mapping], path: str | os.PathLike) -> None:
    """Validation loss per epoch of every candidate architecture."""
    plt = reports.pyplot()
    figure, axis = plt.subplots(figsize=(8, 4.5), constrained_layout=True)
    for candidate in candidates:
        axis.plot(np.arange(1, len(candidate["curve"]["val_loss"]) + 1), candidate["curve"]["val_loss"],
                  label=f"{candidate['name']} (best {candidate['val_loss']:.4f})")
    axis.set_xlabel("epoch")
    axis.set_ylabel("validation reconstruction loss")
    axis.set_yscale("log")
    axis.grid(alpha=0.3)
    axis.legend(fontsize=8)
    axis.set_title("Autoencoder candidates (validation clips, standardised features)")
    reports.save_figure(figure, path)


# ---------------------------------------------------------------------------
# Results table (Markdown)
# ---------------------------------------------------------------------------

def results_markdown(report: Mapping) -> str:
    """The tables of docs/generators_results.md from a training report."""
    methods = [m for m in ("direct", "ae") if m in report["methods"]]
    lines = ["# PAD -> LMA generator results (generated by `python -m eemc train generators`)", ""]
    if report.get("command"):
        lines += [f"Command: `{report['command']}`", ""]
    lines += _round_trip_section(report, methods)
    if "ae" in methods:
        lines += _architecture_section(report)
    lines += _feature_section(report, methods) + _label_section(report, methods)
    lines += _ablation_section(report, methods) + _search_section(report, methods)
    lines += ["", "## Timings (seconds) and model sizes", "",
              ", ".join(f"{key.replace('_seconds', '')} {value}" for key, value in report["timings"].items()), "",
              ", ".join(f"{gen.METHOD_NAMES[m]} {report['methods'][m]['model_bytes'] / 1e6:.2f} MB" for m in methods), ""]
    return "\n".join(lines) + "\n"


def _triple(values: Mapping, kind: str = "mae") -> str:
    """"P / A / D" of ``values[f"{kind}_{coordinate}"]``."""
    return " / ".join(f"{values[f'{kind}_{name}']:.3f}" for name in PAD_NAMES)


def _round_trip_section(report: Mapping, methods: Sequence[str]) -> list[str]:
    dataset, baselines = report["dataset"], report["baselines"]
    names = feature_names_of(report)
    feature_set = next((name for name, members in FEATURE_SETS.items() if members == names), None)
    # The thesis's 25 go unnamed, as in the reports written before other feature sets existed.
    features = "" if names == FEATURE_NAMES else (f" of {len(names)} LMA features (the "
                                                   f"{feature_set or 'custom'!r} feature set)")
    lines = [f"Dataset: {dataset['num_rows']} feature sets{features} ({dataset['window_frames']}-frame windows) from "
             f"{dataset['num_clips']} clips; held-out: the classifier's {dataset['num_test_clips']} test clips "
             f"({dataset['num_test_rows']} feature sets). Training PADs: out-of-fold classifier predictions "
             f"({report['config']['relabel_folds']} folds).", "",
             "## Round trip PAD -> features -> classifier -> PAD, MAE P / A / D", "",
             "| method | held-out rows (relabelled PAD) | held-out rows vs label PAD | 14 label PADs of Table 5.1 | "
             "the 10 preset PADs | thesis |",
             "| --- | --- | --- | --- | --- | --- |"]
    for method in methods:
        metrics = report["methods"][method]["metrics"]
        thesis = " / ".join(f"{v:.2f}" for v in THESIS_ROUND_TRIP_MAE[method])
        lines.append(f"| {gen.METHOD_NAMES[method]} | {_triple(metrics['round_trip_heldout'])} | "
                     f"{_triple(metrics['round_trip_heldout_vs_label'])} | {_triple(metrics['round_trip_labels'])} | "
                     f"{_triple(metrics['round_trip_presets'])} | {thesis} |")
    return lines + [
        f"| constant (training median, ignores PAD) | {_triple(baselines['constant_median_round_trip_heldout'])} "
        f"| – | {_triple(baselines['constant_median_round_trip_labels'])} | – | – |", "",
        f"Target (issue 5): the better method ≤ {ROUND_TRIP_TARGET:.2f} on each coordinate. Context: the "
        f"classifier's own error on the real held-out features vs their labels is "
        f"{_triple(baselines['classifier_on_real_heldout_vs_label'])}; the out-of-fold relabelled training "
        f"PADs differ from the labels by {_triple(baselines['relabelled_training_rows_vs_label'])}.", ""]


def _architecture_section(report: Mapping) -> list[str]:
    ae = report["methods"]["ae"]["metrics"]
    lines = ["## Autoencoder architecture (validation clips)", "",
             f"| architecture | parameters | best epoch / run | validation {report['config']['ae_loss']} | "
             "validation MAE | validation MSE | seconds |", "| --- | --- | --- | --- | --- | --- | --- |"]
    for candidate in ae["architecture"]["candidates"]:
        mark = " **(chosen)**" if candidate["name"] == ae["architecture"]["chosen"] else ""
        lines.append(f"| {candidate['name']}{mark} | {candidate['num_parameters']} | {candidate['best_epoch']} / "
                     f"{candidate['epochs_run']} | {candidate['val_loss']:.4f} | {candidate['val_mae']:.4f} | "
                     f"{candidate['val_mse']:.4f} | {candidate['seconds']:.0f} |")
    return lines + [
        "", f"Reconstruction of the held-out clips by the chosen autoencoder: MAE "
        f"{ae['reconstruction']['mae']:.3f}, MSE {ae['reconstruction']['mse']:.3f} (standardised units; "
        f"thesis: MAE {THESIS_RECONSTRUCTION_MAE}). The classifier reads the reconstructed held-out "
        f"features as {_triple(ae['reconstruction']['round_trip_of_reconstruction'])} away from the "
        "relabelled PAD.", ""]


def _feature_section(report: Mapping, methods: Sequence[str]) -> list[str]:
    lines = ["## Per-feature error on the held-out clips (generated from the rows' relabelled PAD)", "",
             "MAE and MSE in standardised units (feature / its training standard deviation); raw MAE in the "
             "feature's units.", "",
             "| feature | " + " | ".join(f"{gen.METHOD_NAMES[m]} MAE | {gen.METHOD_NAMES[m]} MSE | "
                                        f"{gen.METHOD_NAMES[m]} raw MAE" for m in methods)
             + (" | AE reconstruction MAE |" if "ae" in methods else " |"),
             "| --- |" + " --- | --- | --- |" * len(methods) + (" --- |" if "ae" in methods else "")]
    for i, name in enumerate(feature_names_of(report)):
        cells = []
        for method in methods:
            entry = report["methods"][method]["metrics"]["features"]["per_feature"][name]
            unit = FEATURE_SET_UNITS.get(name, "")
            cells += [f"{entry['mae']:.3f}", f"{entry['mse']:.3f}", f"{entry['mae_raw']:.4g} {unit}".rstrip()]
        if "ae" in methods:
            cells.append(f"{report['methods']['ae']['metrics']['reconstruction']['per_feature'][name]:.3f}")
        lines.append(f"| f{i + 1} {name} | " + " | ".join(cells) + " |")
    means = []
    for method in methods:
        features = report["methods"][method]["metrics"]["features"]
        means += [f"**{features['mae_mean']:.3f}**", f"**{features['mse_mean']:.3f}**", ""]
    if "ae" in methods:
        means.append(f"**{report['methods']['ae']['metrics']['reconstruction']['mae']:.3f}**")
    return lines + ["| mean | " + " | ".join(means) + " |", ""]


def _label_section(report: Mapping, methods: Sequence[str]) -> list[str]:
    lines = ["## Round trip of the label PADs, per emotion", "",
             "| emotion | label PAD | " + " | ".join(f"{gen.METHOD_NAMES[m]} recovered (nearest preset)" for m in methods)
             + " |", "| --- | --- |" + " --- |" * len(methods)]
    per_method = {m: report["methods"][m]["metrics"]["round_trip_labels"]["emotions"] for m in methods}
    for i, entry in enumerate(per_method[methods[0]]):
        cells = [f"({', '.join(f'{v:+.2f}' for v in per_method[m][i]['recovered'])}) {per_method[m][i]['nearest_preset']}"
                 for m in methods]
        lines.append(f"| {entry['emotion']} | ({', '.join(f'{v:+.2f}' for v in entry['pad'])}) | " + " | ".join(cells) + " |")
    return lines + [""]


def _ablation_section(report: Mapping, methods: Sequence[str]) -> list[str]:
    ablations = [(m, report["methods"][m]["metrics"].get("ablation")) for m in methods]
    if not any(a for _, a in ablations):
        return []
    lines = ["## Loss of the regressors (default Table 5.3 hyper-parameters), round-trip MAE P / A / D", "",
             "| method | loss | held-out rows | label PADs |", "| --- | --- | --- | --- |"]
    for method, ablation in ablations:
        for name, entry in (ablation or {}).items():
            lines.append(f"| {gen.METHOD_NAMES[method]} | {name} | {_triple(entry['round_trip_heldout'])} | "
                         f"{_triple(entry['round_trip_labels'])} |")
    return lines + [""]


def _search_section(report: Mapping, methods: Sequence[str]) -> list[str]:
    lines = ["## Random searches (Table 5.3 grid, clip-grouped CV on the training clips)", "",
             "| method | regressors | draws x folds | fits | choice | seconds | mean CV MAE, chosen draws | "
             "mean CV MAE, best draws | max_depth chosen |", "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for method in methods:
        search = report["methods"][method]["search"]
        best = search["best"].values()
        depths = sorted({int(entry["hyperparameters"]["max_depth"]) for entry in best})
        choice = f"{search['search']}, simplest within {100 * search.get('simplicity_tolerance', 0):.0f}%"
        lines.append(f"| {gen.METHOD_NAMES[method]} | {len(search['best'])} | {len(search['draws'])} x "
                     f"{report['config']['num_folds']} | {search['num_fits']} | {choice} | "
                     f"{search['seconds']:.0f} | {np.mean([e['cv_mae'] for e in best]):.4f} | "
                     f"{np.mean([e.get('lowest_cv_mae', e['cv_mae']) for e in best]):.4f} | "
                     f"{', '.join(map(str, depths))} |")
    return lines
