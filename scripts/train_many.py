"""Train several motion-learning policies at once, each a Ray task: ``python scripts/train_many.py ARGS.json...``.

    python scripts/train_many.py data/train_args/walk_sad.json data/train_args/walk_tired.json \\
        [--init models/policies/walk] [--workers 1] [--iters N] [--out models/policies] \\
        [--address ray://head:10001]

Each arguments file (as ``scripts/train.py`` takes) is one run, named after the file
(``walk_sad``), written to ``OUT/NAME/``.  A run whose folder already has checkpoints is
resumed exactly (``--ckpt``); a new one starts from ``--init`` if given (a warm start).
So the same command, run again after an interruption, carries on where every run left off.

Each run is a Ray task that reserves ``--workers`` CPUs and steps its environments in that
many local subprocesses (the ``local`` backend of ``scripts/train.py``), so Ray queues runs
until CPUs are free and no run waits on another's workers.  ``--address`` sends the tasks
to a cluster, whose nodes need this repository installed (``pip install -e .[ray]``) and the
``--out`` folder on a shared file system; without it Ray starts on this machine.  One line per
run reports its iterations, samples, hours and survival milestones, or its error; the exit
status is 1 if any run failed.  Needs Ray (``pip install -e .[ray]``).
"""
from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))


def run_plan(arguments_files: list[str], out: Path, init: str | None) -> list[dict]:
    """Per arguments file: its run name, folder, and whether it resumes or starts (and from
    what).  Two files with one name are refused (they would share a folder)."""
    from eemc.errors import InputError

    plans, names = [], set()
    for path in arguments_files:
        name = Path(path).stem
        if name in names:
            raise InputError(f"two arguments files are named {name!r}; runs are named after "
                             "their files", path)
        names.add(name)
        run_dir = out / name
        resume = (run_dir / "checkpoints" / "latest.json").is_file()
        plans.append({"arguments": str(path), "id": name, "run_dir": str(run_dir),
                      "ckpt": str(run_dir) if resume else None,
                      "init": None if resume else init})
    return plans


def train_one(plan: dict, workers: int, iterations: int | None, out: str, seed: int | None) -> dict:
    """One run of :func:`run_plan`, in this process; its final metrics, or its error."""
    os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "2")
    from eemc.errors import InputError
    from spacetime.launch import run_training

    try:
        result = run_training(plan["arguments"], run_id=plan["id"], workers=workers,
                              ckpt=plan["ckpt"], init=plan["init"], iterations=iterations,
                              out=out, seed=seed, progress=False)
    except InputError as exc:
        return {"id": plan["id"], "error": str(exc)}
    return {"id": plan["id"], **{key: result[key] for key in
                                 ("iteration", "total_samples", "wall_seconds", "milestones")}}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("arguments", nargs="+", metavar="ARGS.json", help="training arguments files")
    parser.add_argument("--init", help="checkpoint or run folder the new runs start from")
    parser.add_argument("--workers", type=int, default=1,
                        help="rollout subprocesses (and CPUs reserved) per run (default 1)")
    parser.add_argument("--iters", type=int, default=None,
                        help="stop each run at this many iterations in total")
    parser.add_argument("--out", type=Path, default=REPO / "models" / "policies",
                        help="parent folder of the runs")
    parser.add_argument("--seed", type=int, default=None, help="overrides each train_args.seed")
    parser.add_argument("--address", default=None, help="a Ray cluster's address (default: local)")
    args = parser.parse_args(argv)
    from eemc.errors import InputError

    try:
        if args.workers < 1:
            raise InputError("--workers must be at least 1")
        plans = run_plan(args.arguments, args.out, args.init)
        from spacetime.ray_workers import ensure_ray
    except InputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    import ray

    ensure_ray(args.address)
    task = ray.remote(num_cpus=args.workers)(train_one)
    pending = {task.remote(plan, args.workers, args.iters, str(args.out), args.seed): plan
               for plan in plans}
    for plan in plans:
        start = (f"resuming {plan['ckpt']}" if plan["ckpt"] else
                 f"from {plan['init']}" if plan["init"] else "from scratch")
        print(f"{plan['id']}: {start}", flush=True)
    failed = 0
    while pending:
        done, _ = ray.wait(list(pending), num_returns=1)
        plan = pending.pop(done[0])
        try:
            result = ray.get(done[0])
        except ray.exceptions.RayError as exc:
            result = {"id": plan["id"], "error": f"the task failed: {exc}"}
        if "error" in result:
            failed += 1
            print(f"{result['id']}: error: {result['error']}", flush=True)
        else:
            print(f"{result['id']}: stopped at iteration {result['iteration']} after "
                  f"{result['total_samples']} samples, {result['wall_seconds'] / 3600:.2f} h; "
                  f"survival milestones: {result['milestones']}", flush=True)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
