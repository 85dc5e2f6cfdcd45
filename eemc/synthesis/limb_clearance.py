"""Keeping an edit's limbs out of the body, and its hinges inside their range.

A style layer is the mean change of a few actors; added to another character's arms, or
at a calibrated gain, it can put a fist through the head or an elbow into the pelvis
(:mod:`eemc.body_contact` measures it; ``scripts/limb_contacts.py`` compares edits with
and without this module), and it can bend an elbow past straight or past 150°.  The
guards, applied wherever a layer's offsets are added to a pose
(:func:`eemc.synthesis.style_edit.style_pose`, batch and per-frame):

- **hinge range**: an offset that would take a knee or elbow towards the end of its
  range (:data:`HINGE_RANGE`) is compressed smoothly, ``room * (1 - exp(-d / room))``
  for an offset ``d`` towards a limit ``room`` radians away: a small offset is kept as
  it is, a large one comes ever closer to the limit without passing it.
- **allowance**: a pair of :data:`eemc.body_contact.PAIRS` may overlap as much as in the
  pose before the layer, plus :data:`TOLERANCE` (:func:`allowance`); a limb already
  inside the body before the edit is not asked to leave it.
- **the arms** (:func:`clear_arms`): an arm deeper than that turns at the shoulder, about
  the world axis that moves its deepest contact straight out of the other shape, by the
  smallest angle up to :data:`MAX_TURN` that clears it (bisection): it keeps its bend and
  swing, held a little away from the body.  Where that is not enough, the arm's change
  (shoulder and elbow) is scaled back: the largest fraction in [0, 1] that clears it
  (:func:`limb_fractions`, bisection).
- **the legs** (:func:`clear_limbs`): their offsets (hips, knees, ankles) are scaled
  back together where one leg would be in the other.  This acts before the feet are put
  on their footprints; the leg IK then moves the legs again, and where a narrower stance
  brings one shin into the other, the feet's sideways offsets are scaled back over the
  whole clip (:func:`feet_fraction`, :func:`eemc.synthesis.style_edit.keep_legs_apart`),
  then a knee still in the other leg turns out about its hip-ankle axis, the foot kept
  (:func:`swivel_knees`; batch edits).
- **easing**: each give-way (turn angle, scale-back) is eased in time so a limb moves out
  of the way before the contact and back after it instead of stopping dead
  (:class:`ClipEasing` for a clip, :class:`StreamEasing` for a stream of frames).  The
  trunk keeps its offsets: the limb gives way, as a person's does.

Glossary: F frames, P pairs.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from eemc import body_contact
from eemc import humanoid as hum
from eemc import rotations as rot

HINGE_RANGE = {"right_knee": (-2.6, 0.0), "left_knee": (-2.6, 0.0),
               "right_elbow": (0.0, 2.6), "left_elbow": (0.0, 2.6)}
"""Radians each hinge may reach through an edit: straight to 150° of flexion (knees bend
negative, elbows positive), about the adult range of motion; the URDF's own limits are
wider (±3.14) and would let a forearm fold into the upper arm."""
_LOW = np.array([HINGE_RANGE[name][0] for name in hum.HINGE_JOINTS])
_HIGH = np.array([HINGE_RANGE[name][1] for name in hum.HINGE_JOINTS])

TOLERANCE = 0.005
"""Metres of new penetration a limb may have before it gives way."""
BISECTION_STEPS = 6
"""Halvings of the fraction's interval: a resolution of 1/64 of the limb's offsets."""

LIMBS = ("right arm", "left arm", "legs")
"""The parts that give way, each with one fraction per frame."""
_LEG_LINKS = {"right_hip", "right_knee", "right_ankle", "left_hip", "left_knee", "left_ankle"}
_LIMB_LINKS = ({"right_shoulder", "right_elbow", "right_wrist"},
               {"left_shoulder", "left_elbow", "left_wrist"})
_LIMB_PAIRS = np.array([[bool(links & set(pair)) for pair in body_contact.PAIRS]
                        for links in _LIMB_LINKS]
                       + [[set(pair) <= _LEG_LINKS for pair in body_contact.PAIRS]])
"""(3, P): the pairs each limb answers for: an arm, every pair it is in (a hand on a thigh
is the arm's to avoid); the legs, those of one leg against the other."""
_CHANNEL = {name: i + 1 for i, name in enumerate(hum.SPHERICAL_JOINTS)}   # root tilt is 0
_LIMB_ROTATIONS = ((_CHANNEL["right_shoulder"],), (_CHANNEL["left_shoulder"],),
                   tuple(_CHANNEL[name] for name in ("right_hip", "right_ankle", "left_hip",
                                                     "left_ankle")))
"""Each limb's channels among a layer's rotation offsets (root tilt first, then
:data:`eemc.humanoid.SPHERICAL_JOINTS`)."""
_LIMB_HINGES = ((hum.HINGE_INDEX["right_elbow"],), (hum.HINGE_INDEX["left_elbow"],),
                (hum.HINGE_INDEX["right_knee"], hum.HINGE_INDEX["left_knee"]))


def bounded_hinges(base: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """Hinge angles (F, 4) radians: ``base`` (F, 4) plus ``offsets`` (F, 4), each offset towards
    a limit of :data:`HINGE_RANGE` compressed smoothly so that it never reaches it (module
    docstring); an angle already past a limit is not pushed further."""
    base, offsets = np.asarray(base, dtype=float), np.asarray(offsets, dtype=float)
    room = np.where(offsets >= 0.0, _HIGH - base, base - _LOW)
    room = np.maximum(room, 1e-9)
    distance = np.abs(offsets)
    return base + np.sign(offsets) * room * -np.expm1(-distance / room)


def allowance(pose) -> np.ndarray:
    """(F, P) metres each pair may overlap in an edit of ``pose``
    (a :class:`~eemc.synthesis.pose_offsets.PoseArrays`): its own overlap plus :data:`TOLERANCE`."""
    return body_contact.motion_depths(pose) + TOLERANCE


def limb_fractions(rotations: np.ndarray, hinges: np.ndarray, compose, allowed: np.ndarray,
                   limbs=(0, 1, 2), full: np.ndarray | None = None) -> np.ndarray:
    """(F, 3) the fraction of each limb's offsets (:data:`LIMBS`) that keeps it clear (module
    docstring); limbs not in ``limbs`` keep 1.

    Args:
        rotations, hinges: the offsets at each frame, (F, 9, 3) and (F, 4).
        compose: ``compose(rotations, hinges, frames) -> PoseArrays``, the pose at the frames
            ``frames`` (an index array, or None for all) with those frames' offsets.
        allowed: (F, P) :func:`allowance` of the pose the offsets are added to.
        full: (F, 3) which limbs are in the body with the whole offsets, if known.
    """
    count = rotations.shape[0]
    full = np.array(_violations(compose(rotations, hinges, None), allowed) if full is None
                    else full)
    full[:, [limb for limb in range(len(LIMBS)) if limb not in limbs]] = False
    fractions = np.ones((count, len(LIMBS)))
    frames = np.flatnonzero(full.any(axis=1))
    if not frames.size:
        return fractions
    # bisect the frames where a limb goes into the body, those alone
    full, allowed = full[frames], allowed[frames]
    rotations, hinges = rotations[frames], hinges[frames]
    low = np.where(full, 0.0, 1.0)
    high = np.ones_like(low)
    for _ in range(BISECTION_STEPS):
        middle = np.where(full, 0.5 * (low + high), 1.0)
        bad = _violations(compose(*scaled_limbs(rotations, hinges, middle), frames), allowed)
        high = np.where(full & bad, middle, high)
        low = np.where(full & ~bad, middle, low)
    fractions[frames] = low
    return fractions


def scaled_limbs(rotations: np.ndarray, hinges: np.ndarray, fractions: np.ndarray):
    """The offsets (F, 9, 3), (F, 4) with each limb's channels multiplied by its fraction
    (F, 3)."""
    rotations, hinges = np.array(rotations), np.array(hinges)
    for limb, (channels, joints) in enumerate(zip(_LIMB_ROTATIONS, _LIMB_HINGES)):
        rotations[:, list(channels)] *= fractions[:, limb, None, None]
        hinges[:, list(joints)] *= fractions[:, limb, None]
    return rotations, hinges


class _Look(NamedTuple):
    """A pose's link frames and contacts, computed once for the checks that read them."""

    positions: np.ndarray
    orientations: np.ndarray
    found: body_contact.Contacts


def look_at(pose) -> _Look:
    """``pose``'s link frames and contacts, computed once for the checks that read them."""
    positions, orientations = hum.forward_kinematics(
        pose.root_positions, pose.root_rotations, pose.joint_quaternions, pose.hinge_angles)
    return _Look(positions, orientations, body_contact.contacts(positions, orientations))


def _limb_violations(depths: np.ndarray, allowed: np.ndarray) -> np.ndarray:
    """(F, 3) whether each limb has a pair of ``depths`` (F, P) deeper than ``allowed``."""
    return np.any((depths > allowed)[:, None, :] & _LIMB_PAIRS[None], axis=2)


def _violations(pose, allowed: np.ndarray) -> np.ndarray:
    """(F, 3) whether each limb of ``pose`` has a pair deeper than ``allowed`` (F, P)."""
    return _limb_violations(look_at(pose).found.depths, allowed)


def spread(give: np.ndarray, frames: int, loop: bool) -> np.ndarray:
    """(F, K) how far each limb gives way (any non-negative amount, 0: not at all), eased in
    time: widened to its largest within ``frames`` on either side, then averaged over the same
    window, so it is never less than it was (every frame of the average's window has a
    maximum that covers it) and changes over about ``2 * frames`` frames; ``loop``: the clip
    wraps."""
    give = np.asarray(give, dtype=float)
    if frames <= 0 or not give.any():
        return give
    count = give.shape[0]
    offsets = np.arange(-frames, frames + 1)
    index = offsets[None, :] + np.arange(count)[:, None]
    index = index % count if loop else np.clip(index, 0, count - 1)
    return give[index].max(axis=1)[index].mean(axis=1)


class ClipEasing:
    """How a clip eases its limbs' give-way: :func:`spread` over ``frames`` frames on either
    side (``loop``: the clip wraps), and a turn spread to the frames around a contact turns
    about that contact's axis."""

    def __init__(self, frames: int, loop: bool):
        self.frames, self.loop = int(frames), bool(loop)

    def give(self, give: np.ndarray, kind: str) -> np.ndarray:
        return spread(give, self.frames, self.loop)

    def axes(self, axes: np.ndarray, inside: np.ndarray) -> np.ndarray:
        return _nearest_axes(axes, inside, self.loop)


class StreamEasing:
    """How a stream of single frames eases its limbs' give-way: at once up to what keeps a
    limb out of the body, back down no faster than 1 / (2 ``seconds``) per second, each kind
    on its own; a turn that is easing back keeps the axis of its last contact.  Call
    :meth:`advance` with each frame's time step first."""

    def __init__(self, seconds: float):
        self.seconds = float(seconds)
        self.reset()

    def reset(self) -> None:
        self._give: dict[str, np.ndarray] = {}
        self._axes: np.ndarray | None = None
        self._dt = 0.0

    def advance(self, dt: float) -> None:
        self._dt = max(float(dt), 0.0)

    def give(self, give: np.ndarray, kind: str) -> np.ndarray:
        fall = np.inf if self.seconds <= 0.0 else self._dt / (2.0 * self.seconds)
        last = self._give.get(kind)
        eased = give if last is None or last.shape != give.shape else np.maximum(give, last - fall)
        self._give[kind] = eased
        return eased.copy()

    def axes(self, axes: np.ndarray, inside: np.ndarray) -> np.ndarray:
        if self._axes is not None and self._axes.shape == axes.shape:
            axes = np.where(inside[..., None], axes, self._axes)
        self._axes = axes
        return axes


def clear_limbs(before, rotations: np.ndarray, hinges: np.ndarray, compose, ease=None,
                allowed: np.ndarray | None = None):
    """The pose ``compose(rotations, hinges)`` (the offsets added to ``before``) with its legs'
    offsets scaled back and its arms turned out or scaled back wherever they would be in the
    body (module docstring; :func:`clear_arms` for the arms); ``ease`` as there, with kind
    "legs" for the legs' give-way (F, 1).  ``allowed``: (F, P) or (1, P), what each
    pair may overlap (default :func:`allowance` of ``before``)."""
    allowed = allowance(before) if allowed is None else allowed
    full = compose(rotations, hinges)
    look = look_at(full)
    inside = _limb_violations(look.found.depths, allowed)
    give = np.zeros((inside.shape[0], 1))
    if inside[:, 2].any():
        give = 1.0 - limb_fractions(rotations, hinges, compose, allowed, limbs=(2,),
                                    full=inside)[:, 2:]
    if ease is not None:
        give = ease.give(give, "legs")
    if not give.any():
        return clear_arms(before, full, allowed, ease, look)
    fractions = np.ones((inside.shape[0], len(LIMBS)))
    fractions[:, 2:] = 1.0 - give
    return clear_arms(before, compose(*scaled_limbs(rotations, hinges, fractions)), allowed, ease)


def leg_excess(pose, allowed: np.ndarray, look: _Look | None = None) -> np.ndarray:
    """(F,) metres by which one leg of ``pose`` (a :class:`~eemc.synthesis.pose_offsets.PoseArrays`)
    is deeper in the other than ``allowed`` (F, P) or (1, P) lets it be; negative where it is
    clear by that much.  ``look``: ``pose``'s frames and contacts, if already computed."""
    look = look_at(pose) if look is None else look
    margin = look.found.depths - allowed
    return np.where(_LIMB_PAIRS[2][None], margin, -np.inf).max(axis=1)


def feet_fraction(excess: np.ndarray, narrowing: np.ndarray) -> float:
    """The largest fraction in [0, 1] of the feet's sideways offsets that takes the legs
    out of each other where they are ``excess`` (F,) metres too deep, if the feet narrowed
    the stance by ``narrowing`` (F,) metres there (the first-order estimate: a leg comes out
    by as much as its foot moves back out); 1 where no frame is too deep or where the feet
    narrowed none of them (moving a foot that went outwards back in would not help)."""
    deep = (excess > 0.0) & (narrowing > 0.0)
    if not deep.any():
        return 1.0
    return float(np.clip((1.0 - excess[deep] / narrowing[deep]).min(), 0.0, 1.0))


MAX_SWIVEL = 0.5
"""Radians a leg may be turned about its hip-ankle axis to take its knee out of the other."""
_LEG_SIDES = (("left", -1.0), ("right", 1.0))
"""Each leg and the sign of the character's right (z') that is outward for it."""


def heading_right(headings: np.ndarray) -> np.ndarray:
    """(F, 3) the world direction of the character's right (the heading frame's z') for
    heading angles (F,) radians."""
    headings = np.asarray(headings, dtype=float)
    return rot.rotate(rot.from_axis_angle(rot.UP, headings),
                      np.broadcast_to(np.array([0.0, 0.0, 1.0]), headings.shape + (3,)))


def _swivelled(pose, look: _Look, headings: np.ndarray, angles: np.ndarray, frames=None):
    """``pose`` with each leg turned by ``angles`` (F,) radians about the axis from its hip
    joint to its ankle, the knee outwards (away from the other leg), at ``frames`` (an index
    array, None for all; ``look`` and ``headings`` (F,) radians are of all frames).  The
    ankle stays where it is, and the foot keeps its world orientation: the hip's local
    rotation q becomes O^-1 R O q for the root's world rotation O, the ankle's K^-1 R^-1 K q
    for the knee link's world rotation K."""
    take = slice(None) if frames is None else frames
    positions, orientations = look.positions[take], look.orientations[take]
    joints = np.array(pose.joint_quaternions[take])
    right = heading_right(np.asarray(headings)[take])
    root = orientations[:, 0]
    for side, outward in _LEG_SIDES:
        hip, knee, ankle = (hum.LINK_INDEX[f"{side}_{part}"] for part in ("hip", "knee", "ankle"))
        axis = positions[:, ankle] - positions[:, hip]
        axis /= np.maximum(np.linalg.norm(axis, axis=-1, keepdims=True), 1e-9)
        # which way about the axis moves the knee outwards
        sweep = rot.cross(axis, positions[:, knee] - positions[:, hip])
        sign = np.where((sweep * right).sum(axis=-1) * outward >= 0.0, 1.0, -1.0)
        turn = rot.from_exp_map(axis * (sign * angles)[:, None])
        thigh = hum.SPHERICAL_INDEX[f"{side}_hip"]
        foot = hum.SPHERICAL_INDEX[f"{side}_ankle"]
        joints[:, thigh] = rot.multiply(rot.multiply(rot.conjugate(root), turn),
                                        rot.multiply(root, joints[:, thigh]))
        shin = orientations[:, knee]
        joints[:, foot] = rot.multiply(rot.multiply(rot.conjugate(shin), rot.conjugate(turn)),
                                       rot.multiply(shin, joints[:, foot]))
    return type(pose)(pose.root_positions[take], pose.root_rotations[take], rot.normalize(joints),
                      pose.hinge_angles[take])


def swivel_knees(pose, allowed: np.ndarray, headings: np.ndarray, ease=None,
                 look: _Look | None = None):
    """``pose`` (a :class:`~eemc.synthesis.pose_offsets.PoseArrays` whose feet are placed)
    with both legs turned about their hip-ankle axes, knees outwards, by the smallest angle up
    to :data:`MAX_SWIVEL` (bisection) that takes one leg out of the other where it is deeper
    than ``allowed`` (F, P) or (1, P); ``headings`` (F,) radians say which way is outward.  The
    feet stay where they are, with their orientation.  ``ease`` (a :class:`ClipEasing` or
    :class:`StreamEasing`) eases the angle in time (kind "swivel"); ``pose`` itself where no
    leg is too deep.  ``look``: ``pose``'s frames and contacts (:func:`look_at`), if known."""
    look = look_at(pose) if look is None else look
    deep = _limb_violations(look.found.depths, allowed)[:, 2]
    if not deep.any():
        return pose
    frames = np.flatnonzero(deep)
    limit = allowed[frames] if allowed.shape[0] > 1 else allowed
    low, high = np.zeros(frames.size), np.full(frames.size, MAX_SWIVEL)
    for _ in range(BISECTION_STEPS):
        middle = 0.5 * (low + high)
        bad = _limb_violations(look_at(_swivelled(pose, look, headings, middle, frames)).found.depths,
                               limit)[:, 2]
        low, high = np.where(bad, middle, low), np.where(bad, high, middle)
    angles = np.zeros(deep.shape[0])
    angles[frames] = high
    if ease is not None:
        angles = MAX_SWIVEL * ease.give(angles[:, None] / MAX_SWIVEL, "swivel")[:, 0]
    return _swivelled(pose, look, headings, angles)


# ----------------------------------------------------------- arms: turned out, then scaled
MAX_TURN = 0.8
"""Radians an upper arm may be turned out of the body before its offsets are scaled back."""
_SHOULDERS = (hum.LINK_INDEX["right_shoulder"], hum.LINK_INDEX["left_shoulder"])
_SHOULDER_JOINTS = (hum.SPHERICAL_INDEX["right_shoulder"], hum.SPHERICAL_INDEX["left_shoulder"])
_CHEST = hum.LINK_INDEX["chest"]
_ARM_FIRST = np.array([[bool(_LIMB_LINKS[arm] & {pair[0]}) for pair in body_contact.PAIRS]
                       for arm in range(2)])
"""(2, P): whether the arm's link is the pair's first shape (else its second)."""


def _turn_directions(look: _Look, allowed: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per frame and arm, the world axis (F, 2, 3) about which turning the upper arm at the
    shoulder moves the arm's nearest contact straight out of the other shape (zero where
    there is no such axis), and whether the arm is in the body and has that axis (F, 2)."""
    found = look.found
    margin = found.depths - allowed
    rows = np.arange(margin.shape[0])
    axes = np.zeros((margin.shape[0], 2, 3))
    inside = np.zeros((margin.shape[0], 2), dtype=bool)
    for arm in range(2):
        pair = np.argmax(np.where(_LIMB_PAIRS[arm], margin, -np.inf), axis=1)
        first = _ARM_FIRST[arm][pair][:, None]
        on_arm = np.where(first, found.first[rows, pair], found.second[rows, pair])
        other = np.where(first, found.second[rows, pair], found.first[rows, pair])
        lever = on_arm - look.positions[:, _SHOULDERS[arm]]
        axis = rot.cross(lever, on_arm - other)
        length = np.linalg.norm(axis, axis=-1, keepdims=True)
        usable = length[:, 0] > 1e-8
        axes[:, arm] = np.where(usable[:, None], axis / np.maximum(length, 1e-12), 0.0)
        inside[:, arm] = (margin[rows, pair] > 0.0) & usable
    return axes, inside


def _nearest_axes(axes: np.ndarray, inside: np.ndarray, loop: bool = False) -> np.ndarray:
    """(F, 2, 3) ``axes`` with each frame where an arm is not in the body given an axis from
    the frames where it is: easing spreads a turn to the frames around a contact, and there
    it must be the contact's turn.  Between two contacts the axis goes from the earlier's to
    the later's in proportion to the frames between (normalised), so a turn that spans both
    does not jump from one axis to the other; before the first contact and after the last
    it is theirs.  ``loop``: the clip wraps, so the last frames lie between its last contact
    and its first (as :func:`spread` sees it)."""
    axes = np.array(axes)
    count = axes.shape[0]
    frames = np.arange(count)
    for arm in range(2):
        hits = np.flatnonzero(inside[:, arm])
        free = ~inside[:, arm]
        if not hits.size or not free.any():
            continue
        place = np.searchsorted(hits, frames)
        if loop:
            before, after = hits[(place - 1) % hits.size], hits[place % hits.size]
            span = (after - before) % count
            span = np.where(span == 0, count, span)
            weight = ((frames - before) % count) / span
        else:
            before = hits[np.clip(place - 1, 0, hits.size - 1)]
            after = hits[np.clip(place, 0, hits.size - 1)]
            span = np.maximum(after - before, 1)
            weight = np.clip((frames - before) / span, 0.0, 1.0)
        mixed = (1.0 - weight)[:, None] * axes[before, arm] + weight[:, None] * axes[after, arm]
        length = np.linalg.norm(mixed, axis=-1, keepdims=True)
        nearest = np.where((weight <= 0.5)[:, None], axes[before, arm], axes[after, arm])
        blended = np.where(length > 1e-6, mixed / np.maximum(length, 1e-12), nearest)
        axes[free, arm] = blended[free]
    return axes


def _turned(pose, chest: np.ndarray, axes: np.ndarray, angles: np.ndarray, frames=None):
    """``pose`` with each upper arm turned by ``angles`` (F, 2) radians about world ``axes``
    (F, 2, 3) at its shoulder: the local rotation q becomes C^-1 R C q for the chest's world
    rotation ``chest`` (F, 4) (the turn is in the world, the joint in its parent's frame)."""
    take = slice(None) if frames is None else frames
    chest = chest[take]
    joints = np.array(pose.joint_quaternions[take])
    for arm, joint in enumerate(_SHOULDER_JOINTS):
        turn = rot.from_exp_map(axes[:, arm] * angles[:, arm, None])
        joints[:, joint] = rot.multiply(rot.multiply(rot.conjugate(chest), turn),
                                        rot.multiply(chest, joints[:, joint]))
    return type(pose)(pose.root_positions[take], pose.root_rotations[take], joints,
                      pose.hinge_angles[take])


def clear_arms(before, after, allowed: np.ndarray | None = None, ease=None,
               look: _Look | None = None):
    """``after`` with its arms out of the body: ``before`` and ``after`` are
    :class:`~eemc.synthesis.pose_offsets.PoseArrays` of the same frames, the pose before and
    after an edit; ``allowed`` their :func:`allowance` (computed if not given), ``look``
    ``after``'s frames and contacts if already computed.

    First each arm that is deeper in the body than ``allowed`` is turned at the shoulder,
    about the axis that moves its nearest contact straight out, by the smallest angle up to
    :data:`MAX_TURN` that clears it (bisection): the arm keeps its bend and its swing, held a
    little away from the body.  Where that is not enough, the arm's change from ``before``
    is scaled back (:func:`limb_fractions`).  ``ease``, if given (a :class:`ClipEasing` or
    :class:`StreamEasing`), eases each step's give-way (F, 2) in time (``ease.give(give,
    kind)``, kind "turn": angles over :data:`MAX_TURN`; "scale": 1 - fraction) and gives
    the frames that turn without a contact of their own an axis (``ease.axes``).  Returns
    ``after`` itself when nothing gives way."""
    allowed = allowance(before) if allowed is None else allowed
    look = look_at(after) if look is None else look
    arms_in = _limb_violations(look.found.depths, allowed)[:, :2]
    if arms_in.any():
        axes, inside = _turn_directions(look, allowed)
    else:                                         # the common case: both arms clear
        count = look.positions.shape[0]
        axes, inside = np.zeros((count, 2, 3)), np.zeros((count, 2), dtype=bool)
    angles = np.zeros(inside.shape)
    chest = look.orientations[:, _CHEST]          # the arms' turns do not move the chest
    frames = np.flatnonzero(inside.any(axis=1))
    if frames.size:
        need, limit, sub_axes = inside[frames], allowed[frames], axes[frames]
        low, high = np.zeros(need.shape), np.where(need, MAX_TURN, 0.0)
        for _ in range(BISECTION_STEPS):
            middle = 0.5 * (low + high)
            bad = _violations(_turned(after, chest, sub_axes, middle, frames), limit)[:, :2]
            low = np.where(need & bad, middle, low)
            high = np.where(need & ~bad, middle, high)
        angles[frames] = high
    if ease is not None:
        angles = MAX_TURN * ease.give(angles / MAX_TURN, "turn")
        axes = ease.axes(axes, inside)
    if angles.any():
        turned = _turned(after, chest, axes, angles)
        remaining = _violations(turned, allowed)[:, :2]
    else:
        turned, remaining = after, arms_in
    return _scaled_back(before, turned, allowed, ease, remaining)


def _scaled_back(before, after, allowed: np.ndarray, ease, inside: np.ndarray):
    """``after`` with each arm's change from ``before`` (shoulder and elbow) scaled back where
    the arm is still in the body (``inside`` (F, 2)); ``after`` itself where nothing is."""
    count = after.root_positions.shape[0]
    give = np.zeros((count, 2))
    if not inside.any() and ease is None:
        return after
    joints, elbows = list(_SHOULDER_JOINTS), [joint for limb in _LIMB_HINGES[:2] for joint in limb]
    arms = [_CHANNEL[hum.SPHERICAL_JOINTS[joint]] for joint in joints]

    def offsets():
        rotations = np.zeros((count, len(_CHANNEL) + 1, 3))
        hinges = np.zeros((count, hum.NUM_HINGE))
        rotations[:, arms] = rot.to_exp_map(rot.multiply(
            rot.conjugate(before.joint_quaternions[:, joints]), after.joint_quaternions[:, joints]))
        hinges[:, elbows] = after.hinge_angles[:, elbows] - before.hinge_angles[:, elbows]
        return rotations, hinges

    def compose(rotations, hinges, frames=None):
        take = slice(None) if frames is None else frames
        quaternions = np.array(after.joint_quaternions[take])
        quaternions[:, joints] = rot.multiply(before.joint_quaternions[take][:, joints],
                                              rot.from_exp_map(rotations[:, arms]))
        angles = np.array(after.hinge_angles[take])
        angles[:, elbows] = before.hinge_angles[take][:, elbows] + hinges[:, elbows]
        return type(after)(after.root_positions[take], after.root_rotations[take], quaternions,
                           angles)

    rotations = hinges = None
    if inside.any():
        rotations, hinges = offsets()
        full = np.concatenate([inside, np.zeros((count, 1), dtype=bool)], axis=1)
        give = 1.0 - limb_fractions(rotations, hinges, compose, allowed, limbs=(0, 1),
                                    full=full)[:, :2]
    found = give
    if ease is not None:
        give = ease.give(give, "scale")
    if not give.any():
        return after
    if rotations is None:
        rotations, hinges = offsets()
    fractions = np.ones((count, len(LIMBS)))
    fractions[:, :2] = 1.0 - give
    eased = compose(*scaled_limbs(rotations, hinges, fractions))
    if ease is None or not found.any():
        return eased
    # The change scaled here includes the turn of the step before: easing a neighbour's
    # scale-back into a frame that a turn had cleared can undo that turn (part of the way
    # back, the arm passes through the body).  Such a frame gives way further, towards the
    # pose before the edit, by the least that clears it (bisection between its eased
    # give-way and all of it), so it stays near its neighbours; the fraction found for it
    # (clear by construction) is the fallback where even all of it does not clear.
    undone = _violations(eased, allowed)[:, :2]
    if not undone.any():
        return eased
    give = np.array(give)
    rows = np.flatnonzero(undone.any(axis=1))
    need, limit = undone[rows], allowed[rows] if allowed.shape[0] > 1 else allowed
    low, high = give[rows], np.where(need, 1.0, give[rows])

    def bad_at(trial: np.ndarray) -> np.ndarray:
        part = np.ones((rows.size, len(LIMBS)))
        part[:, :2] = 1.0 - trial
        return _violations(compose(*scaled_limbs(rotations[rows], hinges[rows], part), rows),
                           limit)[:, :2]

    for _ in range(BISECTION_STEPS):
        middle = np.where(need, 0.5 * (low + high), give[rows])
        bad = bad_at(middle)
        low, high = np.where(need & bad, middle, low), np.where(need & ~bad, middle, high)
    give[rows] = np.where(need & bad_at(high), found[rows], high)
    fractions[:, :2] = 1.0 - give
    return compose(*scaled_limbs(rotations, hinges, fractions))
