"""Start a PPO run of ours from a DeepMimic policy: its actor and critic as a checkpoint folder.

    python scripts/deepmimic_warm_start.py data/train_args/deepmimic_walk_sad.json \\
        --out models/policies/deepmimic_walk_init
    python scripts/train.py data/train_args/deepmimic_walk_sad.json --id deepmimic_walk_sad \\
        --init models/policies/deepmimic_walk_init --workers 2

The arguments file's environment must speak DeepMimic's state and action
(``env_args.io: "deepmimic"``, ``model_args.with_ffc: false``, hidden sizes 1024, 512);
``--checkpoint`` names the DeepMimic checkpoint prefix (default the shipped walk's, relative
to pybullet_data).  See :mod:`spacetime.deepmimic_warm_start`.
"""
from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from eemc.errors import InputError  # noqa: E402
from eemc.sim.policy_run import pybullet_data_path  # noqa: E402

DEFAULT_CHECKPOINT = "data/policies/humanoid3d/humanoid3d_walk.ckpt"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("arguments", metavar="ARGS.json", help="the training arguments file")
    parser.add_argument("--out", type=Path, required=True, help="the checkpoint folder to write")
    parser.add_argument("--checkpoint", default=DEFAULT_CHECKPOINT,
                        help=f"DeepMimic checkpoint prefix (default {DEFAULT_CHECKPOINT})")
    args = parser.parse_args(argv)
    from spacetime import deepmimic_warm_start as dws
    from spacetime import launch

    prefix = Path(args.checkpoint)
    if not prefix.with_name(prefix.name + ".index").is_file() and not prefix.is_absolute():
        prefix = pybullet_data_path() / prefix
    given = sys.argv[1:] if argv is None else argv
    try:
        training = launch.read_arguments(args.arguments)
        if training.env_args.get("io") != "deepmimic" or training.model_args.get("with_ffc", True):
            raise InputError('a DeepMimic warm start needs env_args "io": "deepmimic" and '
                             'model_args "with_ffc": false', args.arguments)
        config = launch.ppo_config(training)
        metadata = {"env_name": training.env_name, "env_args": training.env_args,
                    "model_args": training.model_args, "train_args": training.train_args,
                    "command": shlex.join(["python", "scripts/deepmimic_warm_start.py", *given])}
        dws.write_warm_start(prefix, args.out, config, metadata)
    except InputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(f"wrote {args.out}: the DeepMimic policy {prefix.name} as iteration 0 of a run "
          f"of {args.arguments}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
