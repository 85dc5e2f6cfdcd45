"""What ``--mocap`` can load: the baseline of a session (thesis Table 6.1, Listing 5.4).

A DeepMimic motion or a BVH (converted on load) plays on the kinematic
character; a policy run file plays its policy on a simulated character beside
the reference motion it imitates (physics mode).  The control window's File > Open
loads the same way, in a thread (:func:`open_in_background`), and reports with the
messages of :mod:`eemc.app.messages`.
"""
from __future__ import annotations

import json
import os
import queue
import subprocess
import sys
import threading
from dataclasses import dataclass
from pathlib import Path

from eemc.app.messages import SourceFailed, SourceOpened
from eemc.errors import InputError
from eemc.motion import Motion

REPO = Path(__file__).resolve().parents[2]
"""The checkout (the working folder of the checkpoint-converting child Python)."""


@dataclass(frozen=True, eq=False)
class KinematicSource:
    """A motion for the kinematic controller (a DeepMimic file, or a converted BVH)."""

    path: Path
    motion: Motion


@dataclass(frozen=True, eq=False)
class PolicySource:
    """A policy run file (thesis Listing 5.4) with its policy and reference motion loaded."""

    path: Path
    run: object
    """The :class:`eemc.sim.policy_run.RunFile`."""
    policy: object
    """From :func:`eemc.sim.policy_run.load_policy`: a DeepMimic policy
    (:class:`eemc.sim.deepmimic_policy.DeepMimicPolicy`) or a Spacetime Bounds one
    (:class:`spacetime.character.SpacetimePolicy`)."""
    reference: Motion


def is_policy_run_file(path: Path) -> bool:
    """Whether a ``.json`` file is a policy run file (Listing 5.4) rather than a motion."""
    if path.suffix.lower() != ".json" or not path.is_file():
        return False
    try:
        data = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        return False  # the motion loader reports the problem
    return isinstance(data, dict) and "Frames" not in data and (
        "policy_format" in data or "ckpt" in data or "env_name" in data)


def load_source(path: str | os.PathLike) -> KinematicSource | PolicySource:
    """The baseline of a session: a DeepMimic motion, a BVH (converted) or a policy run file.

    Raises:
        InputError: a missing or malformed file, a run file whose policy or reference
            motion is missing, a policy format the application cannot play.
    """
    from eemc.loading import load_any_motion

    path = Path(path)
    if not is_policy_run_file(path):
        motion = load_any_motion(path)
        if motion.num_frames < 2 or motion.duration <= 0:
            raise InputError("the motion needs at least two frames to play", path)
        from eemc.lma import check_long_enough

        check_long_enough(motion, path=path)        # the synthesizer's baseline needs one window
        return KinematicSource(path, motion)
    from eemc.sim import policy_run

    run = policy_run.load_run_file(path)
    if run.policy_format == "deepmimic_tf_checkpoint":
        _convert_checkpoint_in_subprocess(run)
    policy, reference = policy_run.load_policy(run)
    return PolicySource(path, run, policy, reference)


def open_in_background(path: str | os.PathLike, outbox: queue.Queue) -> threading.Thread:
    """:func:`load_source` in a thread (a BVH's conversion, a policy's checkpoint take
    seconds): posts :class:`~eemc.app.messages.SourceOpened` or, with the one line that
    ``--mocap`` would print, :class:`~eemc.app.messages.SourceFailed` on ``outbox``."""

    def load() -> None:
        try:
            outbox.put(SourceOpened(load_source(path)))
        except InputError as exc:
            outbox.put(SourceFailed(str(path), str(exc)))
        except Exception as exc:  # noqa: BLE001 - shown in the window, not as a traceback
            outbox.put(SourceFailed(str(path), f"{path}: cannot open ({exc.__class__.__name__}: "
                                               f"{exc})"))

    thread = threading.Thread(target=load, name="eemc-live-open", daemon=True)
    thread.start()
    return thread


def _convert_checkpoint_in_subprocess(run) -> None:
    """Fill the npz cache of a TensorFlow checkpoint in a child process.

    TensorFlow and PyBullet's GUI crash when loaded in one process, so the
    application never imports TensorFlow: a checkpoint not yet in the cache is
    read once by a child Python, and this process loads the npz it writes.
    """
    from eemc.sim import policy_run

    code = ("import sys; from eemc.sim import policy_run as p, deepmimic_policy as d; "
            "d.load_checkpoint_cached(sys.argv[1], p.cache_root() / 'policies')")
    from eemc.sim import deepmimic_policy as dmp

    entry, _ = dmp.checkpoint_cache_folder(run.policy_path, policy_run.cache_root() / "policies")
    if (entry / dmp.MANIFEST_NAME).is_file():
        return  # load_checkpoint_cached reads it without TensorFlow
    result = subprocess.run([sys.executable, "-c", code, str(run.policy_path)],
                            cwd=REPO, capture_output=True, text=True)
    if result.returncode != 0:
        last = (result.stderr.strip().splitlines() or ["unknown error"])[-1]
        raise InputError(f"cannot read the policy checkpoint ({last})", run.policy_path)
