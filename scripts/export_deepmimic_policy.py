"""Write a checkpoint trained with ``env_args.io: "deepmimic"`` as a DeepMimic policy folder.

    python scripts/export_deepmimic_policy.py models/policies/deepmimic_walk_sad/checkpoints/best \\
        models/policies/deepmimic_walk_sad/actor --run-file data/policies/deepmimic_walk_sad.json

The folder (actor.npz + manifest.json) plays with ``"policy_format": "deepmimic_npz"``
on DeepMimic's own character and control loop, computing the checkpoint's actions
(:func:`spacetime.deepmimic_warm_start.export_actor`).  ``--run-file`` also writes the
run file that plays it: its reference (the run's ``env_args.motion``), self-collision
as trained, the folder's path relative to the repository.
"""
from __future__ import annotations

import argparse
import json
import shlex
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from eemc.errors import InputError  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("checkpoint", help="a checkpoint, checkpoints/ or run folder")
    parser.add_argument("output", type=Path, help="folder to write actor.npz and manifest.json to")
    parser.add_argument("--run-file", type=Path, default=None,
                        help="also write a run file (deepmimic_npz) playing the folder")
    args = parser.parse_args(argv)
    from eemc.sim import deepmimic_policy as dmp
    from spacetime import checkpoints
    from spacetime import deepmimic_warm_start as dws

    given = sys.argv[1:] if argv is None else argv
    try:
        actor = dws.export_actor(args.checkpoint)
        folder = checkpoints.resolve(args.checkpoint)
        manifest = checkpoints.open_checkpoint(folder).manifest
        trainer = manifest["trainer"]
        metadata = manifest.get("metadata", {})
        source = {"checkpoint": str(folder), "iteration": trainer["iteration"],
                  "samples": trainer["total_samples"], "run_id": metadata.get("id"),
                  "reference": metadata.get("env_args", {}).get("motion"),
                  "init": metadata.get("init"), "origin": dmp.SOURCE_NOTE
                  + "; trained further by this project's PPO (spacetime/)"}
        dmp.save_actor(actor, args.output, source,
                       command=shlex.join(["python", "scripts/export_deepmimic_policy.py", *given]))
        if args.run_file is not None:
            write_run_file(args.run_file, args.output, metadata.get("env_args", {}))
    except InputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(f"wrote {args.output}: layers {actor.layer_sizes}, from {folder} "
          f"(iteration {trainer['iteration']})")
    return 0


def write_run_file(path: Path, folder: Path, env_args: dict) -> None:
    """A run file playing the converted ``folder`` on the reference it was trained on."""
    from eemc.files import atomic_write

    def named(file) -> str:
        file = Path(file).resolve()
        return str(file.relative_to(ROOT)) if file.is_relative_to(ROOT) else str(file)

    run = {"env_name": "deepmimic",
           "env_args": {"task": env_args.get("task", "walk"), "model": "humanoid3d",
                        "self_collision": bool(env_args.get("self_collision", False))},
           "policy_format": "deepmimic_npz", "ckpt": named(folder)}
    if env_args.get("motion") is not None:
        run["env_args"]["motion_file"] = named(ROOT / env_args["motion"])
    if env_args.get("offset_from") is not None:
        run["env_args"]["offset_from"] = env_args["offset_from"]
    with atomic_write(path) as handle:
        json.dump(run, handle, indent=2)
        handle.write("\n")


if __name__ == "__main__":
    raise SystemExit(main())
