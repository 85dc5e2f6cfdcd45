"""The PAD-conditioned policy asked for emotions between its references: does it walk, and
what does it perform?

    python benchmarks/conditioned_between.py [RUN.json] [--pairs Sad,Tired Tired,Happy ...]
                                             [--seeds 0 1 2] [--seconds 20]
                                             [--min-tempo 0.8] [--min-stride 0.8]
                                             [--out DIR] [--json OUT.json]

``RUN.json`` (default ``data/policies/walk_pad.json``) lists the conditioned policy's run
files (``scripts/conditioned_run_files.py``); the checkpoint is the one they play.  For each
pair of presets (default: four pairs of the references it walks), the target is their PAD
midpoint.  The policy has no reference there, so one is made as its references were
(``scripts/emotion_references.py``): the spacetime walk's cycle edited by the style method to
that PAD, its tempo and stride no lower than ``--min-tempo`` and ``--min-stride`` (the Sad and
Afraid references' floors were 0.8-0.9 and 0.8-0.86), written to ``OUT/`` with a run file
giving the checkpoint that reference and the midpoint's PAD.  Each is then played and read as
``benchmarks/emotion_policies.py`` plays and reads the references' own (the reference itself
looped, then one headless episode per seed).

Beside the seconds walked and both judges' names, each reading of the classifier is placed
on the pair: ``along`` is the fraction of the way from the first preset's PAD to the second's
of the reading's projection on that segment (0.5 is the midpoint asked for), ``off`` its
distance from the segment, in PAD units.  A report, not a test.
"""
from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

import emotion_policies  # noqa: E402  (benchmarks/emotion_policies.py: playing and reading)
from eemc import emotions  # noqa: E402
from eemc.errors import InputError  # noqa: E402
from eemc.files import atomic_write, shown_path  # noqa: E402

DEFAULT_RUN = ROOT / "data" / "policies" / "walk_pad.json"
DEFAULT_PAIRS = ("Sad,Tired", "Tired,Happy", "Confident,Happy", "Tired,Confident")


def parse_pair(text: str) -> tuple[str, str]:
    """("Sad", "Tired") of "sad,tired": two different presets; InputError otherwise."""
    names = [part.strip() for part in text.split(",")]
    if len(names) != 2:
        raise InputError(f"a pair is two presets separated by a comma, not {text!r}")
    first, second = (emotions.preset_emotion(name)[0] for name in names)
    if first == second:
        raise InputError(f"a pair needs two different presets, not {text!r}")
    return first, second


def conditioned_checkpoint(run_path: Path) -> Path:
    """The checkpoint that the run file's emotion policies play (one conditioned network)."""
    from eemc.sim import policy_run

    listed = [json.loads(Path(file).read_text())
              for _, file in policy_run.load_run_file(run_path).emotion_policies]
    if not listed:
        raise InputError("the run file lists no emotion policies", run_path)
    checkpoints = {run.get("ckpt") for run in listed}
    if len(checkpoints) != 1 or any(run.get("env_args", {}).get("pad") is None for run in listed):
        raise InputError("the run file's emotion policies are not one PAD-conditioned checkpoint "
                         "(scripts/conditioned_run_files.py writes such a list)", run_path)
    return ROOT / checkpoints.pop()


def midpoint_references(pairs, out: Path, min_tempo: float, min_stride: float):
    """{label: (reference path, PAD (3,))}: the walk's cycle edited to each pair's midpoint."""
    from eemc.motion import load_motion, save_motion
    from eemc.synthesis.synthesizer import Synthesizer
    from spacetime.env import motion_file_for
    from spacetime.references import reference_config

    config = reference_config(min_tempo, min_stride)
    walk = load_motion(motion_file_for("walk"))
    references = {}
    with Synthesizer(config=config) as synthesizer:
        for first, second in pairs:
            pad = 0.5 * (np.array(emotions.PRESETS[first]) + np.array(emotions.PRESETS[second]))
            result = synthesizer.synthesize(walk, tuple(pad), "style")
            label = f"{first}-{second}"
            path = out / f"humanoid3d_walk_{first.lower()}_{second.lower()}.txt"
            save_motion(result.motion, path)
            print(f"{label}: PAD ({', '.join(f'{v:+.2f}' for v in pad)}), tempo "
                  f"{result.applied_pace.tempo:.2f}, stride {result.applied_pace.stride:.2f} -> {path}",
                  file=sys.stderr, flush=True)
            references[label] = (path, pad)
    return references


def run_files(references, checkpoint: Path, out: Path) -> dict[str, Path]:
    """{label: run file} playing ``checkpoint`` on each reference at its PAD."""
    files = {}
    for label, (path, pad) in references.items():
        run_file = out / f"walk_pad_{label.lower()}.json"
        with atomic_write(run_file) as handle:
            json.dump({"env_name": "spacetime",
                       "env_args": {"task": "walk", "self_collision": True,
                                    "motion_file": str(path.resolve()),
                                    "pad": [float(v) for v in pad]},
                       "policy_format": "spacetime_ppo", "ckpt": str(checkpoint.resolve())},
                      handle, indent=2)
        files[label] = run_file
    return files


def placed_on_pair(reading, first: str, second: str) -> tuple[float, float]:
    """(along, off): the reading's projection on the segment from ``first``'s PAD to
    ``second``'s as a fraction of it (unclamped), and its distance from the segment."""
    a, b = np.array(emotions.PRESETS[first]), np.array(emotions.PRESETS[second])
    p = np.asarray(reading, dtype=float)
    along = float(np.dot(p - a, b - a) / np.dot(b - a, b - a))
    closest = a + min(max(along, 0.0), 1.0) * (b - a)
    return along, float(np.linalg.norm(p - closest))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run_file", nargs="?", type=Path, default=DEFAULT_RUN)
    parser.add_argument("--pairs", nargs="+", default=list(DEFAULT_PAIRS), metavar="A,B")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--seconds", type=float, default=20.0)
    parser.add_argument("--min-tempo", type=float, default=0.8)
    parser.add_argument("--min-stride", type=float, default=0.8)
    parser.add_argument("--out", type=Path, default=None,
                        help="where the references and run files go (default: a temporary folder)")
    parser.add_argument("--json", type=Path, metavar="OUT.json", help="also write the rows here")
    args = parser.parse_args(argv)
    try:
        pairs = [parse_pair(text) for text in args.pairs]
        checkpoint = conditioned_checkpoint(args.run_file)
        with tempfile.TemporaryDirectory() as scratch:
            out = args.out if args.out is not None else Path(scratch)
            out.mkdir(parents=True, exist_ok=True)
            references = midpoint_references(pairs, out, args.min_tempo, args.min_stride)
            rows = emotion_policies.measure(run_files(references, checkpoint, out), args.seeds,
                                            args.seconds)
    except InputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    ends = {f"{a}-{b}": (a, b) for a, b in pairs}
    for row in rows:
        if row["classifier_pad"] is not None:
            row["along"], row["off"] = placed_on_pair(row["classifier_pad"], *ends[row["emotion"]])
    print(f"{shown_path(args.run_file, ROOT)} (checkpoint {shown_path(checkpoint, ROOT)}), "
          f"midpoints of {len(pairs)} pairs, {args.seconds:g} s, seeds {args.seeds}, "
          f"tempo >= {args.min_tempo:g}, stride >= {args.min_stride:g}")
    print("| pair | seed | survived (s) | classifier: PAD, nearest preset | along / off | "
          "independent reader |\n|---|---|---|---|---|---|")
    for row in rows:
        survived = ("reference" if row["seed"] is None else
                    f"{row['survived_seconds']:.1f}{' (fell)' if row['fell'] else ''}")
        pad = row["classifier_pad"]
        reading = ("–" if pad is None else
                   f"({', '.join(f'{v:+.2f}' for v in pad)}) {row['classifier_emotion']}")
        placed = "–" if pad is None else f"{row['along']:.2f} / {row['off']:.2f}"
        print(f"| {row['emotion']} | {'–' if row['seed'] is None else row['seed']} | {survived} | "
              f"{reading} | {placed} | {row['reader_emotion']} ({row['reader_probability']:.2f}) |")
    played = [row for row in rows if row["seed"] is not None]
    walked = [label for label in ends
              if all(r["survived_seconds"] >= args.seconds - 1e-6 for r in played
                     if r["emotion"] == label)]
    print(f"\nwalked {args.seconds:g} s from every seed: {len(walked)} of {len(ends)} "
          f"({', '.join(walked) or 'none'})")
    if args.json:
        with atomic_write(args.json) as handle:
            json.dump({"run_file": str(args.run_file), "checkpoint": str(checkpoint),
                       "seconds": args.seconds, "seeds": args.seeds, "rows": rows}, handle, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
