"""``python -m eemc convert``: a BVH (Bandai, Mixamo, LaFAN1, CMU, Rigify, or mapped) to a DeepMimic motion file.

One file:    ``python -m eemc convert IN.bvh -o OUT.json [--loop]``
A folder:    ``python -m eemc convert --input-dir DIR --output-dir DIR [--jobs N]``
"""
from __future__ import annotations

import argparse
import sys

from eemc.conversion import convert_directory, convert_file
from eemc.cycles import LoopConfig
from eemc.errors import InputError
from eemc.commands import add_backend_arguments, add_overwrite_input, guarded_inputs

HELP = ("convert BVH clips (Bandai, CMU, Mixamo, LaFAN1, Rigify, or any rig with --skeleton-map) "
        "to humanoid3d DeepMimic motion files (one file or a folder)")
EXIT_SOME_FAILED = 2


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("input", nargs="?", metavar="IN.bvh", help="one BVH file to convert")
    parser.add_argument("-o", "--output", metavar="OUT.json", help="motion file to write (with IN.bvh)")
    parser.add_argument("--input-dir", metavar="DIR", help="convert every .bvh under DIR (recursively)")
    parser.add_argument("--output-dir", metavar="DIR",
                        help="where batch outputs go, same relative paths as under --input-dir")
    parser.add_argument("--jobs", type=int, default=None, metavar="N",
                        help="worker processes for a folder (default: all CPU cores)")
    add_backend_arguments(parser, "a folder's files")
    parser.add_argument("--loop", action="store_true",
                        help='cut a seamless loop of whole gait cycles and mark it "Loop": "wrap"')
    parser.add_argument("--min-loop-seconds", type=float, default=LoopConfig.min_duration,
                        metavar="S", help="shortest loop to cut with --loop (default %(default)s s)")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.add_argument("--skeleton-map", metavar="MAP.json",
                        help="which joints of the BVH play which part (docs/conversion.md); "
                             "default: the built-in map (Bandai, Mixamo or LaFAN1, CMU, Rigify) "
                             "that fits")
    add_overwrite_input(parser)


def run(args: argparse.Namespace) -> int:
    loop = LoopConfig(min_duration=args.min_loop_seconds) if args.loop else None
    skeleton_map = None
    if args.skeleton_map is not None:
        from eemc.skeletons import load_map

        skeleton_map = load_map(args.skeleton_map)
    if args.input_dir is not None:
        if args.input is not None or args.output is not None or args.output_dir is None:
            raise InputError("give either IN.bvh -o OUT.json, or --input-dir DIR --output-dir DIR")
        if args.jobs is not None and args.jobs < 1:
            raise InputError(f"--jobs must be at least 1, not {args.jobs}")
        result = convert_directory(args.input_dir, args.output_dir, jobs=args.jobs, loop=loop,
                                   progress=not args.quiet, skeleton_map=skeleton_map,
                                   backend=args.backend, address=args.address)
        print(result.summary(), file=sys.stderr if result.failed else sys.stdout)
        return EXIT_SOME_FAILED if result.failed else 0
    if args.input is None or args.output is None or args.output_dir is not None:
        raise InputError("give either IN.bvh -o OUT.json, or --input-dir DIR --output-dir DIR")
    from eemc.files import check_output

    check_output(args.output, "the output", (".json", ".txt"), guarded_inputs(args, args.input))
    motion = convert_file(args.input, args.output, loop, skeleton_map)
    kind = "looping " if motion.loop else ""
    print(f"wrote {args.output}: {kind}{motion.num_frames} frames, {motion.duration:.2f} s, "
          f"{motion.root_speed():.2f} m/s")
    return 0
