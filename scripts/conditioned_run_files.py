"""Run files for a PAD-conditioned policy: one per reference it was trained on, and a list.

    python scripts/conditioned_run_files.py CHECKPOINT [--name walk_pad] [--out data/policies]
                                            [--base data/policies/walk.json]

A conditioned checkpoint (``env_args.references``, ``spacetime/conditioning.py``) plays
one reference at a time with its PAD.  For each reference of its training arguments this
writes ``OUT/NAME_<emotion>.json`` (``env_args``: the reference as ``motion_file`` and its
``pad``), and ``OUT/NAME.json``: the ``--base`` run file (the unedited walk) with those as
its ``emotion_policies``, so that::

    python -m eemc play data/policies/walk_pad.json --emotion sad --headless
    python benchmarks/emotion_policies.py data/policies/walk_pad.json

play and read the conditioned policy as the separate emotion policies are played and read.
Where the base run file lists a separate policy for an emotion, on the same reference, that
says ``"takes_over_state": false`` (a reference of another gait, e.g. Happy's Bandai walk: the
character starts from the reference's state when switched to), the conditioned one says so too.
Paths are written relative to the repository where they are inside it.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from eemc.emotions import closest_emotion  # noqa: E402
from eemc.errors import InputError  # noqa: E402
from eemc.files import atomic_write, shown_path  # noqa: E402


def _keeps_own_state(base_run, emotion: str, motion: Path) -> bool:
    """True where the base run file (an :class:`eemc.sim.policy_run.RunFile`) names a separate
    policy for ``emotion``, on the reference ``motion``, that does not take over the state."""
    from eemc.sim.policy_run import load_run_file

    separate = base_run.emotion_policy(emotion)
    if separate is None:
        return False
    separate = load_run_file(separate)
    return separate.motion_path == motion.resolve() and not separate.takes_over_state


def run_files(checkpoint: Path, name: str, base: Path) -> dict[str, dict]:
    """{file name: run file contents} for ``checkpoint``'s references and the list."""
    from eemc.sim.policy_run import load_run_file
    from spacetime import checkpoints, conditioning
    from spacetime.env import resolve_data_path

    folder = checkpoints.resolve(checkpoint)
    env_args = checkpoints.open_checkpoint(folder).manifest.get("metadata", {}).get("env_args", {})
    if "references" not in env_args:
        raise InputError("the checkpoint was not trained on references (not PAD-conditioned)", folder)
    try:
        listed = json.loads(base.read_text())
    except (OSError, ValueError) as exc:
        raise InputError(f"cannot read the base run file ({exc})", base) from None
    base_run = load_run_file(base)
    files, emotions = {}, {}
    for motion, pad in conditioning.reference_entries(env_args["references"]):
        motion = resolve_data_path(motion)
        emotion = closest_emotion(pad).name
        file_name = f"{name}_{emotion.lower()}.json"
        files[file_name] = {
            "env_name": "spacetime",
            "env_args": {"task": env_args.get("task", "walk"),
                         "self_collision": bool(env_args.get("self_collision", True)),
                         "motion_file": shown_path(motion, REPO),
                         "pad": [float(v) for v in pad]},
            "policy_format": "spacetime_ppo", "ckpt": shown_path(folder, REPO)}
        if _keeps_own_state(base_run, emotion, motion):
            files[file_name]["takes_over_state"] = False
        emotions[emotion] = file_name
    listed["emotion_policies"] = emotions
    files[f"{name}.json"] = listed
    return files


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("checkpoint", type=Path, help="a run folder or checkpoint of a conditioned run")
    parser.add_argument("--name", default="walk_pad")
    parser.add_argument("--out", type=Path, default=REPO / "data" / "policies")
    parser.add_argument("--base", type=Path, default=REPO / "data" / "policies" / "walk.json",
                        help="the run file whose policy plays the unedited walk")
    args = parser.parse_args(argv)
    try:
        files = run_files(args.checkpoint, args.name, args.base)
    except InputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    args.out.mkdir(parents=True, exist_ok=True)
    for file_name, contents in files.items():
        with atomic_write(args.out / file_name) as handle:
            json.dump(contents, handle, indent=2)
            handle.write("\n")
        print(args.out / file_name)
    return 0


if __name__ == "__main__":
    sys.exit(main())
