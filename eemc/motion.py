"""The one ``Motion`` type, and DeepMimic motion JSON I/O (thesis Listing 5.2).

A ``Motion`` is a humanoid3d animation as arrays (F = number of frames):

- ``frame_durations`` (F,) seconds; frame i lasts until frame i+1.  The last
  frame's duration is kept as read (DeepMimic files usually end with 0) and is
  not part of the motion's duration.
- ``root_positions`` (F, 3) metres, world frame, Y up.
- ``root_rotations`` (F, 4) unit quaternions (x, y, z, w), root link in world.
- ``joint_quaternions`` (F, 8, 4) spherical joints in :data:`humanoid.SPHERICAL_JOINTS` order.
- ``hinge_angles`` (F, 4) radians, :data:`humanoid.HINGE_JOINTS` order.
- ``loop`` True for ``"Loop": "wrap"``, False for ``"none"``.

Arrays are validated once here (shapes, finiteness, unit quaternions) and
stored read-only; operations return new motions.  DeepMimic files store
quaternions as (w, x, y, z): the conversion happens only in this module.
"""
from __future__ import annotations

import dataclasses
import functools
import json
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from eemc import humanoid as hum
from eemc import rotations as rot
from eemc.errors import InputError
from eemc.files import atomic_write

QUATERNION_TOLERANCE = 1e-3
"""Largest accepted | |q| - 1 | for a Motion's quaternions (files keep ~6 decimals)."""

FILE_QUATERNION_NORMS = (0.5, 1.5)
"""Quaternion norms a DeepMimic file may hold; they are normalised on load.

DeepMimic normalises every quaternion it reads, and several hand-keyed files
in pybullet_data rely on it (humanoid3d_kick.txt has a norm of 0.58).  A norm
outside this band (a zero quaternion, a doubled one) is not a rotation and is
rejected as bad input.
"""


@dataclass(frozen=True, eq=False)
class Motion:
    """A humanoid3d motion; see the module docstring for fields, shapes and units."""

    frame_durations: np.ndarray
    root_positions: np.ndarray
    root_rotations: np.ndarray
    joint_quaternions: np.ndarray
    hinge_angles: np.ndarray
    loop: bool = False

    def __post_init__(self) -> None:
        # Written for few numpy calls: per-frame synthesis makes several one-frame motions a
        # frame, where numpy's cost is per call.  The arrays are copied once, then read-only.
        durations = np.array(self.frame_durations, dtype=float)
        if durations.ndim != 1 or durations.shape[0] < 1:
            raise ValueError("a motion needs at least one frame (frame_durations of shape (F,))")
        num_frames = durations.shape[0]
        values = {"frame_durations": durations}
        for name, shape in (("root_positions", (num_frames, 3)),
                            ("root_rotations", (num_frames, 4)),
                            ("joint_quaternions", (num_frames, hum.NUM_SPHERICAL, 4)),
                            ("hinge_angles", (num_frames, hum.NUM_HINGE))):
            value = np.array(getattr(self, name), dtype=float)
            if value.shape != shape:
                raise ValueError(f"{name} has shape {value.shape}, expected {shape}")
            values[name] = value
        flat = np.concatenate([value.reshape(num_frames, -1) for value in values.values()], axis=1)
        if not np.isfinite(flat).all():
            for name, value in values.items():   # the field and frame, for the message
                bad = ~np.isfinite(value.reshape(num_frames, -1))
                if bad.any():
                    frame = int(np.argwhere(bad)[0, 0])
                    raise ValueError(f"{name} has a NaN or infinite value at frame {frame}")
        if (durations < 0).any() or (num_frames > 1 and (durations[:-1] <= 0).any()):
            raise ValueError("frame durations must be positive (the last may be 0)")
        # both fields' quaternions, columns 4 to 40 of ``flat`` (after the duration and the
        # root position), as one (F, 9, 4) array: one norm test, one normalisation
        quaternions = flat[:, 4:8 + 4 * hum.NUM_SPHERICAL].reshape(num_frames, -1, 4)
        norm_error = np.abs(np.sqrt((quaternions * quaternions).sum(axis=-1)) - 1.0)
        if (norm_error > QUATERNION_TOLERANCE).any():
            for name, columns in (("root_rotations", slice(0, 1)),
                                  ("joint_quaternions", slice(1, None))):
                bad = norm_error[:, columns] > QUATERNION_TOLERANCE
                if bad.any():
                    frame = int(np.argwhere(bad)[0, 0])
                    raise ValueError(f"{name} has a non-unit quaternion at frame {frame}")
        quaternions = rot.normalize(quaternions)
        values["root_rotations"] = np.ascontiguousarray(quaternions[:, 0])
        values["joint_quaternions"] = np.ascontiguousarray(quaternions[:, 1:])
        for name, value in values.items():
            value.setflags(write=False)
            object.__setattr__(self, name, value)
        object.__setattr__(self, "loop", bool(self.loop))

    @classmethod
    def _of_checked(cls, frame_durations, root_positions, root_rotations, joint_quaternions,
                    hinge_angles, loop: bool) -> "Motion":
        """A motion of arrays that are already a validated motion's (read-only views of
        them, e.g. a slice): the checks of ``__post_init__`` are not repeated."""
        motion = object.__new__(cls)
        for name, value in (("frame_durations", frame_durations), ("root_positions", root_positions),
                            ("root_rotations", root_rotations),
                            ("joint_quaternions", joint_quaternions),
                            ("hinge_angles", hinge_angles)):
            object.__setattr__(motion, name, value)
        object.__setattr__(motion, "loop", bool(loop))
        return motion

    # ------------------------------------------------------------------ basics
    @property
    def num_frames(self) -> int:
        return int(self.frame_durations.shape[0])

    @functools.cached_property
    def frame_times(self) -> np.ndarray:
        """(F,) seconds from the first frame."""
        times = np.concatenate([[0.0], np.cumsum(self.frame_durations[:-1])])
        times.setflags(write=False)
        return times

    @property
    def duration(self) -> float:
        """Seconds from the first to the last frame."""
        return float(self.frame_times[-1])

    @property
    def fps(self) -> float:
        """Frames per second from the median frame duration (0 for one frame)."""
        if self.num_frames < 2:
            return 0.0
        return float(1.0 / np.median(self.frame_durations[:-1]))

    def replace(self, **changes) -> "Motion":
        """A new, validated Motion with some fields replaced."""
        return dataclasses.replace(self, **changes)

    def slice(self, start: int, stop: int | None = None) -> "Motion":
        """Frames [start, stop) as a new non-looping motion."""
        index = slice(start, stop)
        if len(range(*index.indices(self.num_frames))) == 0:
            raise ValueError("a motion needs at least one frame (frame_durations of shape (F,))")
        # views of this motion's read-only, validated arrays: nothing to check again
        return Motion._of_checked(self.frame_durations[index], self.root_positions[index],
                                  self.root_rotations[index], self.joint_quaternions[index],
                                  self.hinge_angles[index], loop=False)

    # ------------------------------------------------------------ kinematics
    @functools.cached_property
    def link_frames(self) -> tuple[np.ndarray, np.ndarray]:
        """FK: link positions (F, 15, 3) metres and orientations (F, 15, 4)."""
        positions, orientations = hum.forward_kinematics(
            self.root_positions, self.root_rotations, self.joint_quaternions, self.hinge_angles)
        positions.setflags(write=False)
        orientations.setflags(write=False)
        return positions, orientations

    @property
    def link_positions(self) -> np.ndarray:
        """(F, 15, 3) world positions, metres, of the link frames (humanoid.LINK_NAMES order)."""
        return self.link_frames[0]

    @property
    def headings(self) -> np.ndarray:
        """(F,) heading angle of the root, radians (see rotations.heading_angle)."""
        return rot.heading_angle(self.root_rotations)

    def root_speed(self) -> float:
        """Mean horizontal root speed, m/s, over the whole motion (0 for one frame)."""
        if self.duration <= 0:
            return 0.0
        steps = np.diff(self.root_positions[:, [0, 2]], axis=0)
        return float(np.sum(np.linalg.norm(steps, axis=-1)) / self.duration)

    # ---------------------------------------------------------- resampling
    def sample(self, times: np.ndarray) -> "Motion":
        """The pose at arbitrary times (seconds), interpolated (lerp/slerp).

        Times outside [0, duration] wrap for looping motions (adding the
        root displacement of each completed cycle) and clamp otherwise.  A time
        on the end of a cycle (``duration``, ``2 * duration``, ...) is that
        cycle's last frame, not the next cycle's first: the two differ where a
        looping clip's last frame is not exactly its first moved on (a resampled
        or retimed loop ends on its own last pose).
        Returns a motion whose frame durations are the gaps between ``times``.
        """
        times = np.atleast_1d(np.asarray(times, dtype=float))
        durations = np.append(np.diff(times), 0.0)
        if np.any(durations[:-1] <= 0):
            raise ValueError("sample times must be strictly increasing")
        cycle_offset = np.zeros((times.shape[0], 3))
        if self.loop and self.duration > 0:
            cycles = np.floor(times / self.duration)
            cycles -= (cycles > 0) & (times == cycles * self.duration)
            times = times - cycles * self.duration
            shift = self.root_positions[-1] - self.root_positions[0]
            shift[1] = 0.0
            cycle_offset = cycles[:, None] * shift
        times = np.clip(times, 0.0, self.duration)
        index = np.clip(np.searchsorted(self.frame_times, times, side="right") - 1,
                        0, max(self.num_frames - 2, 0))
        nxt = np.minimum(index + 1, self.num_frames - 1)
        span = np.where(nxt > index, self.frame_times[nxt] - self.frame_times[index], 1.0)
        frac = np.clip((times - self.frame_times[index]) / span, 0.0, 1.0)
        return Motion(
            frame_durations=durations,
            root_positions=(1 - frac)[:, None] * self.root_positions[index]
            + frac[:, None] * self.root_positions[nxt] + cycle_offset,
            root_rotations=rot.slerp(self.root_rotations[index], self.root_rotations[nxt], frac),
            joint_quaternions=rot.slerp(self.joint_quaternions[index], self.joint_quaternions[nxt],
                                        frac[:, None]),
            hinge_angles=(1 - frac)[:, None] * self.hinge_angles[index]
            + frac[:, None] * self.hinge_angles[nxt],
            loop=False,
        )

    def resample(self, fps: float) -> "Motion":
        """The same motion at a constant frame rate ``fps`` (frames per second)."""
        num = int(np.floor(self.duration * fps + 1e-9)) + 1
        resampled = self.sample(np.arange(num) / fps)
        return resampled.replace(loop=self.loop)

    # ------------------------------------------------------- frame vectors
    def to_frame_vectors(self) -> np.ndarray:
        """(F, 44) rows in DeepMimic file layout (quaternions w, x, y, z)."""
        columns = [self.frame_durations[:, None], self.root_positions,
                   _xyzw_to_wxyz(self.root_rotations)]
        for joint in hum.MOTION_JOINTS:
            if joint in hum.HINGE_INDEX:
                columns.append(self.hinge_angles[:, hum.HINGE_INDEX[joint], None])
            else:
                columns.append(_xyzw_to_wxyz(self.joint_quaternions[:, hum.SPHERICAL_INDEX[joint]]))
        return np.concatenate(columns, axis=1)

    @classmethod
    def from_frame_vectors(cls, frames: np.ndarray, loop: bool) -> "Motion":
        """Build from (F, 44) rows in DeepMimic file layout (quaternions w, x, y, z)."""
        frames = np.asarray(frames, dtype=float)
        if frames.ndim != 2 or frames.shape[1] != hum.FRAME_WIDTH:
            width = frames.shape[1] if frames.ndim == 2 else frames.shape
            raise ValueError(f"frames have width {width}, expected {hum.FRAME_WIDTH}")
        column = 8
        quats = np.empty((frames.shape[0], hum.NUM_SPHERICAL, 4))
        hinges = np.empty((frames.shape[0], hum.NUM_HINGE))
        for joint in hum.MOTION_JOINTS:
            if joint in hum.HINGE_INDEX:
                hinges[:, hum.HINGE_INDEX[joint]] = frames[:, column]
                column += 1
            else:
                quats[:, hum.SPHERICAL_INDEX[joint]] = _wxyz_to_xyzw(frames[:, column:column + 4])
                column += 4
        return cls(frames[:, 0], frames[:, 1:4], _wxyz_to_xyzw(frames[:, 4:8]), quats, hinges, loop)


def _xyzw_to_wxyz(q: np.ndarray) -> np.ndarray:
    return np.concatenate([q[..., 3:4], q[..., :3]], axis=-1)


def _wxyz_to_xyzw(q: np.ndarray) -> np.ndarray:
    return np.concatenate([q[..., 1:4], q[..., 0:1]], axis=-1)


# ------------------------------------------------------------------ file I/O
def load_motion(path: str | os.PathLike) -> Motion:
    """Read a DeepMimic motion JSON file (Listing 5.2).

    Raises:
        InputError: naming the file, for anything that is not a valid humanoid3d motion.
    """
    path = Path(path)
    try:
        text = path.read_text()
    except FileNotFoundError:
        raise InputError("file not found", path) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"cannot read the file ({exc.__class__.__name__})", path) from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise InputError(f"not valid JSON (line {exc.lineno}: {exc.msg})", path) from None
    if not isinstance(data, dict) or "Frames" not in data:
        raise InputError('not a DeepMimic motion file (no "Frames" list)', path)
    loop = data.get("Loop", "none")
    if loop not in ("wrap", "none"):
        raise InputError(f'"Loop" is {loop!r}, expected "wrap" or "none"', path)
    frames = data["Frames"]
    if not isinstance(frames, list) or not frames:
        raise InputError('"Frames" must be a non-empty list of frames', path)
    for i, frame in enumerate(frames):
        if not isinstance(frame, list) or len(frame) != hum.FRAME_WIDTH:
            width = len(frame) if isinstance(frame, list) else type(frame).__name__
            raise InputError(f"frame {i} has {width} values, expected {hum.FRAME_WIDTH} "
                             "for the humanoid3d character", path)
        for j, value in enumerate(frame):
            # JSON numbers only: not "0.033" (a string), not true (a bool, which Python
            # would count as 1), not null
            if value is None:
                raise InputError(f"frame {i}, value {j} is null, expected a number", path)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise InputError(f"frame {i}, value {j} is {json.dumps(value)}, expected a "
                                 "number", path)
    array = np.array(frames, dtype=float)
    array = _normalise_file_quaternions(array, path)
    try:
        return Motion.from_frame_vectors(array, loop=(loop == "wrap"))
    except ValueError as exc:
        raise InputError(str(exc), path) from None


def _quaternion_columns() -> list[int]:
    """Columns (of the 44) where a file's (w, x, y, z) quaternions start."""
    columns, column = [4], 8
    for joint in hum.MOTION_JOINTS:
        if joint in hum.HINGE_INDEX:
            column += 1
        else:
            columns.append(column)
            column += 4
    return columns


def _normalise_file_quaternions(frames: np.ndarray, path: Path) -> np.ndarray:
    """Frames (F, 44) with every quaternion scaled to unit norm (see FILE_QUATERNION_NORMS)."""
    frames = frames.copy()
    low, high = FILE_QUATERNION_NORMS
    for column in _quaternion_columns():
        norms = np.linalg.norm(frames[:, column:column + 4], axis=1)
        bad = ~((norms >= low) & (norms <= high))  # also catches NaN
        if np.any(bad & np.isfinite(norms)):
            frame = int(np.argmax(bad & np.isfinite(norms)))
            raise InputError(f"non-unit quaternion at frame {frame}, column {column} "
                             f"(norm {norms[frame]:.3g})", path)
        safe = np.where(bad, 1.0, norms)
        frames[:, column:column + 4] /= safe[:, None]
    return frames


def motion_to_json(motion: Motion) -> str:
    """The DeepMimic JSON text of a motion (one frame per line, 6+ decimals)."""
    rows = ",\n".join(
        "[" + ", ".join(f"{v:.8g}" for v in row) + "]" for row in motion.to_frame_vectors())
    loop = "wrap" if motion.loop else "none"
    return f'{{\n"Loop": "{loop}",\n"Frames":\n[\n{rows}\n]\n}}\n'


def save_motion(motion: Motion, path: str | os.PathLike) -> None:
    """Write a DeepMimic motion JSON file atomically."""
    with atomic_write(path) as handle:
        handle.write(motion_to_json(motion))
