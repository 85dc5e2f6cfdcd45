"""``python -m eemc export IN.json -o OUT.bvh``: a motion as a humanoid3d-shaped BVH.

The file is in metres (``--units cm`` for centimetres), Y up, the character
facing +X at rest; see :mod:`eemc.export` and docs/conversion.md (Blender import).
"""
from __future__ import annotations

import argparse

from eemc.export import UNITS_PER_METRE, export_motion_bvh
from eemc.loading import load_any_motion
from eemc.commands import add_overwrite_input, guarded_inputs

HELP = "export a motion (DeepMimic JSON or BVH) as a humanoid3d-skeleton BVH file"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("input", metavar="IN.json", help="motion to export (.json, .txt or .bvh)")
    parser.add_argument("-o", "--output", required=True, metavar="OUT.bvh", help="BVH file to write")
    parser.add_argument("--units", choices=sorted(UNITS_PER_METRE), default="m",
                        help="length unit of the BVH file (default: %(default)s)")
    add_overwrite_input(parser)


def run(args: argparse.Namespace) -> int:
    from eemc.files import check_output

    check_output(args.output, "the output", (".bvh",), guarded_inputs(args, args.input))
    motion = load_any_motion(args.input)
    export_motion_bvh(motion, args.output, units=args.units)
    print(f"wrote {args.output}: {motion.num_frames} frames at {motion.fps:.3g} fps, units {args.units}")
    return 0
