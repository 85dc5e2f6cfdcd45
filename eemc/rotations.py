"""Vectorised rotation helpers: the project's one place for rotation conventions.

Glossary (used across the whole package)
-----------------------------------------
- ``Q``  quaternion, **scalar-last (x, y, z, w)** as in PyBullet and SciPy, unit norm.
  DeepMimic motion files store (w, x, y, z); conversion happens only in
  :mod:`eemc.motion` when reading or writing those files.
- ``R``  rotation matrix (..., 3, 3), column vectors: ``v_world = R @ v_local``.
- ``E``  exponential map / axis-angle vector (..., 3), radians.
- ``p``  position (..., 3) in metres.
- World frame: **Y up**, ground plane y = 0.  The humanoid3d character faces
  its local +X axis (``heading_vec = [1, 0, 0]`` of Spacetime Bounds).
- Heading frame: the world frame rotated about +Y by the character's heading
  angle, so that its +X is the character's forward direction projected on the
  ground, +Y is up and +Z is the character's right side.

All functions broadcast over leading dimensions and never modify inputs.
"""
from __future__ import annotations

import math

import numpy as np

UP = np.array([0.0, 1.0, 0.0])
FORWARD = np.array([1.0, 0.0, 0.0])

IDENTITY_Q = np.array([0.0, 0.0, 0.0, 1.0])


def normalize(q: np.ndarray) -> np.ndarray:
    """Unit quaternions (..., 4) with a non-negative w (a canonical sign)."""
    q = np.asarray(q, dtype=float)
    # |q| carrying w's sign: one division both normalises and flips (a w of -0.0 flips
    # too, to +0.0: the same rotation); faster than norm() and where() on small arrays
    return q / np.copysign(np.sqrt((q * q).sum(axis=-1, keepdims=True)), q[..., 3:4])


# The kernels below have two paths.  On the small arrays of one frame (per-frame
# synthesis has a few milliseconds) numpy's cost is per call, not per element, so up to
# SMALL quaternions a kernel is one fancy index and one small matrix product; beyond it
# the arithmetic is written out per component (a few passes over big arrays, where a
# stack of tiny matrix products would be slower).  Both paths give the same rotations;
# every module uses these implementations.
SMALL = 64
"""Quaternions up to which the kernels take their small-array path."""

_MUL_INDEX = np.array([[3, 2, 1, 0], [2, 3, 0, 1], [1, 0, 3, 2], [0, 1, 2, 3]])
_MUL_SIGN = np.array([[1.0, -1.0, 1.0, 1.0], [1.0, 1.0, -1.0, 1.0],
                      [-1.0, 1.0, 1.0, 1.0], [-1.0, -1.0, -1.0, 1.0]])
"""``a * b == L(a) @ b`` with ``L(a) = a[_MUL_INDEX] * _MUL_SIGN`` (x, y, z, w order)."""


def _outer_to_matrix() -> np.ndarray:
    """(16, 9): the rotation matrix entries minus the identity's, as a linear map of the
    flattened outer product q q^T (the formula of :func:`to_matrix`)."""
    x, y, z, w = range(4)
    terms = {(0, 0): [(-2, y, y), (-2, z, z)], (0, 1): [(2, x, y), (-2, z, w)],
             (0, 2): [(2, x, z), (2, y, w)], (1, 0): [(2, x, y), (2, z, w)],
             (1, 1): [(-2, x, x), (-2, z, z)], (1, 2): [(2, y, z), (-2, x, w)],
             (2, 0): [(2, x, z), (-2, y, w)], (2, 1): [(2, y, z), (2, x, w)],
             (2, 2): [(-2, x, x), (-2, y, y)]}
    table = np.zeros((16, 9))
    for (row, column), entries in terms.items():
        for coefficient, i, j in entries:
            table[4 * i + j, 3 * row + column] += coefficient
    return table


_OUTER_TO_MATRIX = _outer_to_matrix()
_IDENTITY_FLAT = np.eye(3).reshape(9)


# One rotation in plain floats, for code that works on one pose at a time (one-frame FK,
# the one-frame foot lock): tuples (x, y, z, w) and (x, y, z), the same formulas as below.
def multiply_floats(a, b) -> tuple[float, float, float, float]:
    """:func:`multiply` of two quaternions given as 4 floats."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (aw * bx + ax * bw + ay * bz - az * by, aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw, aw * bw - ax * bx - ay * by - az * bz)


def rotate_floats(q, v) -> tuple[float, float, float]:
    """:func:`rotate` of one vector (3 floats) by one unit quaternion (4 floats):
    v + w t + u x t with u = (x, y, z) and t = 2 u x v."""
    x, y, z, w = q
    vx, vy, vz = v
    tx, ty, tz = 2.0 * (y * vz - z * vy), 2.0 * (z * vx - x * vz), 2.0 * (x * vy - y * vx)
    return (vx + w * tx + y * tz - z * ty, vy + w * ty + z * tx - x * tz,
            vz + w * tz + x * ty - y * tx)


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross products of vectors (..., 3) (what np.cross gives, ~10x faster on small arrays)."""
    ax, ay, az = a[..., 0], a[..., 1], a[..., 2]
    bx, by, bz = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx], axis=-1)


def multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product ``a * b`` of quaternions (..., 4): apply b first, then a."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    if a.size + b.size <= 8 * SMALL:
        return np.matmul(a[..., _MUL_INDEX] * _MUL_SIGN, b[..., None])[..., 0]
    ax, ay, az, aw = a[..., 0], a[..., 1], a[..., 2], a[..., 3]
    bx, by, bz, bw = b[..., 0], b[..., 1], b[..., 2], b[..., 3]
    return np.stack([
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    ], axis=-1)


def conjugate(q: np.ndarray) -> np.ndarray:
    """Inverse of unit quaternions (..., 4)."""
    q = np.asarray(q, dtype=float)
    return np.concatenate([-q[..., :3], q[..., 3:4]], axis=-1)


def rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate vectors v (..., 3) by unit quaternions q (..., 4)."""
    q = np.asarray(q, dtype=float)
    v = np.asarray(v, dtype=float)
    if q.size <= 4 * SMALL and v.size <= 3 * SMALL:
        return np.matmul(to_matrix(q), v[..., None])[..., 0]
    u = q[..., :3]
    t = 2.0 * cross(u, np.broadcast_to(v, np.broadcast_shapes(u.shape, v.shape)))
    return v + q[..., 3:4] * t + cross(u, t)


_PLANES = ((1, 2), (2, 0), (0, 1))
"""The coordinates a turn about the x, y or z axis moves, in the order it turns them."""


def rotate_about_axis(v: np.ndarray, axis: int, angle) -> np.ndarray:
    """Vectors v (..., 3) turned by ``angle`` (...) radians (right-handed) about the
    coordinate axis ``axis`` (0: x, 1: y, 2: z); v and angle broadcast.

    :func:`rotate` by ``from_axis_angle(e_axis, angle)``, written out: a handful of numpy
    calls on any size (per-frame synthesis turns about the heading's up axis and the
    body's forward and sideways axes every frame)."""
    first, second = _PLANES[axis]
    v = np.asarray(v, dtype=float)
    a, b = v[..., first], v[..., second]
    cos, sin = np.cos(angle), np.sin(angle)
    new_first = cos * a - sin * b
    turned = np.empty(new_first.shape + (3,))
    turned[..., first] = new_first
    turned[..., second] = sin * a + cos * b
    turned[..., axis] = v[..., axis]
    return turned


def to_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrices (..., 3, 3) of unit quaternions (..., 4)."""
    q = np.asarray(q, dtype=float)
    if q.size <= 4 * SMALL:
        outer = (q[..., :, None] * q[..., None, :]).reshape(q.shape[:-1] + (16,))
        return (outer @ _OUTER_TO_MATRIX + _IDENTITY_FLAT).reshape(q.shape[:-1] + (3, 3))
    x, y, z, w = np.moveaxis(q, -1, 0)
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
        np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
        np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1),
    ], axis=-2)


def from_matrix(m: np.ndarray) -> np.ndarray:
    """Unit quaternions (..., 4) of rotation matrices (..., 3, 3)."""
    from scipy.spatial.transform import Rotation

    m = np.asarray(m, dtype=float)
    flat = Rotation.from_matrix(m.reshape(-1, 3, 3)).as_quat()
    return normalize(flat.reshape(m.shape[:-2] + (4,)))


def from_axis_angle(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Quaternions (..., 4) rotating by ``angle`` radians (...) about unit ``axis`` (..., 3)."""
    axis = np.asarray(axis, dtype=float)
    half = 0.5 * np.asarray(angle, dtype=float)[..., None]
    return np.concatenate([axis * np.sin(half), np.cos(half)], axis=-1)


def to_exp_map(q: np.ndarray) -> np.ndarray:
    """Exponential maps (..., 3), radians, of unit quaternions (..., 4); angle in [0, pi]."""
    q = normalize(q)
    sin_half = np.linalg.norm(q[..., :3], axis=-1)
    angle = 2.0 * np.arctan2(sin_half, q[..., 3])
    scale = np.where(sin_half > 1e-12, angle / np.maximum(sin_half, 1e-12), 2.0)
    return q[..., :3] * scale[..., None]


def from_exp_map(e: np.ndarray) -> np.ndarray:
    """Unit quaternions (..., 4) of exponential maps (..., 3) in radians."""
    e = np.asarray(e, dtype=float)
    angle = np.linalg.norm(e, axis=-1)
    half = 0.5 * angle
    # sin(x/2)/x -> 1/2 as x -> 0
    scale = np.where(angle > 1e-12, np.sin(half) / np.maximum(angle, 1e-12), 0.5)
    return np.concatenate([e * scale[..., None], np.cos(half)[..., None]], axis=-1)


def angle_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Rotation angle (...), radians in [0, pi], taking quaternion a to b."""
    dot = np.abs(np.sum(normalize(a) * normalize(b), axis=-1))
    return 2.0 * np.arccos(np.clip(dot, -1.0, 1.0))


def smoothstep(fraction):
    """3x^2 - 2x^3 of ``fraction`` (a number or an array) clipped to [0, 1]: a blend weight
    with zero slope at both ends (cross-fades, slerp weights)."""
    x = np.clip(fraction, 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)


def slerp(a: np.ndarray, b: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Spherical interpolation between unit quaternions a, b (..., 4) at fractions t (...)."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    t = np.asarray(t, dtype=float)[..., None]
    dot = np.sum(a * b, axis=-1, keepdims=True)
    b = np.where(dot < 0.0, -b, b)
    dot = np.abs(dot)
    theta = np.arccos(np.clip(dot, -1.0, 1.0))
    sin_theta = np.sin(theta)
    near = sin_theta < 1e-6
    safe = np.where(near, 1.0, sin_theta)
    wa = np.where(near, 1.0 - t, np.sin((1.0 - t) * theta) / safe)
    wb = np.where(near, t, np.sin(t * theta) / safe)
    return normalize(wa * a + wb * b)


def heading_angle(q: np.ndarray) -> np.ndarray:
    """Heading (...), radians: yaw about +Y of the character's forward (+X) axis."""
    fwd = rotate(q, FORWARD)
    return np.arctan2(-fwd[..., 2], fwd[..., 0])


def heading_quaternion(q: np.ndarray) -> np.ndarray:
    """Pure-yaw quaternions (..., 4) of the heading of orientations q (..., 4)."""
    return from_axis_angle(UP, heading_angle(q))


def to_heading_frame(points: np.ndarray, origin: np.ndarray, heading: np.ndarray) -> np.ndarray:
    """Express world points (..., N, 3) in heading frames.

    ``origin`` (..., 3) is the frame origin in world metres (its height is kept, so
    y stays the height above the ground), ``heading`` (...) the heading angle in radians.
    """
    points = np.asarray(points, dtype=float)
    offset = points - np.asarray(origin, dtype=float)[..., None, :]
    offset[..., 1] = points[..., 1]
    return rotate_about_axis(offset, 1, -np.asarray(heading, dtype=float)[..., None])


def from_heading_frame(local: np.ndarray, origin: np.ndarray, heading: np.ndarray) -> np.ndarray:
    """Inverse of :func:`to_heading_frame`: heading-frame points (..., N, 3) back to world metres.

    ``origin`` (..., 3) and ``heading`` (...) radians as there; y is the height above
    the ground in both frames.
    """
    local = np.asarray(local, dtype=float)
    world = rotate_about_axis(local, 1, np.asarray(heading, dtype=float)[..., None])
    world += np.asarray(origin, dtype=float)[..., None, :]
    world[..., 1] = local[..., 1]
    return world


def windowed_mean(values: np.ndarray, times: np.ndarray, window: float, loop: bool,
                  shift: np.ndarray | None = None) -> np.ndarray:
    """(F, ...) centred moving mean of ``values`` (F, ...) over ``window`` seconds.

    A looping clip continues periodically (its last frame is the next cycle's first),
    each cycle moved by ``shift`` (..., the loop's displacement for positions; None for
    periodic quantities); other clips average the frames they have.
    """
    values = np.asarray(values, dtype=float)
    times = np.asarray(times, dtype=float)
    flat = values.reshape(values.shape[0], -1)
    half = 0.5 * window
    if loop and values.shape[0] > 2:
        period = times[-1] - times[0]
        base, base_times = flat[:-1], times[:-1]
        copies = int(math.ceil(half / max(period, 1e-9))) + 1
        cycles = np.arange(-copies, copies + 1)
        step = np.zeros(flat.shape[1]) if shift is None else np.broadcast_to(
            shift, values.shape[1:]).reshape(-1)
        all_values = np.concatenate([base + n * step for n in cycles])
        all_times = np.concatenate([base_times + n * period for n in cycles])
    else:
        all_values, all_times = flat, times
    cumulative = np.concatenate([np.zeros((1, flat.shape[1])), np.cumsum(all_values, axis=0)])
    lo = np.searchsorted(all_times, times - half, side="left")
    hi = np.searchsorted(all_times, times + half, side="right")
    mean = (cumulative[hi] - cumulative[lo]) / np.maximum(hi - lo, 1)[:, None]
    return mean.reshape(values.shape)


def smoothed_headings(root_rotations: np.ndarray, frame_times: np.ndarray, window_seconds: float,
                      loop: bool = False) -> np.ndarray:
    """Heading angles (F,), radians, averaged over ``window_seconds`` centred on each frame.

    The root's heading (:func:`heading_angle`) wobbles by up to
    ten degrees each way within a stride; the mean of its unit direction over
    about one gait cycle is the direction the character travels towards.  A
    looping motion wraps around its ends; others use the frames they have
    (:func:`windowed_mean`).
    """
    headings = heading_angle(root_rotations)
    if window_seconds <= 0 or headings.shape[0] < 2:
        return headings
    directions = np.stack([np.cos(headings), np.sin(headings)], axis=-1)
    mean = windowed_mean(directions, frame_times, window_seconds, loop)
    degenerate = np.linalg.norm(mean, axis=-1) < 1e-9
    mean = np.where(degenerate[:, None], directions, mean)
    return np.arctan2(mean[:, 1], mean[:, 0])
