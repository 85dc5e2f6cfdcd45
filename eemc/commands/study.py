"""``python -m eemc study make|analyze``: the user-study kit of thesis §6.2.

``study make --out DIR`` renders the clip set (reference mocap of each emotion;
the baseline edited to it by the Direct and AutoEncoder generators on the
kinematic and, where possible, the policy character), with shuffled neutral
names, an answer key and two answer-sheet templates
(:mod:`eemc.study.clips`).

``study analyze ANSWERS.csv --key KEY.json --out DIR`` writes the identification
counts, agreement box plots, Friedman and Wilcoxon tests as a Markdown report
(:mod:`eemc.study.analysis`; formats in :mod:`eemc.study.sheets`).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

HELP = "user-study kit: render a clip set (make) or analyse answer sheets (analyze)"


def _emotion_list(text: str) -> tuple[str, ...]:
    names = tuple(part.strip() for part in text.split(",") if part.strip())
    if not names:
        raise argparse.ArgumentTypeError("expected a comma-separated list of emotions")
    return names


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from eemc.study.sheets import STUDY_EMOTIONS

    sub = parser.add_subparsers(dest="study_command", metavar="make|analyze", required=True)

    make = sub.add_parser("make", help="render the study's clips, key and answer-sheet templates",
                          description="Render the clip set of thesis §6.2.")
    make.add_argument("--out", required=True, type=Path, metavar="DIR",
                      help="folder for clips/, key.json and the two sheet templates")
    make.add_argument("--baseline", type=Path, default=None, metavar="FILE",
                      help="baseline motion to edit (default data/motions/bandai_walk_neutral.json)")
    make.add_argument("--emotions", type=_emotion_list, default=STUDY_EMOTIONS, metavar="LIST",
                      help=f"comma-separated emotions (default {','.join(STUDY_EMOTIONS)})")
    make.add_argument("--data-dir", type=Path, default=None, metavar="DIR",
                      help="folder of Bandai BVH files (or converted .json) for the reference "
                           "mocap; default: the clips bundled with EEMC, where they exist")
    make.add_argument("--policy", type=Path, default=None, metavar="RUN.json",
                      help="policy run file for the physics clips, its PD targets edited "
                           "(default data/policies/deepmimic_walk.json)")
    make.add_argument("--emotion-policies", type=Path, default=None, metavar="RUN.json",
                      help="run file whose emotion_policies give the emotion-policy clips "
                           "(default data/policies/walk.json)")
    make.add_argument("--no-physics", action="store_true",
                      help="skip the physics-character clips (the emotion policies' too)")
    make.add_argument("--format", choices=("mp4", "gif"), default="mp4",
                      help="video format (default mp4)")
    make.add_argument("--seconds", type=float, default=6.0,
                      help="seconds of each clip (default 6)")
    make.add_argument("--size", type=int, nargs=2, default=(480, 360), metavar=("W", "H"),
                      help="frame size in pixels (default 480 360)")
    make.add_argument("--fps", type=float, default=30.0, help="frames per second (default 30)")
    make.add_argument("--seed", type=int, default=0, help="seed of the shuffled clip names")
    make.add_argument("--renderer", choices=("tiny", "egl"), default="tiny",
                      help="PyBullet renderer (default tiny, the CPU one)")

    analyze = sub.add_parser("analyze", aliases=["analyse"],
                             help="statistics and figures of the answer sheets (`analyse` "
                                  "works too, as in `dataset analyse`)",
                             description="Analyse a study's answers (thesis §6.2).")
    analyze.add_argument("answers", type=Path, metavar="ANSWERS.csv",
                         help="long-format answers: participant, clip, task, answer")
    analyze.add_argument("--key", required=True, type=Path, metavar="KEY.json",
                         help="the answer key written by `study make`")
    analyze.add_argument("--out", required=True, type=Path, metavar="DIR",
                         help="folder for report.md, results.json and the figures")
    analyze.add_argument("--alpha", type=float, default=0.05,
                         help="significance level (default 0.05)")


def run(args: argparse.Namespace) -> int:
    from eemc.errors import InputError

    if args.study_command in ("analyze", "analyse"):
        from eemc.study.analysis import analyze_files

        if not 0.0 < args.alpha < 1.0:
            raise InputError(f"--alpha must be in (0, 1), not {args.alpha}")
        analysis = analyze_files(args.answers, args.key, args.out, args.alpha)
        print(f"wrote {args.out / 'report.md'}")
        findings = analysis.significant_findings
        print(f"{len(findings)} significant result(s) at alpha = {analysis.alpha}")
        for line in findings:
            print(f"  {line}")
        return 0

    from eemc.study.clips import StudyConfig, make_study

    try:
        config = StudyConfig(emotions=tuple(args.emotions), seconds=args.seconds,
                             width=args.size[0], height=args.size[1], fps=args.fps,
                             video_format=args.format, seed=args.seed, renderer=args.renderer,
                             physics=not args.no_physics,
                             emotion_policies=None if args.emotion_policies is None
                             else str(args.emotion_policies))
    except ValueError as exc:
        raise InputError(f"bad option: {exc}") from None
    result = make_study(args.out, config, baseline=args.baseline, data_dir=args.data_dir,
                        policy=args.policy,
                        progress=lambda message: print(message, file=sys.stderr, flush=True))
    print(f"wrote {len(result.key.clips)} clips to {result.clips_dir}")
    print(f"answer key (keep it from participants): {result.key_path}")
    for path in result.templates:
        print(f"answer sheet template: {path}")
    for note in result.key.notes:
        print(f"note: {note}")
    return 0
