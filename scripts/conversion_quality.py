"""Measure how faithfully Bandai clips convert to humanoid3d (see eemc.conversion_quality).

    python scripts/conversion_quality.py --data-dir /path/to/bandai \
        [--pattern '*_walk_*.bvh' --pattern '*_run_*.bvh'] [--markdown docs/x.md] [--json docs/x.json]

Prints one Markdown table row per motion content (walk, run, ...) and for all
clips; exits 1 if any clip misses the acceptance criteria of issue 2.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from eemc.conversion_quality import markdown_table, measure_files, summarise  # noqa: E402
from eemc.files import atomic_write  # noqa: E402

DEFAULT_PATTERNS = ("*_walk_*.bvh", "*_run_*.bvh")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--data-dir", required=True, type=Path, help="folder searched recursively")
    parser.add_argument("--pattern", action="append", metavar="GLOB",
                        help=f"file name patterns (default: {' '.join(DEFAULT_PATTERNS)})")
    parser.add_argument("--limit", type=int, default=None, help="measure at most N clips (every k-th)")
    parser.add_argument("--markdown", type=Path, help="also write the table to this Markdown file")
    parser.add_argument("--json", type=Path, help="also write per-clip figures and the summary as JSON")
    parser.add_argument("--skeleton-map", type=Path, metavar="MAP.json",
                        help="which joints play which part (default: the built-in map that fits)")
    args = parser.parse_args(argv)
    patterns = args.pattern or list(DEFAULT_PATTERNS)
    paths = sorted({p for pattern in patterns for p in args.data_dir.rglob(pattern)})
    if not paths:
        print(f"error: no file under {args.data_dir} matches {patterns}", file=sys.stderr)
        return 2
    if args.limit is not None and args.limit < len(paths):
        paths = paths[:: max(1, len(paths) // args.limit)][: args.limit]
    skeleton_map = None
    if args.skeleton_map is not None:
        from eemc.errors import InputError
        from eemc.skeletons import load_map

        try:
            skeleton_map = load_map(args.skeleton_map)
        except InputError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2
    results = measure_files(paths, skeleton_map=skeleton_map)
    rows = summarise(results)
    table = markdown_table(rows)
    print(table, end="")
    failing = [(r.path, r.error or "; ".join(r.quality.failures())) for r in results
               if r.error or r.quality.failures()]
    for path, reason in failing:
        print(f"failing: {Path(path).name}: {reason}")
    if args.markdown:
        with atomic_write(args.markdown) as handle:
            handle.write(f"Clips: {len(results)} under `{args.data_dir}` matching {patterns}\n\n{table}")
    if args.json:
        clips = [{"path": Path(r.path).name, "error": r.error,
                  "quality": r.quality.as_dict() if r.quality else None} for r in results]
        with atomic_write(args.json) as handle:
            json.dump({"patterns": patterns, "summary": rows, "clips": clips}, handle, indent=1)
    return 1 if failing else 0


if __name__ == "__main__":
    sys.exit(main())
