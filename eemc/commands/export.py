"""``python -m eemc export IN.json -o OUT.bvh [--like SOURCE.bvh]``: a motion as a BVH file.

Without ``--like`` the file has the humanoid3d skeleton, in metres (``--units cm`` for
centimetres), Y up, the character facing +X at rest (:mod:`eemc.export`).  With
``--like SOURCE.bvh`` an edit of a converted clip goes back onto the source's own
skeleton, units and axes (:mod:`eemc.rig_export`); docs/conversion.md (Blender import).
"""
from __future__ import annotations

import argparse

from eemc.errors import InputError
from eemc.export import UNITS_PER_METRE, export_motion_bvh
from eemc.loading import load_any_motion
from eemc.commands import add_overwrite_input, guarded_inputs

HELP = ("export a motion (DeepMimic JSON or BVH) as a BVH file: the humanoid3d skeleton, or "
        "with --like the skeleton of the BVH it was converted from")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("input", metavar="IN.json", help="motion to export (.json, .txt or .bvh)")
    parser.add_argument("-o", "--output", required=True, metavar="OUT.bvh", help="BVH file to write")
    parser.add_argument("--units", choices=sorted(UNITS_PER_METRE),
                        help="length unit of a humanoid3d BVH (default: m; with --like the "
                             "source's)")
    parser.add_argument("--like", metavar="SOURCE.bvh",
                        help="write onto this BVH's skeleton: the clip IN.json was converted "
                             "(and edited) from")
    parser.add_argument("--skeleton-map", metavar="MAP.json",
                        help="with --like: the map the source was converted with (default: the "
                             "built-in map that fits)")
    add_overwrite_input(parser)


def run(args: argparse.Namespace) -> int:
    from eemc.files import check_output

    inputs = [args.input] + ([args.like] if args.like else [])
    check_output(args.output, "the output", (".bvh",), guarded_inputs(args, *inputs))
    if args.like is None:
        if args.skeleton_map is not None:
            raise InputError("--skeleton-map needs --like SOURCE.bvh")
        units = args.units or "m"
        motion = load_any_motion(args.input)
        export_motion_bvh(motion, args.output, units=units)
        print(f"wrote {args.output}: {motion.num_frames} frames at {motion.fps:.3g} fps, units {units}")
        return 0
    if args.units is not None:
        raise InputError("--units cannot be used with --like: the file takes the source's units")
    from eemc.bvh import read_bvh, write_bvh
    from eemc.rig_export import export_like

    skeleton_map = None
    if args.skeleton_map is not None:
        from eemc.skeletons import load_map

        skeleton_map = load_map(args.skeleton_map)
    motion = load_any_motion(args.input)
    result = export_like(motion, read_bvh(args.like), args.like, skeleton_map)
    write_bvh(result.bvh, args.output)
    print(f"wrote {args.output}: {result.bvh.num_frames} frames on the skeleton of {args.like} "
          f"(tempo {result.tempo:.2f})")
    if result.fixed_joints:
        print("kept the source's values for joints with fewer than three rotation channels: "
              + ", ".join(result.fixed_joints))
    return 0
