"""The synthesis results report: neutral walk and run x the six emotions of the thesis's
user test, judged by the project's classifier (``scripts/synthesis_report.py``).

For each baseline, method and emotion it synthesizes the edit
(:class:`~eemc.synthesis.synthesizer.Synthesizer`, default settings, intensity 1),
evaluates it (:func:`~eemc.synthesis.evaluation.evaluate_edit`) and writes

- ``docs/synthesis_results.md``: the tables, with the command that made them;
- ``docs/synthesis_results.json``: the same numbers, machine-readable;
- ``docs/synthesis_<emotion>.gif``: the walk edited (green) beside the
  baseline (orange), one gait cycle, small enough to keep in the repository.
"""
from __future__ import annotations

import math
import os
import shlex
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from eemc.emotions import PRESETS, USER_TEST_EMOTIONS
from eemc.motion import load_motion
from eemc.reports import write_report
from eemc.synthesis.evaluation import evaluate_edit
from eemc.synthesis.rules import COEFFICIENT_NAMES
from eemc.synthesis.config import METHODS, SynthesisConfig
from eemc.synthesis.lma_target import ModelGenerator
from eemc.synthesis.synthesizer import Synthesizer


REPO = Path(__file__).resolve().parents[2]
DEFAULT_BASELINES: dict[str, Path] = {
    "walk": REPO / "data" / "motions" / "bandai_walk_neutral.json",
    "run": REPO / "data" / "motions" / "bandai_run_neutral.json",
}
"""The neutral baselines, each edited to the six user-test emotions."""


@dataclass(frozen=True)
class OtherBaseline:
    """A baseline that is not neutral: the emotion it shows (its Bandai label) and the
    emotions it is edited to."""

    path: Path
    shows: str
    targets: tuple[str, ...]


OTHER_BASELINES: dict[str, OtherBaseline] = {
    "elderly walk": OtherBaseline(REPO / "data" / "motions" / "bandai_walk_elderly.json",
                                  "Exhausted", ("Happy",)),
    "sad walk": OtherBaseline(REPO / "data" / "motions" / "bandai_walk_sad.json", "Sad",
                              ("Confident",)),
    "active run": OtherBaseline(REPO / "data" / "motions" / "bandai_run_active.json", "Active",
                                ("Tired",)),
}
"""Baselines that are not neutral (issue: synthesis round two); every method is told what
each shows (``baseline_pad``): the style method takes that layer away, the rules aim at the
generator's change from it to the target."""


@dataclass(frozen=True)
class ReportConfig:
    """What the report covers and how its pictures look."""

    emotions: tuple[str, ...] = USER_TEST_EMOTIONS
    methods: tuple[str, ...] = ("ae",)
    render_baseline: str = "walk"
    """Which baseline the GIFs show."""
    other_baselines: bool = True
    """Also edit :data:`OTHER_BASELINES` (baselines that are not neutral)."""
    render_width: int = 256
    render_height: int = 192
    render_fps: float = 15.0
    """GIF frames per second: half the motion's 30, to keep each GIF well under 1 MB."""
    render_azimuth_degrees: float = 55.0
    """Camera angle from the character's forward axis towards its right: more from the
    side than the renderer's default 35 degrees, so a bowed head or a slumped chest shows."""


SPEED_FEATURES: tuple[str, ...] = ("l_foot_speed", "r_foot_speed", "neck_speed")
"""Features that follow the walking speed (f18-f20), which the edit keeps (root path and
duration kept), so these are the part of the target the rules cannot reach."""


def speed_ratios(result) -> tuple[float, float]:
    """(asked, edited): mean of :data:`SPEED_FEATURES` in the generated target and in the
    edited motion's feature sets, each divided by the baseline's (1 = the baseline's speed);
    asked is None for the style method (no generated target)."""
    from eemc.lma import FEATURE_INDEX, extract_lma_features

    columns = [FEATURE_INDEX[name] for name in SPEED_FEATURES]
    baseline = float(np.mean(np.asarray(result.baseline_features)[:, columns]))
    edited = np.asarray(extract_lma_features(result.motion, result.lma_config), dtype=float)
    reached = float(np.mean(edited[:, columns])) / baseline
    if result.generated_features is None:
        return None, reached
    asked = float(np.mean(np.asarray(result.generated_features)[columns]))
    return asked / baseline, reached


def shifted_reading(regressor, sets: np.ndarray, change: np.ndarray,
                    columns: Sequence[int]) -> np.ndarray:
    """Final PAD (3,) (Algorithm 4.2) of the feature sets ``sets`` (N, F) with ``change``
    (C,) added to their ``columns`` (C,): what the classifier would read of the baseline
    had an edit changed exactly those features by exactly that much
    (``scripts/synthesis_ceiling.py``)."""
    from eemc.classifier import final_pad_prediction

    moved = np.array(sets, dtype=float)
    moved[:, list(columns)] += np.asarray(change, dtype=float)
    return np.asarray(final_pad_prediction(regressor.predict(moved)), dtype=float)


def fmt_route(row: dict) -> str:
    """A report row's route deviation and, in brackets, its root path's (with the sway)."""
    return f"{100 * row['route_error']:.1f} cm ({100 * row['root_path_error']:.1f})"


def fmt_body(row: dict) -> str:
    """A report row's deepest new limb-into-body penetration and its two links."""
    depth = row.get("body_penetration", 0.0)
    if not depth:
        return "none"
    return f"{100 * depth:.1f} cm ({row['body_penetration_pair']})"


def edit_row(clip: str, method: str, emotion: str, motion, result, regressor,
             contact_height: float, reader=None) -> dict:
    """One edit's figures (:func:`evaluate_edit` against its target emotion) as a report row;
    each report adds what only it shows.  ``reader``: the independent reader
    (:class:`eemc.pose_reader.PoseReader`), whose reading of the edit is added, or None."""
    target = PRESETS[emotion]
    report = evaluate_edit(motion, result.motion, target, regressor, contact_height)
    return reader_columns(reader, result.motion, emotion) | {
        "clip": clip, "method": method, "emotion": emotion, "target_pad": list(target),
        "predicted_pad": list(report.predicted_pad), "pad_error": report.pad_error,
        "nearest": report.nearest, "hit": report.nearest == emotion,
        "mean_joint_displacement": report.mean_joint_displacement,
        "root_path_error": report.root_path_error, "route_error": report.route_error,
        "duration_error": report.duration_error,
        "feet": report.feet.__dict__, "synthesis_seconds": result.synthesis_seconds,
        "tempo": report.tempo, "stride": report.stride,
        "contact_order_kept": report.contact_order_kept,
        "body_penetration": report.body_penetration,
        "body_penetration_pair": report.body_penetration_pair,
        "duration_seconds": result.motion.duration, "baseline_duration_seconds": motion.duration,
    }


def reader_columns(reader, motion, emotion: str) -> dict:
    """The independent reader's reading of ``motion`` as report columns (none without a reader)."""
    if reader is None:
        return {}
    reading = reader.read(motion)
    return {"reader_pad": [float(v) for v in reading.pad], "reader_nearest": reading.emotion,
            "reader_hit": reading.emotion == emotion}


def fmt_reader(row: dict) -> str:
    """A row's independent reading: the nearest preset, marked hit or miss; — without one."""
    if "reader_nearest" not in row:
        return "—"
    return f"{row['reader_nearest']} ({'**hit**' if row['reader_hit'] else 'miss'})"


def reader_record(reader) -> dict | None:
    """What a report records of the reader it used: when it was made, its take-out score."""
    if reader is None:
        return None
    manifest = reader.model.manifest
    chosen = manifest.get("metrics", {}).get("chosen")
    take_out = manifest.get("metrics", {}).get("take_out", {}).get(chosen, {})
    return {"created_utc": manifest.get("created_utc"), "chosen": chosen,
            "take_out_named_right": take_out.get("named_right"), "take_out_clips": take_out.get("clips")}


def gain_shares(regressor, top: int = 4) -> dict[str, list[tuple[str, float]]]:
    """Per PAD coordinate, the ``top`` features with the largest share of the classifier's
    total split gain (XGBoost ``total_gain``), as (feature name, share in [0, 1])."""
    from eemc.classifier import PAD_NAMES

    if not hasattr(regressor, "boosters"):
        return _sensitivity_shares(regressor, top)
    shares = {}
    for name, booster, columns in zip(PAD_NAMES, regressor.boosters, regressor.feature_indices):
        gains = booster.get_score(importance_type="total_gain")   # keys "f<column of the booster>"
        total = sum(gains.values()) or 1.0
        ranked = sorted(gains.items(), key=lambda item: -item[1])[:top]
        shares[name] = [(regressor.feature_names[columns[int(key[1:])]], value / total)
                        for key, value in ranked]
    return shares


def _sensitivity_shares(model, top: int) -> dict[str, list[tuple[str, float]]]:
    """For the emotion softmax: per PAD coordinate, the features whose standardised value
    moves the expected PAD most at the training mean (|d PAD / d z|, as shares of the sum)."""
    import numpy as np

    from eemc.classifier import PAD_NAMES

    odds = np.exp(model.biases - model.biases.max())
    p = odds / odds.sum()                                            # (K,) at z = 0
    mean_pad = p @ model.emotion_pads
    gradient = np.abs(((model.emotion_pads - mean_pad) * p[:, None]).T @ model.weights)  # (3, F)
    shares = {}
    for coordinate, name in enumerate(PAD_NAMES):
        row = gradient[coordinate] / (gradient[coordinate].sum() or 1.0)
        order = np.argsort(-row)[:top]
        shares[name] = [(model.feature_names[i], float(row[i])) for i in order]
    return shares


def _fmt_ratio(value) -> str:
    return "—" if value is None else f"{value:.2f}"


def _fmt_pad(pad) -> str:
    return "—" if pad is None else "(" + ", ".join(f"{v:+.2f}" for v in pad) + ")"


def synthesis_report(docs: str | os.PathLike, regressor, baselines: dict[str, Path] | None = None,
                     config: ReportConfig = ReportConfig(),
                     synthesis_config: SynthesisConfig = SynthesisConfig(),
                     generator: Callable | None = None, render: bool = True,
                     command: str | None = None, log: Callable[[str], None] = print,
                     generators: str | os.PathLike | None = None,
                     style_model=None, reader=None) -> dict:
    """Run the edits, write the report files into ``docs``; returns the JSON record.
    ``style_model``: the style method's model (a loaded one or its folder; None: the
    shipped ``models/style``); ``reader``: the independent reader whose reading each row
    adds (:mod:`eemc.pose_reader`), or None."""
    from eemc.classifier import classify_motion
    from eemc.render import RenderConfig, render_motion
    from eemc.sim.camera import CameraConfig

    docs = Path(docs)
    baselines = dict(baselines or DEFAULT_BASELINES)
    motions = {name: load_motion(path) for name, path in baselines.items()}
    rows = []
    with Synthesizer(synthesis_config, generator, style_model=style_model) as synthesizer:
        for method in config.methods:
            synthesizer.warm_up(method)
        for clip, motion in motions.items():
            base_final = classify_motion(regressor, motion).final
            for method in config.methods:
                for emotion in config.emotions:
                    target = PRESETS[emotion]
                    result = synthesizer.synthesize(motion, target, method, 1.0)
                    row = edit_row(clip, method, emotion, motion, result, regressor,
                                   synthesis_config.ik.foot_contact_height, reader)
                    speeds = speed_ratios(result)
                    row.update(fit=fit_description(synthesis_config),
                               baseline_pad=list(base_final.pad),
                               baseline_pad_error=float(math.dist(base_final.pad, target)),
                               coefficients=result.coefficients.to_dict(),
                               speed_ratio_asked=speeds[0], speed_ratio_edited=speeds[1])
                    rows.append(row)
                    log(f"{clip:5s} {method:6s} {emotion:9s} PAD error {row['pad_error']:.2f} "
                        f"(baseline {row['baseline_pad_error']:.2f}) -> {row['nearest']}")
                    if render and clip == config.render_baseline and method == config.methods[0]:
                        path = docs / f"synthesis_{emotion.lower()}.gif"
                        camera = CameraConfig(azimuth=math.radians(config.render_azimuth_degrees))
                        render_motion(result.motion, path, RenderConfig(
                            width=config.render_width, height=config.render_height,
                            fps=config.render_fps, camera=camera), reference=motion)
                        rows[-1]["render"] = path.name
            rows_of_clip = [r for r in rows if r["clip"] == clip]
            rows_of_clip[0]["baseline_nearest"] = base_final.emotion
        others = (_other_rows(synthesizer, regressor, config.methods,
                              synthesis_config.ik.foot_contact_height, log, reader)
                  if config.other_baselines else [])
    record = {
        "command": command,
        "created": time.strftime("%Y-%m-%d %H:%M:%S UTC", time.gmtime()),
        "classifier": regressor.manifest.get("created_utc"),
        "classifier_kind": regressor.manifest.get("kind"),
        "reader": reader_record(reader),
        "generators": str(generators) if generators is not None else "models/generators_gait",
        "style_model": (synthesizer.style_model.manifest.get("created_utc")
                        if "style" in config.methods else None),
        "style_folder": str(style_model) if isinstance(style_model, (str, Path)) else None,
        "baselines": {name: str(Path(path).relative_to(REPO)) if Path(path).is_relative_to(REPO)
                      else str(path) for name, path in baselines.items()},
        "synthesis_config": synthesis_config.to_dict(),
        "classifier_gain_shares": gain_shares(regressor),
        "rows": rows,
        "other_baselines": {name: {"path": str(Path(b.path).relative_to(REPO)), "shows": b.shows,
                                   "targets": list(b.targets)}
                            for name, b in OTHER_BASELINES.items()} if config.other_baselines else {},
        "other_rows": others,
    }
    write_report(docs, record, "synthesis_results.json", "synthesis_results.md", results_markdown,
                 indent=2)
    return record


def _other_rows(synthesizer: Synthesizer, regressor, methods, contact_height: float,
                log: Callable[[str], None], reader=None) -> list[dict]:
    """Rows of the :data:`OTHER_BASELINES` edits, each clip to the emotions it does not show."""
    from eemc.classifier import classify_motion

    others = []
    for clip, other in OTHER_BASELINES.items():
        motion = load_motion(other.path)
        base_final = classify_motion(regressor, motion).final
        for method in methods:
            for emotion in other.targets:
                target = PRESETS[emotion]
                result = synthesizer.synthesize(motion, target, method, 1.0,
                                                baseline_pad=PRESETS[other.shows])
                row = edit_row(clip, method, emotion, motion, result, regressor, contact_height,
                               reader)
                row.update(shows=other.shows, baseline_pad=list(base_final.pad),
                           baseline_nearest=base_final.emotion,
                           baseline_pad_error=float(math.dist(base_final.pad, target)))
                others.append(row)
                log(f"{clip:12s} {method:6s} -> {emotion:9s} PAD error {row['pad_error']:.2f} "
                    f"(baseline {row['baseline_pad_error']:.2f}) -> {row['nearest']}")
    return others


def fit_description(config: SynthesisConfig) -> str:
    """How the rules' parameters were fitted, for the coefficient tables."""
    if config.response.fit == "response":
        low, high = config.response.coefficient_bounds
        return (f"closed loop through the measured response, Powell, bounds [{low:g}, {high:g}]; "
                "`eemc/synthesis/response.py`")
    low, high = config.coefficient_bounds
    return f"Eq. 4.1 by Powell, bounds [{low:g}, {high:g}]"


def _bounds(record: dict, part: str, name: str) -> str:
    low, high = record["synthesis_config"][part][name]
    return f"[{low:g}, {high:g}]"


def results_markdown(record: dict) -> str:
    """The Markdown tables of a report record."""
    rows = record["rows"]
    others = record.get("other_rows") or []
    lines = _intro_lines(record) + _summary_lines(rows, others)
    for (clip, method) in dict.fromkeys((r["clip"], r["method"]) for r in rows):
        group = [r for r in rows if r["clip"] == clip and r["method"] == method]
        lines += _clip_lines(clip, method, group)
    if others:
        lines += _other_lines(record, others)
    renders = [r for r in rows if r.get("render")]
    if renders:
        lines += ["## Renders", "", "The walk, edited (green) beside the baseline (orange):", ""]
        lines += [f"- {r['emotion']}: [`docs/{r['render']}`]({r['render']})" for r in renders]
        lines.append("")
    return "\n".join(lines)


def _intro_lines(record: dict) -> list[str]:
    """The report's title, how it was made, and the classifier's largest features."""
    lines = ["# Synthesis results", "",
             "Written by `scripts/synthesis_report.py`; the command:", "",
             "```bash", record["command"] or "python scripts/synthesis_report.py", "```", "",
             f"Made {record['created']} with the classifier of kind `{record.get('classifier_kind')}` "
             "(`models/classifier_softmax` is the emotion softmax, `models/classifier` the thesis's "
             "regressors) and the "
             f"generators in `{record.get('generators', 'models/generators_gait')}`; the "
             "synthesizer's default `SynthesisConfig` "
             "(saved in `synthesis_results.json`) and the style layers in "
             f"`{record.get('style_folder') or 'models/style'}`. "
             "The first two baselines are neutral Bandai clips "
             "(`" + "`, `".join(record["baselines"].values()) + "`), edited at intensity 1 to "
             "the six emotions of the thesis's user test; three that are not neutral follow. "
             "How the numbers are measured: `eemc/synthesis/evaluation.py` and "
             "`docs/synthesis.md`.", "",
             "*Speed asked / reached*: the walking-speed features (" + ", ".join(SPEED_FEATURES) +
             ") of the generated target and of the edited motion, as multiples of the "
             "baseline's. *Tempo / stride*: the edit's cadence (baseline duration / edited "
             "duration) and its ground distance over the baseline's (the rules' tempo and "
             f"stride, bounded to {_bounds(record, 'pace', 'tempo_bounds')} and "
             f"{_bounds(record, 'pace', 'stride_bounds')}; the style method's own, learned "
             f"from the actors, bounded to {_bounds(record, 'style', 'tempo_bounds')} and "
             f"{_bounds(record, 'style', 'stride_bounds')}). The style method has "
             "no generated target, so no speed asked. *Route*: the largest lateral "
             "distance of the edited root from the baseline's root path; *contacts*: the feet "
             "land in the same order (a foot lands where it becomes planted: near the floor "
             "and still); *limbs into the body*: the deepest that a limb goes into "
             "the body, or one leg into the other, beyond the baseline, from the character's "
             "collision shapes (`eemc/body_contact.py`), and the two links. Every edited frame "
             "is compared with the baseline at the same phase (`eemc/synthesis/evaluation.py`).",
             ""]
    reader = record.get("reader")
    if reader:
        lines += ["*Independent reader*: a second model that reads the edit another way "
                  "(`eemc/pose_reader.py`, `models/reader`, made "
                  f"{reader['created_utc']}): posture, swing, speed and cadence over 2.5 s "
                  "stretches, no LMA feature; it names "
                  f"{reader['take_out_named_right']} of {reader['take_out_clips']} Bandai walks "
                  "and runs right with whole takes held out. Nothing in the synthesis reads it, "
                  "so where it agrees the edit is not a caricature that only the classifier "
                  "likes.", ""]
    if record.get("classifier_gain_shares"):
        lines += ["*The classifier's largest features* (share of each regressor's total split gain; for the emotion softmax, of the expected PAD's sensitivity at the training mean): " +
                  "; ".join(f"{name}: " + ", ".join(f"{feature} {share:.0%}" for feature, share in ranked)
                            for name, ranked in record["classifier_gain_shares"].items()) + ".", ""]
    return lines


def _summary_lines(rows: list[dict], others: list[dict]) -> list[str]:
    """The summary table: hits and mean PAD error per method."""
    lines = ["## Summary", "",
             "| method | neutral walk and run: hits | mean PAD error | readings toward the target | "
             "baselines not neutral: hits | mean PAD error | independent reader: hits, neutral / "
             "not neutral |",
             "| --- | --- | --- | --- | --- | --- | --- |"]
    for method in dict.fromkeys(r["method"] for r in rows):
        group = [r for r in rows if r["method"] == method]
        other = [r for r in others if r["method"] == method]
        closer = sum(abs(p - t) < abs(b - t) for r in group
                     for p, b, t in zip(r["predicted_pad"], r["baseline_pad"], r["target_pad"]))
        lines.append(f"| `{method}` | {sum(r['hit'] for r in group)} of {len(group)} | "
                     f"{np.mean([r['pad_error'] for r in group]):.2f} | {closer} of {3 * len(group)} | "
                     + (f"{sum(r['hit'] for r in other)} of {len(other)} | "
                        f"{np.mean([r['pad_error'] for r in other]):.2f} |" if other else "— | — |")
                     + f" {_reader_hits(group)} / {_reader_hits(other)} |")
    lines.append("")
    return lines


def _reader_hits(rows: list[dict]) -> str:
    """"H of N" of the independent reader's hits among ``rows``; — where none has a reading."""
    read = [r for r in rows if "reader_hit" in r]
    return f"{sum(r['reader_hit'] for r in read)} of {len(read)}" if read else "—"


def _clip_lines(clip: str, method: str, group: list[dict]) -> list[str]:
    """One baseline's section for one method: its edits and (rules) their coefficients."""
    hits = sum(r["hit"] for r in group)
    mean_error = float(np.mean([r["pad_error"] for r in group]))
    mean_base = float(np.mean([r["baseline_pad_error"] for r in group]))
    base_pad = group[0]["baseline_pad"]
    closer = sum(abs(p - t) < abs(b - t) for r in group
                 for p, b, t in zip(r["predicted_pad"], r["baseline_pad"], r["target_pad"]))
    lines = [f"## {clip.capitalize()}, method `{method}`", "",
             f"The classifier reads the unedited baseline as {_fmt_pad(base_pad)}. "
             f"Nearest-emotion hits: **{hits} of {len(group)}**; mean PAD error "
             f"**{mean_error:.2f}** after the edit against {mean_base:.2f} for the "
             "unedited baseline (the distance the edit had to cover); the edit moved "
             f"the classifier's reading closer to the target on **{closer} of "
             f"{3 * len(group)}** coordinates (P, A, D of each emotion). The independent "
             f"reader names {_reader_hits(group)}.", "",
             "| emotion | target PAD | classifier on edit | PAD error (baseline's) | nearest | "
             "independent reader | tempo / stride | duration | mean joint displacement | route (root path) | contacts | "
             "lowest sole (baseline's) | new penetration | limbs into the body | planted slide | "
             "speed asked / reached | edit time |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | "
             "--- | --- | --- | --- |"]
    for r in group:
        feet = r["feet"]
        mark = "**hit**" if r["hit"] else "miss"
        lines.append(
            f"| {r['emotion']} | {_fmt_pad(r['target_pad'])} | {_fmt_pad(r['predicted_pad'])} | "
            f"{r['pad_error']:.2f} ({r['baseline_pad_error']:.2f}) | {r['nearest']} ({mark}) | "
            f"{fmt_reader(r)} | "
            f"{r['tempo']:.2f} / {r['stride']:.2f} | {r['baseline_duration_seconds']:.2f} → "
            f"{r['duration_seconds']:.2f} s | "
            f"{100 * r['mean_joint_displacement']:.1f} cm | {fmt_route(r)} | "
            f"{'kept' if r['contact_order_kept'] else '**changed**'} | "
            f"{100 * feet['min_sole_height']:.1f} cm "
            f"({100 * feet['baseline_min_sole_height']:.1f} cm) | "
            f"{1000 * feet['new_penetration']:.2f} mm | {fmt_body(r)} | "
            f"{1000 * feet['planted_slide']:.2f} mm | "
            f"{_fmt_ratio(r['speed_ratio_asked'])} / {r['speed_ratio_edited']:.2f} | "
            f"{1000 * r['synthesis_seconds']:.0f} ms |")
    if method == "style":
        lines.append("")
        return lines
    lines += ["", f"Coefficients ({group[0].get('fit') or 'Eq. 4.1 by Powell, bounds [0.5, 1.5]'}):", "",
              "| emotion | " + " | ".join(COEFFICIENT_NAMES) + " |",
              "| --- |" + " --- |" * len(COEFFICIENT_NAMES)]
    for r in group:
        lines.append(f"| {r['emotion']} | " + " | ".join(
            f"{r['coefficients'][name]:.2f}" for name in COEFFICIENT_NAMES) + " |")
    lines.append("")
    return lines


def _other_lines(record: dict, others: list[dict]) -> list[str]:
    """The section on the baselines that are not neutral."""
    lines = ["## Baselines that are not neutral", "",
             "Each clip (`" + "`, `".join(b["path"] for b in record["other_baselines"].values())
             + "`) edited to an emotion it does not show. The style method is told what the "
             "clip shows (its Bandai label: `baseline_pad`, so that layer is taken away "
             "first); the rules aim at the clip's own features plus the generator's change from "
             "that emotion to the target.", "",
             "| baseline (shows) | method | target | classifier on baseline | classifier on edit | "
             "PAD error (baseline's) | nearest | independent reader | tempo / stride | "
             "route (root path) | contacts | planted slide | new penetration | limbs into the body |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for r in others:
        mark = "**hit**" if r["hit"] else "miss"
        lines.append(
            f"| {r['clip']} ({r['shows']}) | {r['method']} | {r['emotion']} | "
            f"{_fmt_pad(r['baseline_pad'])} {r['baseline_nearest']} | "
            f"{_fmt_pad(r['predicted_pad'])} | {r['pad_error']:.2f} ({r['baseline_pad_error']:.2f}) | "
            f"{r['nearest']} ({mark}) | {fmt_reader(r)} | {r['tempo']:.2f} / {r['stride']:.2f} | "
            f"{fmt_route(r)} | "
            f"{'kept' if r['contact_order_kept'] else '**changed**'} | "
            f"{1000 * r['feet']['planted_slide']:.2f} mm | "
            f"{1000 * r['feet']['new_penetration']:.2f} mm | {fmt_body(r)} |")
    for method in dict.fromkeys(r["method"] for r in others):
        group = [r for r in others if r["method"] == method]
        lines += ["", f"`{method}`: {sum(r['hit'] for r in group)} of {len(group)} hits, mean "
                  f"PAD error {np.mean([r['pad_error'] for r in group]):.2f} (unedited "
                  f"{np.mean([r['baseline_pad_error'] for r in group]):.2f})."]
    lines.append("")
    return lines


def report_parser(description: str):
    """The arguments every report script shares: ``--docs``, ``--classifier``, ``--no-render``."""
    import argparse

    from eemc.classifier import DEFAULT_MODEL_DIR
    from eemc.pose_reader import DEFAULT_READER_DIR

    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("--docs", type=Path, default=REPO / "docs")
    parser.add_argument("--classifier", type=Path, default=DEFAULT_MODEL_DIR)
    parser.add_argument("--no-render", action="store_true", help="skip the pictures")
    parser.add_argument("--reader", default=str(DEFAULT_READER_DIR),
                        help="the independent reader's folder (default models/reader); 'none' "
                             "to leave its column out")
    return parser


def load_models(args):
    """The report's classifier and independent reader (None with ``--reader none``);
    :class:`~eemc.errors.InputError` for a missing or broken folder."""
    from eemc.classifier import load_pad_regressor
    from eemc.pose_reader import load_reader

    reader = None if str(args.reader).lower() == "none" else load_reader(args.reader)
    return load_pad_regressor(args.classifier), reader


def report_main(script: str, parser, argv: Sequence[str] | None, load: Callable,
                report: Callable) -> int:
    """A report script: parse ``argv``, ``loaded = load(args)`` (its models; an
    :class:`~eemc.errors.InputError` there is one ``error:`` line and exit code 2), then
    ``report(args, loaded, command)`` with the command line that ran ``scripts/<script>``."""
    from eemc.errors import InputError

    args = parser.parse_args(argv)
    try:
        loaded = load(args)
    except InputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    command = f"python scripts/{script} " + shlex.join(argv if argv is not None else sys.argv[1:])
    report(args, loaded, command.strip())
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """``scripts/synthesis_report.py``: argument parsing around :func:`synthesis_report`."""
    parser = report_parser(__doc__.split("\n\n")[0])
    parser.add_argument("--methods", nargs="+", choices=METHODS, default=["style", "ae", "direct"],
                        help="methods to compare (default all; the first one is rendered)")
    parser.add_argument("--generators", type=Path, default=None,
                        help="folder with the generators' ae/ and direct/ (default models/generators_gait)")
    parser.add_argument("--style-model", type=Path, default=None,
                        help="the style method's model folder (default models/style)")

    def report(args, models, command: str) -> None:
        regressor, reader = models
        synthesis_report(args.docs, regressor, config=ReportConfig(methods=tuple(args.methods)),
                         generator=ModelGenerator(args.generators) if args.generators else None,
                         render=not args.no_render, command=command, generators=args.generators,
                         style_model=args.style_model, reader=reader)

    return report_main("synthesis_report.py", parser, argv, load_models, report)
