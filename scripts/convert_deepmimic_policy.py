"""Convert a DeepMimic TensorFlow checkpoint to actor.npz + manifest.json (needs TensorFlow once).

    python scripts/convert_deepmimic_policy.py CKPT OUT_DIR

CKPT is a checkpoint prefix (``.../humanoid3d_walk.ckpt``), as a path or relative
to pybullet_data (``data/policies/humanoid3d/humanoid3d_walk.ckpt``).  A run file
can then use the folder with ``"policy_format": "deepmimic_npz"``, and runs
without TensorFlow.  See :func:`eemc.sim.deepmimic_policy.convert_checkpoint`.
"""
from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from eemc.errors import InputError  # noqa: E402
from eemc.sim import deepmimic_policy as dmp  # noqa: E402
from eemc.sim.policy_run import pybullet_data_path  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("checkpoint", help="checkpoint prefix, a path or relative to pybullet_data")
    parser.add_argument("output", type=Path, help="folder to write actor.npz and manifest.json to")
    args = parser.parse_args(argv)
    prefix = Path(args.checkpoint)
    if not prefix.with_name(prefix.name + ".index").is_file() and not prefix.is_absolute():
        prefix = pybullet_data_path() / prefix
    given = sys.argv[1:] if argv is None else argv
    command = shlex.join(["python", "scripts/convert_deepmimic_policy.py", *given])
    try:
        actor = dmp.convert_checkpoint(prefix, args.output, command=command)
    except InputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(f"wrote {args.output}: layers {actor.layer_sizes}, from {prefix}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
