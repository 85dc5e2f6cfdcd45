"""Drive the per-frame controller from your own loop, the way a game embeds EEMC.

    python examples/game_loop.py                       # the bundled neutral walk, 4 s
    python examples/game_loop.py --seconds 2 --fps 30 walk.json

Your engine owns the loop and the character's pose each frame (from its
animation system or its physics); EEMC edits that pose.  Here the "engine"
plays the baseline walk with a fixed time step; the emotion changes from Sad to
Happy half-way (the controller cross-fades, thesis §4.3.2) and the edited
poses are checked and timed.  In a game you would hand ``edited`` to your
renderer instead of collecting it.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

# Run from a checkout without installing EEMC (as scripts/ do).
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from eemc.emotions import PRESETS  # noqa: E402
from eemc.errors import InputError  # noqa: E402
from eemc.loading import load_any_motion  # noqa: E402
from eemc.synthesis.frame_synthesizer import FrameSynthesizer  # noqa: E402

DEFAULT_MOTION = Path(__file__).resolve().parents[1] / "data" / "motions" / "bandai_walk_neutral.json"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("motion", nargs="?", default=str(DEFAULT_MOTION),
                        help="the character's animation (looping DeepMimic motion or BVH)")
    parser.add_argument("--seconds", type=float, default=4.0, help="game time to run")
    parser.add_argument("--fps", type=float, default=30.0, help="game frames per second")
    args = parser.parse_args(argv)
    try:
        animation = load_any_motion(args.motion)
    except InputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2

    # Start-up (once, at load time): the baseline's features are recorded from
    # one pass of the animation (thesis §5.5) and the IK solver starts.
    with FrameSynthesizer(animation) as controller:
        controller.set_target(PRESETS["Sad"], method="ae", now=0.0)
        step = 1.0 / args.fps
        num_frames = int(round(args.seconds * args.fps))
        frame_ms = []
        for frame in range(num_frames):
            now = frame * step
            if frame == num_frames // 2:
                controller.set_target(PRESETS["Happy"], method="ae", now=now)
            # The engine's pose for this frame (one-frame Motion); a looping clip wraps.
            pose = animation.sample(np.array([now % animation.duration]))
            start = time.perf_counter()
            edited = controller.edit(pose, now)
            frame_ms.append(1000.0 * (time.perf_counter() - start))
            if not np.all(np.isfinite(edited.joint_quaternions)):
                print(f"error: frame {frame} produced a non-finite pose", file=sys.stderr)
                return 1
            state = controller.state(now)  # what is applied now (mid-cross-fade after a switch)
    times = np.array(frame_ms)
    print(f"{num_frames} frames at {args.fps:g} fps: edit time median {np.median(times):.1f} ms, "
          f"95th percentile {np.percentile(times, 95):.1f} ms, max {times.max():.1f} ms")
    print(f"emotion switched Sad -> Happy at {num_frames // 2 * step:.2f} s; "
          f"final intensity {state.intensity:.2f}, coefficients {state.coefficients.to_dict()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
