"""BVH (Biovision Hierarchy) reading and writing, vectorised over frames.

Why our own parser and not ``bvhio``: bvhio reads the Bandai files correctly,
but it builds one Python object per joint per frame (PyGLM vectors and
quaternions) that we would copy back into numpy, it reports a truncated
motion block with a wrong line number, and it needs PyGLM.  The format is
small enough that a parser which fills one ``(F, C)`` float array straight
from the motion block is shorter than the adapter code, faster, and lets every
problem be reported as one :class:`~eemc.errors.InputError` sentence naming
the file and the line.

Conventions of this module
--------------------------
- Positions and offsets are in the **file's units** (the Bandai clips use
  centimetres, our exports metres); angles in the file are degrees.
- A joint's **position channels replace its OFFSET** (they are the joint's
  translation in the parent frame; the Bandai files repeat the offset in
  them).  Joints without position channels use the OFFSET.  For a root with a
  zero OFFSET, as in every file we write, this is the usual reading.
- Rotation channels apply in the order listed: ``Zrotation Xrotation
  Yrotation`` means ``R = Rz @ Rx @ Ry`` and ``v_parent = R @ v_local``
  (intrinsic Euler angles, the common BVH reading, also Blender's).
- Quaternions are (x, y, z, w), as everywhere in :mod:`eemc.rotations`.

Notation: F frames, J joints, C channels in all, E end sites.
"""
from __future__ import annotations

import os
import re
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from eemc import rotations as rot
from eemc.errors import InputError
from eemc.files import atomic_write

POSITION_CHANNELS = ("Xposition", "Yposition", "Zposition")
ROTATION_CHANNELS = ("Xrotation", "Yrotation", "Zrotation")
VALID_CHANNELS = POSITION_CHANNELS + ROTATION_CHANNELS
_MOTION_LINE = re.compile(r"^[ \t]*MOTION[ \t]*\r?$", re.MULTILINE)


@dataclass(frozen=True, eq=False)
class Bvh:
    """A BVH skeleton and its motion.

    Attributes:
        joint_names: (J,) names in file order (a parent always precedes its children).
        parents: (J,) parent joint index, -1 for the root.
        offsets: (J, 3) OFFSET of each joint in its parent frame, file units.
        channels: per joint, its channel names in file order.
        end_site_parents: (E,) joint index owning each End Site.
        end_site_offsets: (E, 3) End Site OFFSET in that joint's frame, file units.
        frame_time: seconds per frame.
        motion: (F, C) channel values in file order: file units and degrees.
    """

    joint_names: tuple[str, ...]
    parents: np.ndarray
    offsets: np.ndarray
    channels: tuple[tuple[str, ...], ...]
    end_site_parents: np.ndarray
    end_site_offsets: np.ndarray
    frame_time: float
    motion: np.ndarray

    def __post_init__(self) -> None:
        num_joints = len(self.joint_names)
        num_channels = sum(len(c) for c in self.channels)
        checks = {
            "parents": (np.asarray(self.parents).shape, (num_joints,)),
            "offsets": (np.asarray(self.offsets).shape, (num_joints, 3)),
            "channels": ((len(self.channels),), (num_joints,)),
            "motion": (np.asarray(self.motion).shape[1:], (num_channels,)),
        }
        for name, (shape, expected) in checks.items():
            if tuple(shape) != expected:
                raise ValueError(f"{name} has shape {shape}, expected {expected}")
        if np.asarray(self.motion).ndim != 2:
            raise ValueError("motion must be a (frames, channels) array")
        for name in ("parents", "end_site_parents"):
            value = np.array(getattr(self, name), dtype=int)
            value.setflags(write=False)
            object.__setattr__(self, name, value)
        for name in ("offsets", "end_site_offsets", "motion"):
            value = np.array(getattr(self, name), dtype=float)
            value.setflags(write=False)
            object.__setattr__(self, name, value)

    # ------------------------------------------------------------ basics
    @property
    def num_frames(self) -> int:
        return int(self.motion.shape[0])

    @property
    def num_joints(self) -> int:
        return len(self.joint_names)

    def joint_index(self, name: str) -> int:
        return self.joint_names.index(name)

    def channel_columns(self, joint: int) -> dict[str, int]:
        """Column of ``motion`` holding each channel of ``joint``."""
        start = sum(len(c) for c in self.channels[:joint])
        return {name: start + i for i, name in enumerate(self.channels[joint])}

    # -------------------------------------------------------- kinematics
    def local_transforms(self) -> tuple[np.ndarray, np.ndarray]:
        """Joint translations (F, J, 3) in parent frames, file units, and rotations (F, J, 4)."""
        num_frames = self.num_frames
        translations = np.broadcast_to(self.offsets, (num_frames, self.num_joints, 3)).copy()
        rotations = np.tile(rot.IDENTITY_Q, (num_frames, self.num_joints, 1))
        for joint in range(self.num_joints):
            columns = self.channel_columns(joint)
            for axis, name in enumerate(POSITION_CHANNELS):
                if name in columns:
                    translations[:, joint, axis] = self.motion[:, columns[name]]
            for name in self.channels[joint]:
                if name in ROTATION_CHANNELS:
                    axis = np.zeros(3)
                    axis[ROTATION_CHANNELS.index(name)] = 1.0
                    step = rot.from_axis_angle(axis, np.radians(self.motion[:, columns[name]]))
                    rotations[:, joint] = rot.multiply(rotations[:, joint], step)
        return translations, rotations

    def global_transforms(self) -> tuple[np.ndarray, np.ndarray]:
        """FK: joint positions (F, J, 3) in file units and orientations (F, J, 4), world frame."""
        translations, rotations = self.local_transforms()
        positions = np.empty_like(translations)
        orientations = np.empty_like(rotations)
        for joint, parent in enumerate(self.parents):
            if parent < 0:
                positions[:, joint] = translations[:, joint]
                orientations[:, joint] = rotations[:, joint]
            else:
                positions[:, joint] = positions[:, parent] + rot.rotate(
                    orientations[:, parent], translations[:, joint])
                orientations[:, joint] = rot.multiply(orientations[:, parent], rotations[:, joint])
        return positions, orientations

    def end_site_positions(self) -> np.ndarray:
        """(F, E, 3) world positions of the End Sites, file units."""
        positions, orientations = self.global_transforms()
        owners = self.end_site_parents
        return positions[:, owners] + rot.rotate(orientations[:, owners], self.end_site_offsets)


# ---------------------------------------------------------------- reading
class _Lines:
    """The hierarchy's non-empty lines as token lists, with 1-based line numbers."""

    def __init__(self, lines: list[str], path: str):
        self.lines = lines
        self.path = path
        self.index = 0

    def next(self, expected: str) -> tuple[list[str], int]:
        while self.index < len(self.lines):
            tokens = self.lines[self.index].split()
            self.index += 1
            if tokens:
                return tokens, self.index
        raise InputError(f"truncated BVH: the file ends where {expected} was expected", self.path)

    def error(self, line: int, message: str) -> InputError:
        return InputError(f"line {line}: {message}", self.path)


def _parse_numbers(tokens: list[str], count: int, lines: _Lines, line: int, what: str) -> np.ndarray:
    if len(tokens) != count:
        raise lines.error(line, f"{what} needs {count} numbers, found {len(tokens)}")
    try:
        values = np.array([float(t) for t in tokens])
    except ValueError:
        raise lines.error(line, f"{what} has a value that is not a number") from None
    if not np.all(np.isfinite(values)):
        raise lines.error(line, f"{what} has a NaN or infinite value")
    return values


def _parse_joint(lines: _Lines, name: str, parent: int, out: dict) -> None:
    """Parse one ``{ OFFSET CHANNELS (JOINT|End Site)* }`` block into ``out``'s lists."""
    tokens, line = lines.next("'{'")
    if tokens != ["{"]:
        raise lines.error(line, f"expected '{{' after joint {name}, found {' '.join(tokens)!r}")
    tokens, line = lines.next("OFFSET")
    if tokens[0] != "OFFSET":
        raise lines.error(line, f"expected OFFSET in joint {name}, found {tokens[0]!r}")
    offset = _parse_numbers(tokens[1:], 3, lines, line, "OFFSET")
    tokens, line = lines.next("CHANNELS")
    if tokens[0] != "CHANNELS" or len(tokens) < 2 or not tokens[1].isdigit():
        raise lines.error(line, f"expected 'CHANNELS n ...' in joint {name}")
    channels = tuple(tokens[2:])
    if len(channels) != int(tokens[1]):
        raise lines.error(line, f"CHANNELS declares {tokens[1]} channels but lists {len(channels)}")
    unknown = [c for c in channels if c not in VALID_CHANNELS]
    if unknown or len(set(channels)) != len(channels):
        raise lines.error(line, f"joint {name} has unknown or repeated channels {list(channels)}")
    index = len(out["names"])
    out["names"].append(name)
    out["parents"].append(parent)
    out["offsets"].append(offset)
    out["channels"].append(channels)
    has_child = False
    while True:
        tokens, line = lines.next(f"'}}' closing joint {name}")
        if tokens == ["}"]:
            break
        if tokens[0] == "JOINT" and len(tokens) >= 2:
            _parse_joint(lines, " ".join(tokens[1:]), index, out)
        elif tokens[:2] == ["End", "Site"]:
            tokens, line = lines.next("'{'")
            offset_tokens, offset_line = lines.next("OFFSET")
            if tokens != ["{"] or offset_tokens[0] != "OFFSET":
                raise lines.error(line, f"malformed End Site in joint {name}")
            out["end_parents"].append(index)
            out["end_offsets"].append(
                _parse_numbers(offset_tokens[1:], 3, lines, offset_line, "OFFSET"))
            tokens, line = lines.next("'}'")
            if tokens != ["}"]:
                raise lines.error(line, f"expected '}}' closing the End Site of {name}")
        else:
            raise lines.error(line, f"expected JOINT, End Site or '}}' in joint {name}, "
                                    f"found {' '.join(tokens)!r}")
        has_child = True
    if not has_child:
        raise lines.error(line, f"joint {name} has neither child joints nor an End Site")


def parse_bvh(text: str, path: str | os.PathLike = "<text>") -> Bvh:
    """Parse BVH text; ``path`` only names the source in error messages.

    Raises:
        InputError: one sentence naming ``path`` (and the line) for anything malformed:
            a bad hierarchy, missing or truncated frames, non-numbers, NaN.
    """
    path = str(path)
    text = text.removeprefix("\ufeff")  # a byte-order mark some editors write
    if not text.strip():
        raise InputError("not a BVH file (the file is empty)", path)
    match = _MOTION_LINE.search(text)
    head = text if match is None else text[:match.start()]
    lines = _Lines(head.splitlines(), path)
    tokens, line = lines.next("HIERARCHY")
    if tokens != ["HIERARCHY"]:
        raise InputError("not a BVH file (it does not start with HIERARCHY)", path)
    tokens, line = lines.next("ROOT")
    if tokens[0] != "ROOT" or len(tokens) < 2:
        raise lines.error(line, f"expected 'ROOT name', found {' '.join(tokens)!r}")
    out: dict[str, list] = {k: [] for k in
                            ("names", "parents", "offsets", "channels", "end_parents", "end_offsets")}
    _parse_joint(lines, " ".join(tokens[1:]), -1, out)
    leftover = [t for t in lines.lines[lines.index:] if t.strip()]
    if leftover:
        raise InputError("the BVH has more than one ROOT or text after the hierarchy; "
                         "only one skeleton per file is supported", path)
    if len(set(out["names"])) != len(out["names"]):
        raise InputError("the BVH has two joints with the same name", path)
    if match is None:
        raise InputError("truncated BVH: no MOTION section after the hierarchy", path)
    motion_line = head.count("\n") + 1
    rows = [(number, line) for number, line in
            enumerate(text[match.end():].splitlines(), start=motion_line) if line.strip()]
    num_frames, frame_time, rows = _parse_motion_header(rows, path)
    num_channels = sum(len(c) for c in out["channels"])
    motion = _parse_frames(rows, num_frames, num_channels, path)
    return Bvh(
        joint_names=tuple(out["names"]),
        parents=np.array(out["parents"]),
        offsets=np.array(out["offsets"]),
        channels=tuple(out["channels"]),
        end_site_parents=np.array(out["end_parents"], dtype=int),
        end_site_offsets=np.array(out["end_offsets"]).reshape(-1, 3),
        frame_time=frame_time,
        motion=motion,
    )


def _parse_motion_header(rows: list, path: str) -> tuple[int, float, list]:
    """Frame count, frame time and the frame rows from the (line number, text) rows after MOTION."""
    if len(rows) < 2:
        raise InputError("truncated BVH: the MOTION section lacks 'Frames:' and 'Frame Time:'", path)
    (frames_line, frames_text), (time_line, time_text) = rows[0], rows[1]
    frames_tokens, time_tokens = frames_text.split(), time_text.split()
    if frames_tokens[:1] != ["Frames:"] or len(frames_tokens) != 2 or not frames_tokens[1].isdigit():
        raise InputError(f"line {frames_line}: expected 'Frames: N'", path)
    if time_tokens[:2] != ["Frame", "Time:"] or len(time_tokens) != 3:
        raise InputError(f"line {time_line}: expected 'Frame Time: seconds'", path)
    try:
        frame_time = float(time_tokens[2])
    except ValueError:
        raise InputError(f"line {time_line}: the frame time is not a number", path) from None
    if not (np.isfinite(frame_time) and frame_time > 0):
        raise InputError(f"line {time_line}: the frame time must be a positive number of seconds",
                         path)
    num_frames = int(frames_tokens[1])
    if num_frames < 1:
        raise InputError("the BVH declares no frames (Frames: 0)", path)
    return num_frames, frame_time, rows[2:]


def _parse_frames(rows: list, num_frames: int, num_channels: int, path: str) -> np.ndarray:
    """(F, C) floats from frame rows, checking every row's length first."""
    for i, (line_number, line) in enumerate(rows):
        count = len(line.split())
        if count < num_channels and i == len(rows) - 1:
            raise InputError(f"truncated BVH: the last frame (line {line_number}) has {count} of "
                             f"{num_channels} values", path)
        if count != num_channels:
            raise InputError(f"line {line_number}: a frame has {count} values, expected "
                             f"{num_channels} (one per channel)", path)
    if len(rows) < num_frames:
        raise InputError(f"truncated BVH: the header declares {num_frames} frames but only "
                         f"{len(rows)} follow", path)
    if len(rows) > num_frames:
        raise InputError(f"the header declares {num_frames} frames but {len(rows)} follow", path)
    try:
        motion = np.array(" ".join(line for _, line in rows).split(), dtype=float)
    except ValueError:
        bad = next(n for n, line in rows if not _all_numbers(line))
        raise InputError(f"line {bad}: a frame has a value that is not a number", path) from None
    motion = motion.reshape(num_frames, num_channels)
    if not np.all(np.isfinite(motion)):
        bad = rows[int(np.argwhere(~np.isfinite(motion))[0, 0])][0]
        raise InputError(f"line {bad}: a frame has a NaN or infinite value", path)
    return motion


def _all_numbers(line: str) -> bool:
    try:
        np.array(line.split(), dtype=float)
    except ValueError:
        return False
    return True


def read_bvh(path: str | os.PathLike) -> Bvh:
    """Read a BVH file.

    Raises:
        InputError: naming the file, if it is missing, unreadable or malformed.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8", errors="strict")
    except FileNotFoundError:
        raise InputError("file not found", path) from None
    except UnicodeDecodeError:
        raise InputError("not a BVH file (it is not text)", path) from None
    except OSError as exc:
        raise InputError(f"cannot read the file ({exc.strerror or exc.__class__.__name__})",
                         path) from None
    return parse_bvh(text, path)


# ---------------------------------------------------------------- writing
def quaternions_to_euler_degrees(q: np.ndarray, order: str) -> np.ndarray:
    """Euler angles (..., 3), degrees, in ``order`` (e.g. "ZXY", BVH channel order).

    The inverse of how :meth:`Bvh.local_transforms` composes rotation channels;
    angles are unwrapped along the first axis (frames) so curves stay continuous.
    """
    from scipy.spatial.transform import Rotation

    q = np.asarray(q, dtype=float)
    with warnings.catch_warnings():
        # Gimbal lock still yields angles that compose to the same rotation.
        warnings.simplefilter("ignore", UserWarning)
        angles = Rotation.from_quat(q.reshape(-1, 4)).as_euler(order.upper(), degrees=True)
    angles = angles.reshape(q.shape[:-1] + (3,))
    return np.degrees(np.unwrap(np.radians(angles), axis=0)) if angles.ndim > 1 else angles


def bvh_to_text(bvh: Bvh, decimals: int = 6) -> str:
    """The BVH file text of ``bvh`` (tab indentation, one frame per line).

    Joints are written depth-first from the root (children in index order),
    and the motion columns in that same order, as the format requires.
    """
    children: dict[int, list[int]] = {j: [] for j in range(bvh.num_joints)}
    for joint, parent in enumerate(bvh.parents):
        if parent >= 0:
            children[parent].append(joint)
    out = ["HIERARCHY"]

    def number(v: float) -> str:
        return f"{v:.{decimals}f}"

    file_order: list[int] = []  # depth-first, the order the motion columns must follow

    def write_joint(joint: int, depth: int) -> None:
        file_order.append(joint)
        pad = "\t" * depth
        keyword = "ROOT" if bvh.parents[joint] < 0 else "JOINT"
        out.append(f"{pad}{keyword} {bvh.joint_names[joint]}")
        out.append(f"{pad}{{")
        out.append(f"{pad}\tOFFSET " + " ".join(number(v) for v in bvh.offsets[joint]))
        channels = bvh.channels[joint]
        out.append(f"{pad}\tCHANNELS {len(channels)} " + " ".join(channels))
        for child in children[joint]:
            write_joint(child, depth + 1)
        for site in np.flatnonzero(bvh.end_site_parents == joint):
            out.append(f"{pad}\tEnd Site")
            out.append(f"{pad}\t{{")
            out.append(f"{pad}\t\tOFFSET " + " ".join(number(v) for v in bvh.end_site_offsets[site]))
            out.append(f"{pad}\t}}")
        out.append(f"{pad}}}")

    roots = np.flatnonzero(bvh.parents < 0)
    if roots.shape[0] != 1:
        raise ValueError(f"a BVH needs exactly one root joint, this one has {roots.shape[0]}")
    write_joint(int(roots[0]), 0)
    out.append("MOTION")
    out.append(f"Frames: {bvh.num_frames}")
    out.append(f"Frame Time: {bvh.frame_time:.8f}")
    columns = np.concatenate([list(bvh.channel_columns(j).values()) for j in file_order]).astype(int)
    out.extend(" ".join(number(v) for v in row) for row in bvh.motion[:, columns])
    return "\n".join(out) + "\n"


def write_bvh(bvh: Bvh, path: str | os.PathLike, decimals: int = 6) -> None:
    """Write ``bvh`` to ``path`` atomically (complete or not at all)."""
    text = bvh_to_text(bvh, decimals)
    with atomic_write(path) as handle:
        handle.write(text)
