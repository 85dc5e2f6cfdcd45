"""The style method's own report (``scripts/style_report.py`` -> ``docs/style_results.md``).

Two tests the synthesis report does not make, each against the rules (``ae``):

- **Generalisation in PAD.** For each of the six user-test emotions, the style model
  refitted without that emotion's clips (:meth:`StyleModel.without`), asked for that
  emotion's PAD, on the neutral walk and run: what the method makes of a PAD it was
  not shown, from the labelled emotions around it.
- **Baselines that are not Bandai's.** The DeepMimic ``humanoid3d_walk`` and
  ``humanoid3d_run`` of pybullet_data (another actor, another capture, already on the
  humanoid) edited to the six emotions.

And contact sheets of the walk edited by the style method (green) beside the rules'
edit (orange), one per emotion, ``docs/style_vs_rules_<emotion>.png``.
"""
from __future__ import annotations

import time
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from eemc.emotions import PRESETS, USER_TEST_EMOTIONS
from eemc.loading import load_any_motion
from eemc.reports import write_report
from eemc.results.synthesis_report import (DEFAULT_BASELINES, edit_row, fmt_body, fmt_reader,
                                           fmt_route, reader_record)
from eemc.synthesis.style import as_style_model
from eemc.synthesis.synthesizer import Synthesizer


def deepmimic_baselines() -> dict[str, Path]:
    """The DeepMimic walk and run of pybullet_data."""
    import pybullet_data

    motions = Path(pybullet_data.getDataPath()) / "data" / "motions"
    return {"DeepMimic walk": motions / "humanoid3d_walk.txt",
            "DeepMimic run": motions / "humanoid3d_run.txt"}


def style_report(docs: str | Path, regressor, style_model=None, render: bool = True,
                 command: str | None = None, log: Callable[[str], None] = print,
                 reader=None) -> dict:
    """Run both tests and write ``docs/style_results.md`` and ``.json``; returns the record.
    ``reader``: the independent reader (:mod:`eemc.pose_reader`) whose reading each row adds."""
    from eemc.classifier import classify_motion
    from eemc.render import RenderConfig, render_motion

    docs = Path(docs)
    model = as_style_model(style_model)
    with Synthesizer(style_model=model) as synthesizer:
        contact = synthesizer.config.ik.foot_contact_height
        held_out = []
        for clip, path in DEFAULT_BASELINES.items():
            motion = load_any_motion(path)
            for emotion in USER_TEST_EMOTIONS:
                blind = Synthesizer(synthesizer.config, style_model=model.without(emotion),
                                    solver=synthesizer.solver)
                result = blind.synthesize(motion, PRESETS[emotion], "style")
                held_out.append(edit_row(clip, "style without it", emotion, motion, result, regressor,
                                         contact, reader))
                log(f"{clip:5s} without {emotion:9s} -> {held_out[-1]['nearest']} "
                    f"(PAD error {held_out[-1]['pad_error']:.2f})")
        foreign, baselines = [], {}
        for clip, path in deepmimic_baselines().items():
            motion = load_any_motion(path)
            baseline = classify_motion(regressor, motion).final
            baselines[clip] = {"path": f"pybullet_data/data/motions/{path.name}",
                               "pad": list(baseline.pad), "nearest": baseline.emotion,
                               "duration_seconds": motion.duration}
            for method in ("style", "ae"):
                for emotion in USER_TEST_EMOTIONS:
                    result = synthesizer.synthesize(motion, PRESETS[emotion], method)
                    foreign.append(edit_row(clip, method, emotion, motion, result, regressor, contact,
                                            reader))
                    log(f"{clip:14s} {method:5s} {emotion:9s} -> {foreign[-1]['nearest']} "
                        f"(PAD error {foreign[-1]['pad_error']:.2f})")
        renders = []
        if render:
            walk = load_any_motion(DEFAULT_BASELINES["walk"])
            for emotion in USER_TEST_EMOTIONS:
                styled = synthesizer.synthesize(walk, PRESETS[emotion], "style").motion
                ruled = synthesizer.synthesize(walk, PRESETS[emotion], "ae").motion
                path = docs / f"style_vs_rules_{emotion.lower()}.png"
                render_motion(styled, path, RenderConfig(width=256, height=192, sheet_frames=6,
                                                         sheet_columns=6), reference=ruled)
                renders.append(path.name)
    record = {"command": command,
              "created": time.strftime("%Y-%m-%d %H:%M:%S UTC", time.gmtime()),
              "classifier": regressor.manifest.get("created_utc"),
              "classifier_kind": regressor.manifest.get("kind"),
              "reader": reader_record(reader),
              "style_model": model.manifest.get("created_utc"),
              "held_out_rows": held_out, "deepmimic_baselines": baselines,
              "deepmimic_rows": foreign, "renders": renders}
    write_report(docs, record, "style_results.json", "style_results.md", style_markdown, indent=2)
    return record


def _pad(values) -> str:
    return "(" + ", ".join(f"{v:+.2f}" for v in values) + ")"


def _table(rows: Sequence[dict]) -> list[str]:
    lines = ["| baseline | method | emotion | classifier on edit | PAD error | nearest | "
             "independent reader | tempo / stride | route (root path) | contacts | planted slide | "
             "new penetration | limbs into the body |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for r in rows:
        lines.append(
            f"| {r['clip']} | {r['method']} | {r['emotion']} | {_pad(r['predicted_pad'])} | "
            f"{r['pad_error']:.2f} | {r['nearest']} ({'**hit**' if r['hit'] else 'miss'}) | "
            f"{fmt_reader(r)} | {r['tempo']:.2f} / {r['stride']:.2f} | {fmt_route(r)} | "
            f"{'kept' if r['contact_order_kept'] else '**changed**'} | "
            f"{1000 * r['feet']['planted_slide']:.1f} mm | "
            f"{1000 * r['feet']['new_penetration']:.1f} mm | {fmt_body(r)} |")
    return lines


def _summary(rows: Sequence[dict], key: str) -> list[str]:
    lines = []
    for value in dict.fromkeys(r[key] for r in rows):
        group = [r for r in rows if r[key] == value]
        read = [r for r in group if "reader_hit" in r]
        lines.append(f"- {value}: {sum(r['hit'] for r in group)} of {len(group)} hits, mean PAD "
                     f"error {np.mean([r['pad_error'] for r in group]):.2f}"
                     + (f"; the independent reader names {sum(r['reader_hit'] for r in read)} of "
                        f"{len(read)}" if read else ""))
    return lines


def style_markdown(record: dict) -> str:
    held, foreign = record["held_out_rows"], record["deepmimic_rows"]
    lines = ["# Style method results", "", "Written by `scripts/style_report.py`; the command:", "",
             "```bash", record["command"] or "python scripts/style_report.py", "```", "",
             f"Made {record['created']} with the classifier of kind `{record.get('classifier_kind')}`, the style "
             "layers in `models/style` and the generators in `models/generators_gait` (for the "
             "rules' rows), default `SynthesisConfig`, intensity 1. How each number is measured: "
             "`eemc/synthesis/evaluation.py`; the method: `docs/style.md`."
             + (" The independent reader (`eemc/pose_reader.py`, `models/reader`: posture, swing, "
                "speed and cadence, no LMA feature; nothing in the synthesis reads it) gives a "
                "second opinion on every edit." if record.get("reader") else ""), "",
             "## Generalisation in PAD: each emotion left out", "",
             "For each emotion the layer model is refitted without that emotion's clips and "
             "asked for its PAD: the layer comes from the labelled emotions around it (Tired "
             "from Tired 2 and Exhausted, Happy from Happy 2, Confident from Confident 2 and 3, "
             "...). An emotion with no labelled neighbour gets almost no layer (the kernel "
             "fades to no change).", ""]
    lines += _summary(held, "clip") + [""] + _table(held) + [""]
    lines += ["## Baselines that are not Bandai's: the DeepMimic walk and run", "",
              "The unedited clips read as " + "; ".join(
                  f"{name} {_pad(b['pad'])} ({b['nearest']})"
                  for name, b in record["deepmimic_baselines"].items()) + ".", ""]
    for clip in dict.fromkeys(r["clip"] for r in foreign):
        lines += [f"{clip}:"] + _summary([r for r in foreign if r["clip"] == clip], "method")
    lines += [""] + _table(foreign) + [""]
    if record.get("renders"):
        lines += ["## Renders", "", "The neutral walk edited by the style method (green) beside "
                  "the rules' `ae` edit (orange), six moments of the clip, each on its own clock:", ""]
        lines += [f"- [`{name}`]({name})" for name in record["renders"]]
        lines.append("")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    from eemc.results.synthesis_report import load_models, report_main, report_parser

    parser = report_parser(__doc__.split("\n\n")[0])
    parser.add_argument("--style-model", type=Path, default=None)

    def load(args):
        regressor, reader = load_models(args)
        return regressor, as_style_model(args.style_model), reader

    def report(args, loaded, command: str) -> None:
        regressor, model, reader = loaded
        style_report(args.docs, regressor, model, render=not args.no_render, command=command,
                     reader=reader)

    return report_main("style_report.py", parser, argv, load, report)
