"""The emotion policies read by both judges: survival, sway and the emotion seen, per seed.

    python benchmarks/emotion_policies.py [RUN.json] [--seeds 0 1 2] [--seconds 20]
                                          [--policy EMOTION=RUN_FILE ...] [--only EMOTION ...]
                                          [--json OUT.json] [--record DIR]

For each emotion policy that ``RUN.json`` lists (``emotion_policies``; default
``data/policies/walk.json``), with ``--policy`` adding or replacing one (a candidate
checkpoint's run file), one headless episode per seed of ``--seconds`` is played unedited,
as ``python -m eemc play RUN.json --emotion NAME --headless --seed S`` plays it.  Each
recording is read by the project's classifier (Algorithm 4.2 over the whole motion) and by
the independent reader (``docs/reader.md``: the preset nearest its expected PAD, and the
probability of its likeliest label); its reference, looped for as long, is read by both
too.  The table gives, per emotion and seed, the seconds survived, the pelvis's median tilt
beside the reference's (``root_tilt_deg``), the joint error and both readings; the last
lines count the emotions each judge names from every seed.  ``--record DIR`` keeps each
recording as ``DIR/<emotion>_seed<S>.json`` (DeepMimic motion).  It is a report, not a test.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from eemc.classifier import load_pad_regressor  # noqa: E402
from eemc.emotions import preset_emotion  # noqa: E402
from eemc.errors import InputError  # noqa: E402
from eemc.files import atomic_write  # noqa: E402
from eemc.motion import load_motion, save_motion  # noqa: E402
from eemc.pose_reader import load_reader  # noqa: E402
from eemc.sim import policy_emotion as pe  # noqa: E402
from eemc.sim import policy_run  # noqa: E402
from eemc.sim.policy_character import sample_times  # noqa: E402

DEFAULT_RUN = ROOT / "data" / "policies" / "walk.json"


def emotion_policies(run_path: Path, extra: list[str], only: list[str] | None) -> dict[str, Path]:
    """{emotion: run file} from the run file's list, ``extra`` ("EMOTION=RUN_FILE") on top."""
    policies = {name: path for name, path in policy_run.load_run_file(run_path).emotion_policies}
    for item in extra:
        name, sep, path = item.partition("=")
        if not sep or not path:
            raise InputError(f"--policy takes EMOTION=RUN_FILE, not {item!r}")
        policies[preset_emotion(name)[0]] = Path(path)
    if only:
        wanted = [preset_emotion(name)[0] for name in only]
        policies = {name: path for name, path in policies.items() if name in wanted}
    return policies


def _reading(regressor, reader, motion) -> dict:
    classified = pe.classify_recording(motion, regressor)
    read = reader.read(motion)
    return {"classifier_pad": None if classified is None else [float(v) for v in classified.pad],
            "classifier_emotion": None if classified is None else classified.emotion,
            "reader_pad": [float(v) for v in read.pad], "reader_emotion": read.emotion,
            "reader_probability": float(max(read.probabilities.values()))}


def measure(policies: dict[str, Path], seeds: list[int], seconds: float,
            record: Path | None = None) -> list[dict]:
    regressor, reader = load_pad_regressor(), load_reader()
    rows = []
    for emotion, run_file in policies.items():
        run = policy_run.load_run_file(run_file)
        reference = load_motion(run.motion_path)
        looped = sample_times(reference, np.arange(0.0, seconds, 1.0 / 30.0))
        rows.append({"emotion": emotion, "run_file": str(run_file), "seed": None,
                     **_reading(regressor, reader, looped)})
        print(_format(rows[-1]), file=sys.stderr, flush=True)
        for seed in seeds:
            result = policy_run.play_policy(run_file, gui=False, seconds=seconds, seed=seed)
            summary = result.summary
            if record is not None:
                record.mkdir(parents=True, exist_ok=True)
                save_motion(result.motion, record / f"{emotion.lower()}_seed{seed}.json")
            rows.append({"emotion": emotion, "run_file": str(run_file), "seed": seed,
                         "survived_seconds": summary.survived_seconds, "fell": summary.fell,
                         "root_tilt_deg": summary.root_tilt_deg,
                         "reference_root_tilt_deg": summary.reference_root_tilt_deg,
                         "mean_joint_error_rad": summary.mean_joint_error_rad,
                         **_reading(regressor, reader, result.motion)})
            print(_format(rows[-1]), file=sys.stderr, flush=True)
    return rows


def _named(row: dict, key: str) -> str:
    return f"**{row[key]}**" if row[key] == row["emotion"] else str(row[key])


def _format(row: dict) -> str:
    reader = f"{_named(row, 'reader_emotion')} ({row['reader_probability']:.2f})"
    if row["seed"] is None:
        return (f"| {row['emotion']} | reference | – | – | – | {_named(row, 'classifier_emotion')} | "
                f"{reader} |")
    return (f"| {row['emotion']} | {row['seed']} | {row['survived_seconds']:.1f}"
            f"{' (fell)' if row['fell'] else ''} | {row['root_tilt_deg']:.1f}° / "
            f"{row['reference_root_tilt_deg']:.1f}° | {row['mean_joint_error_rad']:.3f} | "
            f"{_named(row, 'classifier_emotion')} | {reader} |")


HEADER = ("| emotion | seed | survived (s) | pelvis tilt / reference's | joint error (rad) | "
          "classifier | independent reader (its likeliest label's probability) |\n"
          "|---|---|---|---|---|---|---|")


def summary_lines(rows: list[dict], seconds: float) -> list[str]:
    """Per judge, the emotions named from every seed (and the seeds that walked ``seconds``)."""
    emotions = list(dict.fromkeys(row["emotion"] for row in rows))
    played = [row for row in rows if row["seed"] is not None]
    lines = []
    for key, judge in (("classifier_emotion", "classifier"), ("reader_emotion", "independent reader")):
        every = [e for e in emotions
                 if all(r[key] == e for r in played if r["emotion"] == e)]
        lines.append(f"{judge}: {len(every)} of {len(emotions)} named from every seed "
                     f"({', '.join(every) or 'none'})")
    walked = [e for e in emotions
              if all(r["survived_seconds"] >= seconds - 1e-6 for r in played if r["emotion"] == e)]
    lines.append(f"walked {seconds:g} s from every seed: {len(walked)} of {len(emotions)} "
                 f"({', '.join(walked) or 'none'})")
    return lines


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run_file", nargs="?", type=Path, default=DEFAULT_RUN)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--seconds", type=float, default=20.0)
    parser.add_argument("--policy", action="append", default=[], metavar="EMOTION=RUN_FILE",
                        help="add or replace one emotion's policy (e.g. a candidate checkpoint)")
    parser.add_argument("--only", nargs="+", metavar="EMOTION", help="these emotions only")
    parser.add_argument("--json", type=Path, metavar="OUT.json", help="also write the rows here")
    parser.add_argument("--record", type=Path, metavar="DIR", help="keep the recordings here")
    args = parser.parse_args(argv)
    try:
        policies = emotion_policies(args.run_file, args.policy, args.only)
        if not policies:
            raise InputError("no emotion policies to play", args.run_file)
        rows = measure(policies, args.seeds, args.seconds, args.record)
    except InputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(f"{args.run_file}, {args.seconds:g} s, seeds {args.seeds}")
    print(HEADER)
    for row in rows:
        print(_format(row))
    print()
    for line in summary_lines(rows, args.seconds):
        print(line)
    if args.json:
        with atomic_write(args.json) as handle:
            json.dump({"run_file": str(args.run_file), "seconds": args.seconds, "seeds": args.seeds,
                       "rows": rows}, handle, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
