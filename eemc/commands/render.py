"""``render IN -o OUT.gif|mp4|png [--compare OTHER]``: a motion to a GIF, MP4 or contact sheet."""
from __future__ import annotations

import argparse
from eemc.commands import add_overwrite_input, guarded_inputs

HELP = "render a motion (DeepMimic or BVH) headlessly to a GIF, an MP4 or a PNG contact sheet"


def _size(text: str) -> tuple[int, int]:
    try:
        width, height = (int(part) for part in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected WIDTHxHEIGHT such as 320x240, got {text!r}")
    return width, height


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from eemc.render import RENDERERS, RenderConfig

    add_overwrite_input(parser)
    defaults = RenderConfig()
    parser.add_argument("input", metavar="IN", help="motion file: DeepMimic .json/.txt or .bvh")
    parser.add_argument("-o", "--output", required=True, metavar="OUT",
                        help="output file; its suffix picks the format: .gif, .mp4 or "
                             ".png (a contact sheet)")
    parser.add_argument("--compare", metavar="OTHER",
                        help="a reference motion drawn in orange beside the main (green) character")
    parser.add_argument("--size", type=_size, default=(defaults.width, defaults.height),
                        metavar="WxH",
                        help=f"frame size in pixels (default {defaults.width}x{defaults.height})")
    parser.add_argument("--fps", type=float, default=defaults.fps,
                        help=f"frames per second of a GIF or MP4 (default {defaults.fps:g})")
    parser.add_argument("--seconds", type=float, default=None,
                        help="playback time to render (default: one pass of the longer motion)")
    parser.add_argument("--frames", type=int, default=defaults.sheet_frames,
                        help=f"frames on a contact sheet (default {defaults.sheet_frames})")
    parser.add_argument("--columns", type=int, default=defaults.sheet_columns,
                        help=f"contact sheet frames per row (default {defaults.sheet_columns})")
    parser.add_argument("--renderer", choices=RENDERERS, default=defaults.renderer,
                        help="tiny: CPU TinyRenderer (default); egl: PyBullet's EGL plugin, "
                             "faster for big frames or on a GPU")


def run(args: argparse.Namespace) -> int:
    from eemc.loading import load_any_motion
    from eemc.render import RenderConfig, output_kind, render_motion

    from eemc.files import check_output

    output_kind(args.output)  # a wrong suffix fails before any loading
    check_output(args.output, "the output", (), guarded_inputs(args, args.input, args.compare))
    config = RenderConfig(width=args.size[0], height=args.size[1], fps=args.fps,
                          seconds=args.seconds, sheet_frames=args.frames,
                          sheet_columns=args.columns, renderer=args.renderer)
    config.validate()
    motion = load_any_motion(args.input)
    reference = load_any_motion(args.compare) if args.compare else None
    report = render_motion(motion, args.output, config, reference)
    length = ("" if report.kind == "sheet"
              else f", {report.num_frames / config.fps:.2f} s of animation at {config.fps:g} fps")
    print(f"wrote {report.path}: {report.num_frames} frames of {report.image_width}x"
          f"{report.image_height} px{length}; rendering took {report.wall_seconds:.1f} s")
    return 0
