"""Train a motion-learning policy: ``python scripts/train.py ARGS.json [--id NAME] [--workers N] [--ckpt PATH | --init PATH] [--iters N]``.

ARGS.json holds ``env_name``, ``env_args``, ``model_args`` and ``train_args``
(thesis Table 5.5, Listing 5.3; see :mod:`spacetime.launch`).  Output goes to
``models/policies/NAME/`` (``--out`` changes the parent folder).  ``--ckpt``
resumes a run exactly, e.g. ``--ckpt models/policies/walk``; ``--init`` starts a new run
from another's policy (a warm start: its networks, observation normaliser and action
noise, with fresh optimisers and counters), e.g. an emotion walk from the shipped walk.
"""
from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("arguments", metavar="ARGS.json", help="training arguments file")
    parser.add_argument("--id", dest="run_id", help="run name (default: the task), the output folder")
    parser.add_argument("--workers", type=int, default=None,
                        help="rollout worker processes (default: all CPU cores)")
    parser.add_argument("--ckpt", help="checkpoint or run folder to resume from")
    parser.add_argument("--init", help="checkpoint or run folder a new run starts from (its "
                        "networks and normaliser: a warm start, e.g. --init models/policies/walk)")
    parser.add_argument("--iters", type=int, default=None,
                        help="stop at this many iterations in total (default: train_args.iter_num)")
    parser.add_argument("--out", default=None,
                        help="parent folder of runs (default models/policies; resuming with "
                             "--ckpt and no --id: the run's own folder)")
    parser.add_argument("--seed", type=int, default=None, help="overrides train_args.seed")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.add_argument("--backend", choices=("local", "ray"), default="local",
                        help="rollout workers as local subprocesses (default) or Ray actors "
                             "(pip install -e .[ray]); the same results for the same seeds")
    parser.add_argument("--address", default=None,
                        help="with --backend ray: the cluster's address (default: a local Ray)")
    args = parser.parse_args(argv)

    os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "2")
    from eemc.errors import InputError
    from spacetime.launch import run_training

    try:
        result = run_training(args.arguments, run_id=args.run_id, workers=args.workers,
                              ckpt=args.ckpt, init=args.init, iterations=args.iters, out=args.out,
                              seed=args.seed, progress=not args.no_progress,
                              backend=args.backend, address=args.address)
    except InputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130
    print(f"stopped at iteration {result['iteration']} after {result['total_samples']} samples, "
          f"{result['wall_seconds'] / 3600:.2f} h; survival milestones: {result['milestones']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
