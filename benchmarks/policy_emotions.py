"""Emotion on a physics character: the thesis's user-test emotions on a policy run file.

    python benchmarks/policy_emotions.py [RUN.json] [--seconds 20] [--seed 0]
                                         [--method ae|direct|style] [--keep-clock]
                                         [--json OUT.json]

For the unedited policy and for each emotion of the thesis's user test (Sad,
Confident, Tired, Afraid, Angry, Happy, :data:`eemc.emotions.USER_TEST_EMOTIONS`)
one headless episode of ``--seconds`` runs from the seed's start, as
``python -m eemc play RUN.json --headless --emotion NAME --method M [--keep-clock]`` does:
per-frame synthesis of the PD targets, the intensity lowered (episode
rewound) on danger (:mod:`eemc.sim.policy_emotion`).  The table gives the
intensity finally used, the attempts that failed (intensity, fall or low root,
when), the survived seconds, whether the final episode fell, and the shipped
classifier's whole-motion PAD (Algorithm 4.2) for the recorded 30 Hz motion
with its nearest preset emotion, and the independent reader's nearest preset
(``docs/reader.md``; ``--reader none`` leaves it out).
It is a report, not a test.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from eemc.classifier import load_pad_regressor  # noqa: E402
from eemc.emotions import PRESETS, USER_TEST_EMOTIONS  # noqa: E402
from eemc.files import atomic_write  # noqa: E402
from eemc.pose_reader import DEFAULT_READER_DIR, load_reader  # noqa: E402
from eemc.sim import policy_emotion as pe  # noqa: E402
from eemc.sim import policy_run  # noqa: E402

DEFAULT_RUN = ROOT / "data" / "policies" / "deepmimic_walk.json"


def _row(name: str, target, summary, prediction, *, intensity=None, failed=(), wall: float,
         reading=None) -> dict:
    return {
        "reader_emotion": None if reading is None else reading.emotion,
        "emotion": name, "target_pad": None if target is None else list(target),
        "intensity": intensity, "failed_attempts": [attempt.to_dict() for attempt in failed],
        "survived_seconds": summary.survived_seconds, "fell": summary.fell,
        "mean_joint_error_rad": summary.mean_joint_error_rad,
        "predicted_pad": None if prediction is None else list(prediction.pad),
        "predicted_emotion": None if prediction is None else prediction.emotion,
        "predicted_sse": None if prediction is None else prediction.distance,
        "wall_seconds": wall,
    }


def measure(run_file: Path, seconds: float, seed: int, method: str,
            keep_clock: bool = False, reader=None) -> list[dict]:
    regressor = load_pad_regressor()

    def read(motion):
        return None if reader is None else reader.read(motion)

    config = pe.EmotionPlayConfig(follow_tempo=not keep_clock)
    started = time.perf_counter()
    result = policy_run.play_policy(run_file, gui=False, seconds=seconds, seed=seed)
    rows = [_row("(unedited)", None, result.summary,
                 pe.classify_recording(result.motion, regressor),
                 wall=time.perf_counter() - started, reading=read(result.motion))]
    print(_format(rows[-1]), file=sys.stderr, flush=True)
    for name in USER_TEST_EMOTIONS:
        started = time.perf_counter()
        episode = policy_run.play_policy_emotion(run_file, PRESETS[name], gui=False,
                                                 seconds=seconds, seed=seed, method=method,
                                                 config=config)
        rows.append(_row(name, PRESETS[name], episode.result.summary,
                         pe.classify_recording(episode.result.motion, regressor),
                         intensity=episode.intensity,
                         failed=[a for a in episode.attempts if a.failed],
                         wall=time.perf_counter() - started, reading=read(episode.result.motion)))
        print(_format(rows[-1]), file=sys.stderr, flush=True)
    return rows


def _pad(values) -> str:
    return "–" if values is None else " ".join(f"{v:+.2f}" for v in values)


def _format(row: dict) -> str:
    intensity = "–" if row["intensity"] is None else f"{row['intensity']:.2f}"
    failed = "; ".join(f"{a['intensity']:.2f}: {'fell' if a['fell'] else 'root low'} at "
                       f"{a['survived_seconds']:.2f} s" for a in row["failed_attempts"]) or "–"
    nearest = ("–" if row["predicted_emotion"] is None
               else f"{row['predicted_emotion']} ({row['predicted_sse']:.3f})")
    return (f"| {row['emotion']} | {_pad(row['target_pad'])} | {intensity} | {failed} | "
            f"{row['survived_seconds']:.2f} | {'yes' if row['fell'] else 'no'} | "
            f"{row['mean_joint_error_rad']:.3f} | {_pad(row['predicted_pad'])} | {nearest} | "
            f"{row['reader_emotion'] or '–'} |")


HEADER = ("| emotion | target PAD | final intensity | failed attempts | survived (s) | fell "
          "| joint error (rad) | classifier PAD | nearest (SSE) | independent reader |\n"
          "|---|---|---|---|---|---|---|---|---|---|")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run_file", nargs="?", type=Path, default=DEFAULT_RUN)
    parser.add_argument("--seconds", type=float, default=20.0)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--method", choices=("ae", "direct", "style"), default="ae")
    parser.add_argument("--keep-clock", action="store_true",
                        help="keep the policy's own reference clock (default: it follows the tempo)")
    parser.add_argument("--json", type=Path, metavar="OUT.json", help="also write the rows here")
    parser.add_argument("--reader", default=str(DEFAULT_READER_DIR),
                        help="the independent reader's folder (default models/reader); 'none' to skip")
    args = parser.parse_args(argv)
    reader = None if args.reader.lower() == "none" else load_reader(args.reader)
    rows = measure(args.run_file, args.seconds, args.seed, args.method, args.keep_clock, reader)
    clock = "the policy's own clock" if args.keep_clock else "clock following the tempo"
    print(f"{args.run_file}, {args.seconds:g} s, seed {args.seed}, method {args.method}, {clock}")
    print(HEADER)
    for row in rows:
        print(_format(row))
    if args.json:
        with atomic_write(args.json) as handle:
            json.dump({"run_file": str(args.run_file), "seconds": args.seconds, "seed": args.seed,
                       "method": args.method, "keep_clock": args.keep_clock, "rows": rows}, handle, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
