"""Which spacetime bounds end a policy's training episodes: ``python scripts/bound_violations.py CKPT ARGS.json``.

    python scripts/bound_violations.py models/policies/deepmimic_walk_init/checkpoints/iter_000000 \\
        data/train_args/deepmimic_walk_tired.json [--episodes 30] [--bound data/bounds/default.txt]

Plays the checkpoint's deterministic policy (the Gaussian's mean) in the arguments file's
environment in training mode (episodes end where the state leaves the bounds), from the
start phases of seeds 0 .. N-1, and prints the mean episode length and, per bounded
channel (``spacetime.bounds.CHANNELS``), how many episodes it ended.  ``--bound`` and
``--motion`` (or ``--task``) replace the file's bounds and reference (what a looser bound would change).  What to loosen or train for; a
report, not a test.
"""
from __future__ import annotations

import argparse
import collections
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from eemc.errors import InputError  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("checkpoint", help="a checkpoint, checkpoints/ or run folder")
    parser.add_argument("arguments", metavar="ARGS.json", help="the training arguments file")
    parser.add_argument("--episodes", type=int, default=30)
    parser.add_argument("--bound", default=None, help="a bounds file instead of the file's")
    parser.add_argument("--motion", default=None, help="a reference motion instead of the file's")
    parser.add_argument("--task", default=None,
                        help="the task's reference (humanoid3d_TASK.txt, e.g. walk) instead of the file's")
    args = parser.parse_args(argv)
    from spacetime import checkpoints, launch
    from spacetime.env import MAX_EPISODE_SECONDS, make_env

    try:
        training = launch.read_arguments(args.arguments)
        snapshot = checkpoints.load_policy(args.checkpoint)
        env_args = dict(training.env_args)
        if args.task is not None:
            env_args.pop("motion", None)
        for key in ("bound", "motion", "task"):
            if getattr(args, key) is not None:
                env_args[key] = getattr(args, key)
        env = make_env(env_args, training.model_args.get("with_ffc", True), mode="train")
    except InputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    ended: collections.Counter = collections.Counter()
    lengths = []
    try:
        for seed in range(args.episodes):
            observation, _ = env.reset(seed=seed)
            steps, info = 0, {}
            while True:
                observation, _, terminated, truncated, info = env.step(snapshot.act(observation)[0])
                steps += 1
                if terminated or truncated:
                    break
            lengths.append(steps * env.control_dt)
            ended.update(info.get("bound_violations", ["(fell)"] if terminated else ["(20 s)"]))
    finally:
        env.close()
    print(f"{args.checkpoint} in {args.arguments} (bounds {env_args['bound']}, reference "
          f"{env_args.get('motion', env_args.get('task'))}), training mode, "
          f"{args.episodes} episodes: mean {sum(lengths) / len(lengths):.2f} s of at most "
          f"{MAX_EPISODE_SECONDS:g} s")
    for channel, count in ended.most_common():
        print(f"  {channel}: {count}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
