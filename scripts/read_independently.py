"""The independent reader's reading of motion files (``docs/reader.md``).

    python scripts/read_independently.py FILE... [--reader models/reader]

For each file (a DeepMimic motion, a BVH, or a ``play --record`` recording: anything
:func:`eemc.loading.load_any_motion` opens) prints the reader's nearest preset, its expected
PAD and the three labelled emotions it finds most likely.  A check beside ``classify``, not
a replacement: the reader is never used to make an edit.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))


def main(argv: list[str] | None = None) -> int:
    from eemc.errors import InputError
    from eemc.loading import load_any_motion
    from eemc.pose_reader import DEFAULT_READER_DIR, load_reader

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("files", nargs="+", type=Path)
    parser.add_argument("--reader", type=Path, default=DEFAULT_READER_DIR)
    args = parser.parse_args(argv)
    try:
        reader = load_reader(args.reader)
        for path in args.files:
            reading = reader.read(load_any_motion(path))
            likely = sorted(reading.probabilities.items(), key=lambda item: -item[1])[:3]
            print(f"{path}: {reading.emotion} ("
                  + ", ".join(f"{v:+.2f}" for v in reading.pad) + "); "
                  + ", ".join(f"{name} {p:.2f}" for name, p in likely))
    except InputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
