"""The classifier's training report: ``docs/classifier_results.md``, its JSON report and
Figures 5.4 / 5.5 with the nearest-emotion confusion matrix (thesis §5.3).

Written from a :class:`eemc.classifier_training.ClassifierTrainingResult` by
:func:`write_classifier_report`; ``python -m eemc train classifier`` trains, then calls it.
"""
from __future__ import annotations

import os
from pathlib import Path
from typing import Callable, Mapping

import numpy as np

from eemc import reports
from eemc.classifier import PAD_NAMES
from eemc.classifier_training import ClassifierTrainingResult

FIGURE_FILES = {
    "figure_5_4": "classifier_fig5_4_sorted_predictions.png",
    "figure_5_5": "classifier_fig5_5_pad_space.png",
    "confusion": "classifier_confusion_clips.png",
}
"""Figure -> file name under ``docs/figures``."""
REPORT_FILE = "classifier_report.json"
RESULTS_FILE = "classifier_results.md"


def write_classifier_report(result: ClassifierTrainingResult, docs_dir: str | os.PathLike,
                            log: Callable[[str], None] | None = None) -> None:
    """The figures under ``docs_dir/figures``, the JSON report and the results table under ``docs_dir``."""
    docs_dir = Path(docs_dir)
    figures = docs_dir / "figures"
    test, predictions = result.fitted.test, result.evaluation.test_predictions
    seed = result.plan.seeds["figures"]
    accuracy = result.evaluation.metrics["clip_split"]["test_clips"]["nearest_emotion_accuracy"]
    plot_sorted_predictions(predictions, test.targets, figures / FIGURE_FILES["figure_5_4"], seed)
    plot_pad_space(predictions, test.emotions, test.targets, figures / FIGURE_FILES["figure_5_5"], seed)
    plot_confusion(result.evaluation.confusion_clips, figures / FIGURE_FILES["confusion"],
                   f"Nearest emotion of {result.plan.test_clips.size} held-out clips "
                   f"(accuracy {accuracy:.1%})")
    reports.write_report(docs_dir, result.report, REPORT_FILE, RESULTS_FILE, results_markdown, log)


# ---------------------------------------------------------------------------
# Figures (thesis Figures 5.4 and 5.5) and the confusion matrix
# ---------------------------------------------------------------------------

def plot_sorted_predictions(predictions: np.ndarray, targets: np.ndarray, path: str | os.PathLike,
                            seed: int, num_samples: int = 100) -> None:
    """Figure 5.4: predicted and true P, A, D of ``num_samples`` random test rows, sorted by true value."""
    plt = reports.pyplot()
    rng = np.random.default_rng(seed)
    rows = rng.choice(targets.shape[0], size=min(num_samples, targets.shape[0]), replace=False)
    figure, axes = plt.subplots(1, 3, figsize=(15, 4), constrained_layout=True)
    for coordinate, (axis, name) in enumerate(zip(axes, PAD_NAMES)):
        order = rows[np.argsort(targets[rows, coordinate], kind="stable")]
        axis.plot(targets[order, coordinate], label="true", color="black", linewidth=2)
        axis.plot(predictions[order, coordinate], label="predicted", color="tab:orange", linewidth=1.2)
        axis.set_title(name.capitalize())
        axis.set_xlabel("test sample (sorted by true value)")
        axis.set_ylim(-1.05, 1.05)
        axis.grid(alpha=0.3)
    axes[0].set_ylabel("coordinate value")
    axes[0].legend(loc="upper left")
    figure.suptitle(f"Predicted vs true PAD of {rows.size} random held-out feature sets (clip split)")
    reports.save_figure(figure, path)


def plot_pad_space(predictions: np.ndarray, emotions: np.ndarray, label_pad: np.ndarray,
                   path: str | os.PathLike, seed: int, num_samples: int = 1000) -> None:
    """Figure 5.5: predicted PAD of random test rows, coloured by true emotion (3 planes + 3-D)."""
    plt = reports.pyplot()
    rng = np.random.default_rng(seed)
    rows = rng.choice(predictions.shape[0], size=min(num_samples, predictions.shape[0]), replace=False)
    names = sorted(set(emotions[rows].tolist()))
    colours = plt.get_cmap("tab20")(np.linspace(0, 1, max(len(names), 2)))
    figure = plt.figure(figsize=(19, 4.8), constrained_layout=True)
    grid = figure.add_gridspec(1, 4, width_ratios=(1, 1, 1, 1.5))
    pairs = [(0, 1), (0, 2), (1, 2)]
    for panel, (first, second) in enumerate(pairs):
        axis = figure.add_subplot(grid[0, panel])
        for name, colour in zip(names, colours):
            chosen = rows[emotions[rows] == name]
            axis.scatter(predictions[chosen, first], predictions[chosen, second], s=6, color=colour, alpha=0.6)
            label = label_pad[chosen[0]]
            axis.scatter(label[first], label[second], marker="x", s=50, color="black", linewidths=1)
        axis.set_xlabel(PAD_NAMES[first].capitalize())
        axis.set_ylabel(PAD_NAMES[second].capitalize())
        axis.set_xlim(-1, 1)
        axis.set_ylim(-1, 1)
        axis.grid(alpha=0.3)
    axis3d = figure.add_subplot(grid[0, 3], projection="3d")
    for name, colour in zip(names, colours):
        chosen = rows[emotions[rows] == name]
        axis3d.scatter(*predictions[chosen].T, s=4, color=colour, alpha=0.6, label=name)
    axis3d.set_xlabel("P")
    axis3d.set_ylabel("A")
    axis3d.set_zlabel("D")
    axis3d.set_xlim(-1, 1)
    axis3d.set_ylim(-1, 1)
    axis3d.set_zlim(-1, 1)
    figure.legend(*axis3d.get_legend_handles_labels(), loc="outside right center", markerscale=3, fontsize=8)
    figure.suptitle(f"Predicted PAD of {rows.size} random held-out feature sets, coloured by true emotion "
                    "(x = label)")
    reports.save_figure(figure, path)


def plot_confusion(confusion: Mapping, path: str | os.PathLike, title: str) -> None:
    """Nearest-emotion confusion matrix: rows = preset nearest the label, columns = nearest the prediction."""
    plt = reports.pyplot()
    counts = np.asarray(confusion["counts"])
    labels = confusion["labels"]
    figure, axis = plt.subplots(figsize=(7.5, 6.5), constrained_layout=True)
    axis.imshow(counts, cmap="Blues")
    axis.set_xticks(range(len(labels)), labels, rotation=45, ha="right")
    axis.set_yticks(range(len(labels)), labels)
    axis.set_xlabel("nearest preset to the predicted PAD")
    axis.set_ylabel("nearest preset to the label PAD")
    threshold = counts.max() / 2 if counts.size else 0
    for (row, column), count in np.ndenumerate(counts):
        if count:
            axis.text(column, row, str(count), ha="center", va="center",
                      color="white" if count > threshold else "black", fontsize=9)
    axis.set_title(title)
    reports.save_figure(figure, path)


# ---------------------------------------------------------------------------
# Results table (Markdown)
# ---------------------------------------------------------------------------

THESIS_RESULTS = {
    "row_split_mae": (0.02, 0.06, 0.03), "row_split_mse": (0.002, 0.013, 0.004),
    "animation_split_mae": (0.02, 0.07, 0.05), "animation_split_mse": (0.01, 0.025, 0.02),
}
"""Thesis §5.3's reported test results (P, A, D)."""


def results_markdown(report: Mapping) -> str:
    """The tables of docs/classifier_results.md from a training report."""
    metrics = report["metrics"]
    rows, clips, row_split = metrics["clip_split"]["test_rows"], metrics["clip_split"]["test_clips"], metrics["row_split"]

    def triple(values: Mapping, kind: str) -> str:
        return " / ".join(f"{values[f'{kind}_{name}']:.3f}" for name in PAD_NAMES)

    lines = [
        "# Classifier results (generated by `python -m eemc train classifier`)",
        "",
        f"Command: `{report['command']}`" if report.get("command") else "",
        "",
        f"Dataset: {report['dataset']['num_rows']} feature sets, {report['dataset']['num_clips']} clips; "
        f"held-out test: {metrics['clip_split']['num_test_clips']} clips "
        f"({metrics['clip_split']['num_test_rows']} feature sets).",
        "",
        "## Test results, P / A / D",
        "",
        "| split | MAE | MSE | nearest-emotion accuracy |",
        "| --- | --- | --- | --- |",
        f"| thesis, row split | {' / '.join(map(str, THESIS_RESULTS['row_split_mae']))} | "
        f"{' / '.join(map(str, THESIS_RESULTS['row_split_mse']))} | – |",
        f"| thesis, animation split | {' / '.join(map(str, THESIS_RESULTS['animation_split_mae']))} | "
        f"{' / '.join(map(str, THESIS_RESULTS['animation_split_mse']))} | – |",
        f"| ours, row split (random 80/20 rows, leaky) | {triple(row_split, 'mae')} | {triple(row_split, 'mse')} | "
        f"{row_split['nearest_emotion_accuracy']:.1%} (rows) |",
        f"| ours, clip split, per feature set | {triple(rows, 'mae')} | {triple(rows, 'mse')} | "
        f"{rows['nearest_emotion_accuracy']:.1%} (rows) |",
        f"| ours, clip split, per clip (Algorithm 4.2) | {triple(clips, 'mae')} | {triple(clips, 'mse')} | "
        f"{clips['nearest_emotion_accuracy']:.1%} ({clips['num']} clips) |",
        "",
    ]
    if report["experiments"]:
        lines += ["## Data-preparation experiments (clip-grouped CV on the training clips, default "
                  "hyper-parameters)", "",
                  "| pipeline | CV MAE P / A / D (rows) | mean | CV MAE P / A / D (clips) | clip nearest-emotion acc. | seconds |",
                  "| --- | --- | --- | --- | --- | --- |"]
        chosen = report["chosen_preparation"]
        for row in report["experiments"]:
            mark = " **(chosen)**" if row["preparation"] == chosen else ""
            lines.append(f"| {row['name']}{mark} | {triple(row['cv_rows'], 'mae')} | {row['cv_rows']['mae_mean']:.4f} | "
                         f"{triple(row['cv_clips'], 'mae')} | {row['cv_clips']['nearest_emotion_accuracy']:.1%} | "
                         f"{row['seconds']} |")
        lines.append("")
    per_emotion = metrics["clip_split"].get("test_clips_per_emotion", {})
    if per_emotion:
        lines += ["## Held-out clips per emotion (Algorithm 4.2 per clip)", "",
                  "| emotion | clips | MAE P / A / D | nearest-emotion accuracy |", "| --- | --- | --- | --- |"]
        for name, values in per_emotion.items():
            lines.append(f"| {name} | {values['num']} | {triple(values, 'mae')} | "
                         f"{values['nearest_emotion_accuracy']:.0%} |")
        lines.append("")
    best = report["search"]["best"]
    lines += ["## Random search (Table 5.3 grid)", "",
              f"{report['config']['num_draws']} draws x {report['config']['num_folds']}-fold clip-grouped CV, "
              f"{report['timings'].get('search_seconds', 0):.0f} s on this machine; each coordinate takes "
              f"the draw with the lowest CV MAE of the "
              f"{'clips (Algorithm 4.2)' if report['config'].get('search_level', 'rows') == 'clips' else 'feature sets'}.",
              "", "| coordinate | draw | CV MAE, clips | CV MAE, feature sets | hyper-parameters |",
              "| --- | --- | --- | --- | --- |"]
    for name in PAD_NAMES:
        params = ", ".join(f"{key}={value}" for key, value in best[name]["hyperparameters"].items())
        draw = report["search"]["draws"][best[name]["draw"]]
        lines.append(f"| {name} | {best[name]['draw']} | {draw['cv_clips'][f'mae_{name}']:.4f} | "
                     f"{draw['cv_rows'][f'mae_{name}']:.4f} | {params} |")
    lines += ["", "## Timings (seconds)", "",
              ", ".join(f"{key.replace('_seconds', '')} {value}" for key, value in report["timings"].items()), ""]
    return "\n".join(line for line in lines) + "\n"
