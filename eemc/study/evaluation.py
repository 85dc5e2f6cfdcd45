"""``docs/evaluation.md``: the system's headline figures next to the thesis's, and an
automated stand-in for the identification task (thesis §6.2.1).

Every figure is produced by a command: measured here by calling the project's
own measurement functions (cheap ones), or read from the result file a longer
command writes (the command is named beside it).  A figure that cannot be
produced in this checkout (a model not trained yet) is listed as missing, with
the reason, never invented.

Identification stand-in: for each study emotion, the share of clips whose
classifier-nearest preset emotion (thesis §5.7.2) is that emotion, on real
Bandai mocap of the emotion and on the neutral walk edited to it by each
generator.  Caveat: the classifier was trained on Bandai clips, so its hit rate
on the mocap is an optimistic ceiling (clips it has seen), not a human's.
"""
from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from eemc.files import atomic_path, atomic_write, shown_path
from eemc.study.sheets import STUDY_EMOTIONS

REPOSITORY = Path(__file__).resolve().parents[2]
BANDAI_DIR = Path("/work/shared/datasets/bandai")
THESIS_CLASSIFIER = {
    # thesis §5.3 as quoted in docs/classifier_results.md: MAE and MSE for P / A / D
    "row_split": {"mae": (0.02, 0.06, 0.03), "mse": (0.002, 0.013, 0.004)},
    "clip_split": {"mae": (0.02, 0.07, 0.05), "mse": (0.01, 0.025, 0.02)},
}
THESIS_GENERATOR_ROUND_TRIP = {"direct": (0.20, 0.30, 0.18), "ae": (0.19, 0.24, 0.14)}
"""Thesis §5.4: round-trip MAE P / A / D of the generated features, read back by its classifier."""
SYNTHESIS_METHODS = ("style", "direct", "ae")
"""The synthesis methods measured: the learned style layers (the default) and the thesis's rules
driven by each generator."""
APP_FIGURES = REPOSITORY / "docs" / "app_frame_times.json"
"""Written by ``python benchmarks/app_frame_times.py --headless --json docs/app_frame_times.json``."""
APP_SOAK = REPOSITORY / "docs" / "app_soak.json"
"""Written by ``python benchmarks/app_soak.py --json docs/app_soak.json`` (one hour)."""


@dataclass
class Section:
    title: str
    lines: list[str] = field(default_factory=list)
    missing: list[str] = field(default_factory=list)


def _save_png(figure, path: Path) -> None:
    with atomic_path(path) as tmp:
        figure.savefig(tmp, dpi=110, bbox_inches="tight")


def _generators_present() -> bool:
    from eemc.generators import DEFAULT_MODEL_DIR

    return all((Path(DEFAULT_MODEL_DIR) / method).is_dir() for method in ("ae", "direct"))


# ------------------------------------------------------------- conversion
def conversion_section(fig_dir: Path) -> Section:
    from eemc.conversion_quality import measure_files, summarise

    section = Section("Conversion quality (Bandai BVH -> humanoid3d, thesis §5.7.1)")
    fixtures = sorted((REPOSITORY / "tests" / "fixtures" / "bandai").glob("*.bvh"))
    if fixtures:
        rows = summarise(measure_files(fixtures, progress=False))
        all_row = next((r for r in rows if r.get("group") == "all"), rows[-1])
        keys = [("upper_arm_max_deg", "upper arm"), ("thigh_max_deg", "thigh"),
                ("spine_max_deg", "spine"), ("neck_max_deg", "neck")]
        section.lines += [
            "Measured now on the fixture clips (`eemc.conversion_quality.measure_files`, "
            f"{len(fixtures)} clips): largest bone-direction error " + ", ".join(
                f"{label} {all_row[k]:.2f} deg" for k, label in keys if k in all_row)
            + f"; speed ratio {all_row.get('speed_ratio_min', math.nan):.3f} - "
              f"{all_row.get('speed_ratio_max', math.nan):.3f}; clips failing a criterion: "
              f"{all_row.get('failing_criteria', 'n/a')}."]
    full = REPOSITORY / "docs" / "conversion_quality.md"
    if full.exists():
        table = [line for line in full.read_text().splitlines() if line.startswith("| all ")]
        header = [line for line in full.read_text().splitlines() if line.startswith("| group ")]
        if table and header:
            section.lines += ["", "Whole dataset, from `docs/conversion_quality.md` "
                              "(`python scripts/conversion_quality.py --markdown docs/conversion_quality.md`; "
                              "bone-direction errors mean / max in degrees):", "",
                              header[0], "|" + "---|" * (header[0].count("|") - 1), table[0]]
    section.lines += ["", "Thesis: no numeric figure is compared here."]
    return section


# ------------------------------------------------------------- classifier
def classifier_section(fig_dir: Path) -> Section:
    section = Section("Classifier: LMA -> PAD (thesis §5.3)")
    report = REPOSITORY / "docs" / "classifier_report.json"
    if not report.exists():
        section.missing.append("docs/classifier_report.json not found: run "
                               "`python -m eemc train classifier ... --experiments all`")
        return section
    data = json.loads(report.read_text())
    metrics = data["metrics"]
    ours = {"row_split": metrics["row_split"], "clip_split": metrics["clip_split"]["test_rows"]}
    section.lines += [f"From `docs/classifier_report.json`, written by `{data.get('command')}`.", "",
                      "| split | ours MAE P / A / D | thesis MAE | ours MSE P / A / D | thesis MSE | "
                      "ours nearest-emotion accuracy |", "|---|---|---|---|---|---|"]
    for split, values in ours.items():
        mae = tuple(values[f"mae_{d}"] for d in ("pleasure", "arousal", "dominance"))
        mse = tuple(values[f"mse_{d}"] for d in ("pleasure", "arousal", "dominance"))
        thesis = THESIS_CLASSIFIER[split]
        section.lines.append(
            f"| {split.replace('_', ' ')} | {' / '.join(f'{v:.3f}' for v in mae)} | "
            f"{' / '.join(f'{v:g}' for v in thesis['mae'])} | {' / '.join(f'{v:.3f}' for v in mse)} | "
            f"{' / '.join(f'{v:g}' for v in thesis['mse'])} | {values['nearest_emotion_accuracy']:.1%} |")
    clips = metrics["clip_split"]["test_clips"]
    section.lines += ["", f"Clip split, one prediction per test clip ({clips['num']} clips): MAE mean "
                      f"{clips['mae_mean']:.3f}, nearest-emotion accuracy "
                      f"{clips['nearest_emotion_accuracy']:.1%}."]
    from matplotlib.figure import Figure

    figure = Figure(figsize=(7, 3))
    axes = figure.subplots(1, 2)
    dims = ["P", "A", "D"]
    for ax, split in zip(axes, ("row_split", "clip_split")):
        mine = [ours[split][f"mae_{d}"] for d in ("pleasure", "arousal", "dominance")]
        x = np.arange(3)
        ax.bar(x - 0.2, mine, 0.4, label="ours")
        ax.bar(x + 0.2, THESIS_CLASSIFIER[split]["mae"], 0.4, label="thesis")
        ax.set_xticks(x, dims)
        ax.set_title(f"MAE, {split.replace('_', ' ')}")
    axes[0].legend()
    _save_png(figure, fig_dir / "classifier_mae.png")
    section.lines += ["", "![classifier MAE](evaluation/classifier_mae.png)"]
    return section


# ------------------------------------------------------------- generators
def generator_section(fig_dir: Path) -> Section:
    section = Section("Generators: PAD -> LMA round trips (thesis §5.4)")
    if not _generators_present():
        section.missing.append("the generator models (models/generators_gait/ae, models/generators_gait/direct) "
                               "are not in this checkout yet: train them "
                               "(`python -m eemc train generators ...`, generator issue) and rerun")
        return section
    from eemc import generators
    from eemc.classifier import classify_feature_sets, load_pad_regressor
    from eemc.emotions import PRESETS

    regressor = load_pad_regressor()
    report = REPOSITORY / "docs" / "generators_report.json"
    if report.exists():
        data = json.loads(report.read_text())
        names = ("pleasure", "arousal", "dominance")

        def triple(metrics: dict) -> str:
            return " / ".join(f"{metrics[f'mae_{name}']:.3f}" for name in names)
        section.lines += [f"From `docs/generators_report.json`, written by `{data.get('command')}`: "
                          "round-trip MAE P / A / D (PAD -> features -> classifier -> PAD).", "",
                          "| method | held-out clips' rows | the 14 label PADs of Table 5.1 | thesis |",
                          "|---|---|---|---|"]
        for method in ("direct", "ae"):
            metrics = data["methods"][method]["metrics"]
            section.lines.append(
                f"| {method} | {triple(metrics['round_trip_heldout'])} | "
                f"{triple(metrics['round_trip_labels'])} | "
                f"{' / '.join(f'{v:.2f}' for v in THESIS_GENERATOR_ROUND_TRIP[method])} |")
        section.lines.append("")
    else:
        section.missing.append("docs/generators_report.json not found: run "
                               "`python -m eemc train generators`")
    section.lines += ["Measured now: round trip PAD -> generator -> 25 LMA features -> classifier -> PAD, "
                      "for the ten presets (`eemc.generators.generate`, "
                      "`eemc.classifier.classify_feature_sets`).", "",
                      "| method | mean PAD distance | nearest emotion kept |", "|---|---|---|"]
    for method in ("direct", "ae"):
        distances, kept = [], 0
        for name, pad in PRESETS.items():
            features = np.asarray(generators.generate(pad, method), dtype=float)[None]
            final = classify_feature_sets(regressor, features).final
            distances.append(math.dist(final.pad, pad))
            kept += final.emotion == name
        section.lines.append(f"| {method} | {np.mean(distances):.3f} | {kept}/{len(PRESETS)} |")
    return section


# ------------------------------------------------------------- synthesis
def _synthesis_measurements(regressor, emotions) -> dict:
    from eemc.emotions import pad_of
    from eemc.motion import load_motion
    from eemc.synthesis.evaluation import evaluate_edit
    from eemc.synthesis.synthesizer import Synthesizer

    results = {}
    with Synthesizer() as synthesizer:
        for baseline_name in ("walk", "run"):
            baseline = load_motion(REPOSITORY / "data" / "motions" / f"bandai_{baseline_name}_neutral.json")
            synthesizer.warm_up("ae")
            for method in SYNTHESIS_METHODS:
                for emotion in emotions:
                    result = synthesizer.synthesize(baseline, pad_of(emotion), method)
                    report = evaluate_edit(baseline, result.motion, pad_of(emotion), regressor)
                    results[(baseline_name, method, emotion)] = (report, result.timings["total"])
    return results


def synthesis_section(fig_dir: Path, regressor, emotions) -> tuple[Section, dict | None]:
    section = Section("Synthesis: classifier-judged PAD error, latency, foot skating (thesis §5.6)")
    if not _generators_present():
        section.missing.append("needs the generator models (models/generators_gait/): not trained yet")
        return section, None
    results = _synthesis_measurements(regressor, emotions)
    section.lines += ["The neutral Bandai walk and run edited to each emotion "
                      "(`Synthesizer.synthesize`), read back by the classifier "
                      "(`eemc.synthesis.evaluation.evaluate_edit`).", "",
                      "| baseline | method | " + " | ".join(emotions) +
                      " | latency (s, median) | planted-foot slide (m, max) |",
                      "|---|---|" + "---|" * len(emotions) + "---|---|"]
    for baseline_name in ("walk", "run"):
        for method in SYNTHESIS_METHODS:
            cells = [results[(baseline_name, method, e)] for e in emotions]
            errors = " | ".join(f"{r.pad_error:.2f} ({r.nearest})" for r, _ in cells)
            latency = float(np.median([t for _, t in cells]))
            slide = max(r.feet.planted_slide for r, _ in cells)
            section.lines.append(f"| {baseline_name} | {method} | {errors} | {latency:.2f} | {slide:.3f} |")
    section.lines += ["", "Cells: Euclidean PAD distance between target and classifier reading "
                      "(nearest preset in brackets).  The thesis reports no such number; it "
                      "validated synthesis with people (§6.2).  Latency: the thesis's edit took "
                      "under 3 s, Aristidou et al.'s about 12 s; `python benchmarks/"
                      "synthesis_latency.py` times a 10 s walk (docs/synthesis.md)."]
    return section, results


# ------------------------------------------------------------- policies
def _emotion_run_files(run_file: str) -> list[str]:
    """The run files of the emotion policies ``run_file`` lists (repository-relative)."""
    from eemc.errors import InputError
    from eemc.sim.policy_run import load_run_file

    try:
        run = load_run_file(REPOSITORY / run_file)
    except InputError:
        return []
    return [shown_path(path, REPOSITORY) for _, path in run.emotion_policies]


def policy_section(fig_dir: Path, seconds: float = 10.0, seeds=(0, 1, 2)) -> Section:
    from eemc.errors import InputError
    from eemc.sim.policy_run import play_policy

    section = Section("Policy character: survival and tracking (thesis §5.7.3)")
    section.lines += [f"Headless episodes of {seconds:g} s, seeds {list(seeds)} "
                      "(`eemc.sim.policy_run.play_policy`, as `python -m eemc play RUN --headless`).", "",
                      "| run file | survived (s) | fell | mean joint error (rad) | speed (m/s) vs reference |",
                      "|---|---|---|---|---|"]
    walks = ("data/policies/deepmimic_walk.json", "data/policies/walk.json")
    for run_file in (*walks, *(emotion for walk in walks for emotion in _emotion_run_files(walk))):
        try:
            summaries = [play_policy(REPOSITORY / run_file, gui=False, seconds=seconds, seed=s).summary
                         for s in seeds]
        except (InputError, ImportError, OSError, RuntimeError) as exc:
            section.missing.append(f"{run_file}: could not run ({exc})")
            continue
        section.lines.append(
            f"| {run_file} | {' / '.join(f'{s.survived_seconds:.1f}' for s in summaries)} | "
            f"{sum(s.fell for s in summaries)}/{len(summaries)} | "
            f"{np.mean([s.mean_joint_error_rad for s in summaries]):.3f} | "
            f"{np.mean([s.root_speed_mps for s in summaries]):.2f} vs "
            f"{summaries[0].reference_speed_mps:.2f} |")
    section.lines += ["", "Thesis: no numeric figure is compared here."]
    return section


# ------------------------------------------------------------- application
def app_section() -> Section:
    """The application's frame times and soak, from the JSON files the benchmarks write."""
    section = Section("Application: frame times")
    if APP_FIGURES.exists():
        data = json.loads(APP_FIGURES.read_text())
        section.lines += [f"From `{APP_FIGURES.relative_to(REPOSITORY)}` (`python benchmarks/"
                          "app_frame_times.py --headless --json docs/app_frame_times.json`): "
                          f"{data.get('mode', '')}, {data.get('seconds', 0):g} s, an edit every "
                          f"{data.get('edit_every', 0):g} s, generator {data.get('generator')}.", "",
                          "| frame median | frame p99 | frames over 50 ms | start-up to animation | "
                          "Confirm -> visible, median / max | target |", "|---|---|---|---|---|---|",
                          f"| {data['frame_median_ms']:.1f} ms | {data['frame_p99_ms']:.1f} ms | "
                          f"{data['frames_over_50ms']} of {data['frames']} | "
                          f"{data['startup_animation_s']:.1f} s | {data['edit_visible_median_s']:.2f} / "
                          f"{data['edit_visible_max_s']:.2f} s | 33 ms, p99 <= 50 ms; <= 10 s; <= 0.5 s |"]
    else:
        section.missing.append("docs/app_frame_times.json not found: run `python benchmarks/"
                               "app_frame_times.py --headless --json docs/app_frame_times.json`")
    if APP_SOAK.exists():
        soak = json.loads(APP_SOAK.read_text())
        section.lines += ["", f"Soak (`{APP_SOAK.relative_to(REPOSITORY)}`, `python benchmarks/"
                          "app_soak.py --json docs/app_soak.json`): "
                          f"{soak['seconds'] / 60:.0f} min, resident memory "
                          f"{soak['rss_first_mib']:.1f} -> {soak['rss_last_mib']:.1f} MiB (largest "
                          f"{soak['rss_max_mib']:.1f}; second-half slope "
                          f"{soak['rss_slope_second_half_mib_per_hour']:+.1f} MiB/h), threads "
                          f"{soak['threads_min']}-{soak['threads_max']}, {soak['edits']} edits, "
                          f"{len(soak['failures'])} failures; frames median {soak['frame_median_ms']:.1f} ms, "
                          f"p99 {soak['frame_p99_ms']:.1f} ms."]
    else:
        section.missing.append("docs/app_soak.json not found: run `python benchmarks/app_soak.py "
                               "--json docs/app_soak.json` (one hour)")
    section.lines += ["", "Thesis: no numeric figure is compared here."]
    return section


# ------------------------------------------------------------- identification
def reference_clips(emotions, data_dir: Path | None, per_emotion: int) -> dict[str, list[Path]]:
    """Up to ``per_emotion`` Bandai walk or run clips (any direction) of each emotion (BVH),
    in file-name order."""
    from eemc.dataset import parse_clip_name
    from eemc.errors import InputError

    folders = [data_dir] if data_dir is not None else [REPOSITORY / "tests" / "fixtures" / "bandai"]
    found: dict[str, list[Path]] = {e: [] for e in emotions}
    for folder in folders:
        for path in sorted(folder.rglob("dataset-*.bvh")):
            try:
                clip = parse_clip_name(path)
            except InputError:
                continue
            if not clip.content.startswith(("walk", "run")):
                continue
            if clip.emotion in found and len(found[clip.emotion]) < per_emotion:
                found[clip.emotion].append(path)
    return found


PHYSICS_RUN_FILE = "data/policies/deepmimic_walk.json"
"""The policy character of the identification stand-in's physics row."""


def physics_identification(regressor, emotions, seconds: float, seed: int = 0,
                           run_file: str = PHYSICS_RUN_FILE) -> dict[str, tuple[bool, float]]:
    """Per emotion: (nearest emotion of the recorded motion == emotion, intensity used) for the
    policy character performing it with the PD targets edited (``play RUN --emotion``, ``ae``)."""
    from eemc.emotions import pad_of
    from eemc.sim.policy_emotion import classify_recording
    from eemc.sim.policy_run import play_policy_emotion

    results = {}
    for emotion in emotions:
        episode = play_policy_emotion(REPOSITORY / run_file, pad_of(emotion), gui=False,
                                      seconds=seconds, seed=seed, method="ae")
        reading = classify_recording(episode.result.motion, regressor)
        results[emotion] = (reading is not None and reading.emotion == emotion, episode.intensity)
    return results


def identification_section(fig_dir: Path, regressor, emotions, data_dir: Path | None,
                           per_emotion: int, synthesis: dict | None,
                           physics: dict[str, tuple[bool, float]] | None = None) -> Section:
    from eemc.classifier import classify_motion
    from eemc.loading import load_any_motion

    section = Section("Automated identification stand-in (thesis §6.2.1)")
    clips = reference_clips(emotions, data_dir, per_emotion)
    rates: dict[str, dict[str, float]] = {"reference mocap": {}}
    counts: dict[str, str] = {}
    for emotion in emotions:
        paths = clips[emotion]
        hits = sum(classify_motion(regressor, load_any_motion(p)).final.emotion == emotion
                   for p in paths)
        rates["reference mocap"][emotion] = hits / len(paths) if paths else math.nan
        counts[emotion] = f"{hits}/{len(paths)}"
    source = data_dir if data_dir is not None else "tests/fixtures/bandai"
    section.lines += [f"Share of clips whose classifier-nearest preset (`classify_motion(...).final.emotion`) "
                      f"is the intended emotion.  Reference mocap: up to {per_emotion} Bandai walk/run "
                      f"clips per emotion from `{source}` (the classifier was trained on Bandai "
                      "clips, so this is an optimistic ceiling).  Edited: the neutral walk and run "
                      "edited to the emotion (one clip each)" + (
                          f"; physics: the DeepMimic walk policy (`{PHYSICS_RUN_FILE}`, seed 0) "
                          "performing the emotion with its PD targets edited (`ae`; the intensity "
                          "it kept without falling in brackets)" if physics else "") + ".", "",
                      "| clips | " + " | ".join(emotions) + " |", "|---|" + "---|" * len(emotions),
                      "| reference mocap | " + " | ".join(
                          f"{counts[e]}" for e in emotions) + " |"]
    if synthesis is not None:
        for method, label in (("style", "edited, style layers"), ("direct", "edited, Direct"),
                              ("ae", "edited, AutoEncoder")):
            rates[label] = {}
            row = []
            for emotion in emotions:
                hits = [synthesis[(b, method, emotion)][0].hit(emotion) for b in ("walk", "run")]
                rates[label][emotion] = float(np.mean(hits))
                row.append(f"{sum(hits)}/2")
            section.lines.append(f"| {label} | " + " | ".join(row) + " |")
    else:
        section.missing.append("edited clips: need the generator models (models/generators_gait/), "
                               "not trained yet; only the mocap row is measured")
    if physics:
        label = "edited, physics (AutoEncoder)"
        rates[label] = {e: float(physics[e][0]) for e in emotions}
        section.lines.append(f"| {label} | " + " | ".join(
            f"{int(physics[e][0])}/1 ({physics[e][1]:g})" for e in emotions) + " |")
    from matplotlib.figure import Figure

    figure = Figure(figsize=(8, 3.2))
    ax = figure.subplots()
    width = 0.8 / len(rates)
    for j, (label, values) in enumerate(rates.items()):
        x = np.arange(len(emotions)) + (j - (len(rates) - 1) / 2) * width
        ax.bar(x, [0 if math.isnan(values[e]) else values[e] for e in emotions], width, label=label)
    ax.set_xticks(np.arange(len(emotions)), emotions)
    ax.set_ylim(0, 1.05)
    ax.set_ylabel("nearest emotion = intended")
    ax.legend(fontsize="small")
    _save_png(figure, fig_dir / "identification_standin.png")
    section.lines += ["", "![identification stand-in](evaluation/identification_standin.png)"]
    empty = [e for e in emotions if not clips[e]]
    if empty:
        section.missing.append(f"no reference mocap found for {', '.join(empty)}: pass --data-dir "
                               "with the Bandai BVH files")
    return section


# ------------------------------------------------------------- report
def write_evaluation(out: Path = REPOSITORY / "docs" / "evaluation.md", *,
                     data_dir: Path | None = None, per_emotion: int = 5,
                     policy_seconds: float = 10.0,
                     say: Callable[[str], None] = lambda message: None) -> list[Section]:
    """Measure and write the evaluation report and its PNGs (``docs/evaluation/``)."""
    from eemc.classifier import load_pad_regressor

    fig_dir = out.parent / "evaluation"
    fig_dir.mkdir(parents=True, exist_ok=True)
    emotions = STUDY_EMOTIONS
    regressor = load_pad_regressor()
    start = time.perf_counter()
    sections = []
    say("conversion"); sections.append(conversion_section(fig_dir))
    say("classifier"); sections.append(classifier_section(fig_dir))
    say("generators"); sections.append(generator_section(fig_dir))
    say("synthesis"); synthesis, results = synthesis_section(fig_dir, regressor, emotions)
    sections.append(synthesis)
    say("policies"); sections.append(policy_section(fig_dir, policy_seconds))
    physics = None
    if _generators_present():
        say("identification: physics character")
        physics = physics_identification(regressor, emotions, policy_seconds)
    say("identification")
    sections.append(identification_section(fig_dir, regressor, emotions, data_dir, per_emotion, results,
                                           physics))
    say("application"); sections.append(app_section())
    lines = ["# Evaluation", "",
             "Regenerate with `python scripts/evaluate.py` "
             f"(this run: {time.perf_counter() - start:.0f} s).  Each figure names the command or "
             "function that produced it; figures this checkout cannot produce yet are listed as "
             "missing with the reason.  The user study itself is run with `python -m eemc study "
             "make` / `study analyze` (see `eemc/study/`).", ""]
    for section in sections:
        lines += [f"## {section.title}", ""] + section.lines + [""]
        if section.missing:
            lines += ["Missing:", ""] + [f"- {m}" for m in section.missing] + [""]
    with atomic_write(out) as handle:
        handle.write("\n".join(lines))
    return sections
