"""Skeleton maps: which joints of a user's BVH play which part in the retargeting.

The converter (:mod:`eemc.retarget`) reads a source skeleton through twenty-one
*roles*, named after the Bandai joints it was first written for
(:data:`ROLES`: ``Hips``, ``Spine``, ``Chest``, ``Neck``, ``Head``, and per side
``Shoulder``, ``UpperArm``, ``LowerArm``, ``Hand``, ``UpperLeg``, ``LowerLeg``,
``Foot``, ``Toes``).  A :class:`SkeletonMap` names, for every role, the source
joints that may play it, first match wins.  Built-in maps (:data:`BUILT_IN_MAPS`):

- ``bandai``: the Bandai-Namco rig (the training data); its joint axes are known,
  so the converter reads limb and head twist from them (``joint_axes``);
- ``cmu``: the CMU motion-capture database's rig (``LHipJoint``, ``LeftUpLeg``,
  ``LowerBack``, ``Spine1``, ``Neck1``, ...; tried after ``mixamo``, below);
- ``mixamo``: Mixamo-style names (``Hips``, ``Spine2``, ``LeftUpLeg``, ``LeftToeBase`` or
  ``LeftToe``), with or without a ``namespace:`` prefix: Mixamo exports
  (``mixamorig:Hips``) and LaFAN1;
- ``cmu`` after it (CMU has ``Spine1`` where Mixamo has ``Spine2``);
- ``rigify``: Blender's Rigify deform bones (``DEF-thigh.L``, ``DEF-spine.003``, ...).

Names are compared case-blind after dropping a ``namespace:`` prefix and a Blender
``DEF-``/``ORG-`` prefix (:func:`normalise_name`).  A rig without a chest/spine split,
a neck joint or clavicles lends one role's joint to the other (:data:`FALLBACKS`); one
without toe joints takes the toes from the foot's End Site.  A map is chosen automatically:
a built-in map whose every role finds a joint (:func:`choose_map`); none
fitting is one error listing, per map, what was missing; of several that fit, the one
needing the fewest stand-ins wins.  Anything else takes a
user map file (``--skeleton-map MAP.json``, :func:`load_map`)::

    {"name": "my rig", "units_to_metres": 0.01,
     "roles": {"Hips": "pelvis", "UpperLeg_L": ["thigh_l", "LeftUpLeg"], ...}}

Only ``roles`` is required; a role left out takes the built-in Mixamo names.
``units_to_metres`` is optional (default: found from the leg length,
:func:`detect_units`); so is ``up_axis`` (``"y"`` or ``"z"``; default: found from
the first frame, :func:`detect_up_axis`).
"""
from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from eemc.errors import InputError

SIDES = (("L", "Left"), ("R", "Right"))
"""(role and Rigify suffix, CMU/Mixamo word) per side."""

_CENTRE_ROLES = ("Hips", "Spine", "Chest", "Neck", "Head")
_SIDE_ROLES = ("Shoulder", "UpperArm", "LowerArm", "Hand", "UpperLeg", "LowerLeg", "Foot", "Toes")
ROLES: tuple[str, ...] = _CENTRE_ROLES + tuple(
    f"{role}_{side}" for side in ("L", "R") for role in _SIDE_ROLES)
"""The roles of the retargeting, in the order the error messages list them."""

UNIT_CANDIDATES: dict[str, float] = {"metres": 1.0, "centimetres": 0.01, "inches": 0.0254,
                                     "millimetres": 0.001, "CMU units": 0.056444}
"""Metres per file unit that :func:`detect_units` chooses from (the CMU conversion's unit is
(1 / 0.45) inches x 2.54 cm, about 0.056 m)."""

FALLBACKS: dict[str, str] = {"Chest": "Spine", "Spine": "Chest", "Neck": "Head",
                              **{f"Shoulder_{s}": f"UpperArm_{s}" for s in ("L", "R")}}
"""A role no joint plays may be played by the joint of another role: a rig without a
chest/spine split, without a neck joint, or without clavicles.  (A missing toe joint is taken from the foot's
End Site instead: :data:`END_SITE_ROLES`.)"""
END_SITE_ROLES: dict[str, str] = {f"Toes_{s}": f"Foot_{s}" for s in ("L", "R")}
"""A role that, with no joint for it, is the End Site of another role's joint."""
END_SITE = "<end site>"
"""What :meth:`SkeletonMap.resolve` gives for a role played by an End Site."""

TYPICAL_LEG_METRES = 0.85
"""An adult's hip-to-ankle length, metres: the leg length the unit detection aims at."""


@dataclass(frozen=True)
class SkeletonMap:
    """Which source joints play each role (module docs)."""

    name: str
    roles: Mapping[str, tuple[str, ...]]
    """Role -> candidate joint names, first match wins."""
    joint_axes: bool = False
    """The rig's joint axes are the Bandai rig's (limb joints' +Y to the actor's left, the
    head's +X up, +Z left): the converter may read twist from them."""
    units_to_metres: float | None = None
    """Metres per file unit; None: :func:`detect_units`."""
    up_axis: str | None = None
    """``"y"`` or ``"z"``; None: :func:`detect_up_axis`."""

    def __post_init__(self) -> None:
        missing = [role for role in ROLES if not self.roles.get(role)]
        if missing:
            raise ValueError(f"skeleton map {self.name!r} names no joint for {', '.join(missing)}")
        unknown = sorted(set(self.roles) - set(ROLES))
        if unknown:
            raise ValueError(f"skeleton map {self.name!r}: unknown roles {', '.join(unknown)} "
                             f"(the roles are {', '.join(ROLES)})")
        if self.units_to_metres is not None and not (
                math.isfinite(self.units_to_metres) and self.units_to_metres > 0):
            raise ValueError(f"skeleton map {self.name!r}: units_to_metres must be > 0")
        if self.up_axis not in (None, "y", "z"):
            raise ValueError(f"skeleton map {self.name!r}: up_axis must be 'y' or 'z'")
        object.__setattr__(self, "roles", {role: tuple(self.roles[role]) for role in ROLES})

    def resolve(self, joint_names: Sequence[str], end_site_owners: Sequence[str] = ()
                ) -> dict[str, str] | list[str]:
        """Role -> the joint playing it, or the list of roles no joint plays.

        A role without a joint takes its :data:`FALLBACKS` role's joint, or, for the toes,
        :data:`END_SITE` when the foot's joint owns an End Site (``end_site_owners``: the
        joints that do)."""
        return with_stand_ins(self.resolve_direct(joint_names), end_site_owners)

    def resolve_direct(self, joint_names: Sequence[str]) -> dict[str, str]:
        """Role -> joint for the roles a joint of ``joint_names`` plays by name."""
        by_name = {normalise_name(name): name for name in joint_names}
        found = {}
        for role, candidates in self.roles.items():
            joint = next((by_name[normalise_name(c)] for c in candidates
                          if normalise_name(c) in by_name), None)
            if joint is not None:
                found[role] = joint
        return found


def with_stand_ins(found: Mapping[str, str], end_site_owners: Sequence[str] = ()
                   ) -> dict[str, str] | list[str]:
    """``found`` (role -> joint by name) completed with stand-ins (:meth:`SkeletonMap.resolve`),
    or the list of roles still without a joint."""
    found = dict(found)
    for role, other in FALLBACKS.items():
        if role not in found and other in found:
            found[role] = found[other]
    owners = set(end_site_owners)
    for role, owner in END_SITE_ROLES.items():
        if role not in found and found.get(owner) in owners:
            found[role] = END_SITE
    missing = [role for role in ROLES if role not in found]
    return missing or found


def _describe(skeleton_map: SkeletonMap, roles: Sequence[str]) -> str:
    """``Role (candidate/candidate)``, ... for an error message."""
    return ", ".join(f"{role} ({'/'.join(skeleton_map.roles[role])})" for role in roles)


def normalise_name(name: str) -> str:
    """A joint name as maps compare it: no ``namespace:`` prefix, no Blender ``DEF-``/``ORG-``/
    ``MCH-`` prefix, lower case."""
    name = name.rsplit(":", 1)[-1].strip()
    for prefix in ("DEF-", "ORG-", "MCH-"):
        if name.upper().startswith(prefix):
            name = name[len(prefix):]
    return name.lower()


def _sided(table: Mapping[str, Sequence[str]]) -> dict[str, tuple[str, ...]]:
    """Per-side roles from templates with {side} (Left/Right) and {S} (L/R)."""
    return {f"{role}_{suffix}": tuple(t.format(side=word, S=suffix) for t in templates)
            for suffix, word in SIDES for role, templates in table.items()}


# Mixamo's clavicle joint and CMU's LeftShoulder (which starts where the neck does, on both
# sides) make a poor shoulder line: it is taken between the upper arms
_MIXAMO_SIDES = {"Shoulder": ("{side}Arm",), "UpperArm": ("{side}Arm",),
                 "LowerArm": ("{side}ForeArm",), "Hand": ("{side}Hand",),
                 "UpperLeg": ("{side}UpLeg",), "LowerLeg": ("{side}Leg",),
                 "Foot": ("{side}Foot",), "Toes": ("{side}ToeBase", "{side}Toe")}

BUILT_IN_MAPS: tuple[SkeletonMap, ...] = (
    SkeletonMap("bandai", dict(
        {role: (role,) for role in _CENTRE_ROLES},
        **_sided({role: (f"{role}_{{S}}",) for role in _SIDE_ROLES})), joint_axes=True,
        units_to_metres=0.01, up_axis="y"),
    SkeletonMap("mixamo", dict(
        Hips=("Hips",), Spine=("Spine",), Chest=("Spine2",), Neck=("Neck",), Head=("Head",),
        **_sided(_MIXAMO_SIDES))),
    SkeletonMap("cmu", dict(
        Hips=("Hips",), Spine=("Spine", "LowerBack"), Chest=("Spine1", "Spine"),
        Neck=("Neck", "Neck1"), Head=("Head",),
        **_sided({**_MIXAMO_SIDES, "Toes": ("{side}ToeBase",)}))),
    SkeletonMap("rigify", dict(
        Hips=("spine",), Spine=("spine.001",), Chest=("spine.003", "spine.002"),
        Neck=("spine.004",), Head=("spine.006", "spine.005"),
        **_sided({"Shoulder": ("upper_arm.{S}",), "UpperArm": ("upper_arm.{S}",),
                  "LowerArm": ("forearm.{S}",), "Hand": ("hand.{S}",),
                  "UpperLeg": ("thigh.{S}",), "LowerLeg": ("shin.{S}",),
                  "Foot": ("foot.{S}",), "Toes": ("toe.{S}",)}))),
)
"""The maps tried, in this order, when none is given (module docs)."""
MAPS_BY_NAME = {skeleton_map.name: skeleton_map for skeleton_map in BUILT_IN_MAPS}


def choose_map(joint_names: Sequence[str], source: str | os.PathLike = "<bvh>",
               end_site_owners: Sequence[str] = ()) -> tuple[SkeletonMap, dict[str, str]]:
    """The built-in map every role of which finds a joint, and its role -> joint
    (:meth:`SkeletonMap.resolve`); of several, the one that needs the fewest stand-ins
    (:data:`FALLBACKS`, End Sites), then the first.

    Raises:
        InputError: naming ``source``, listing per map the roles it could not fill.
    """
    misses, fits = [], []
    for order, skeleton_map in enumerate(BUILT_IN_MAPS):
        direct = skeleton_map.resolve_direct(joint_names)
        found = with_stand_ins(direct, end_site_owners)
        if isinstance(found, dict):
            fits.append((len(ROLES) - len(direct), order, skeleton_map, found))
            continue
        shown = _describe(skeleton_map, found[:3])
        more = f" and {len(found) - 3} more" if len(found) > 3 else ""
        misses.append(f"{skeleton_map.name}: no {shown}{more}")
    if fits:                  # the map needing the fewest stand-ins, then the first
        _, _, skeleton_map, found = min(fits, key=lambda fit: fit[:2])
        return skeleton_map, found
    raise InputError("no skeleton map fits this BVH (" + "; ".join(misses)
                     + "); give one with --skeleton-map MAP.json", source)


def resolve_map(skeleton_map: SkeletonMap, joint_names: Sequence[str],
                source: str | os.PathLike = "<bvh>", end_site_owners: Sequence[str] = ()
                ) -> dict[str, str]:
    """Role -> joint of a given map (:meth:`SkeletonMap.resolve`).

    Raises:
        InputError: naming ``source`` and the roles the map could not fill.
    """
    found = skeleton_map.resolve(joint_names, end_site_owners)
    if isinstance(found, list):
        raise InputError(f"skeleton map {skeleton_map.name!r} finds no joint for "
                         + _describe(skeleton_map, found), source)
    return found


def load_map(path: str | os.PathLike) -> SkeletonMap:
    """A user map file (module docs).

    Raises:
        InputError: naming the file, for a missing, malformed or incomplete map.
    """
    from eemc.files import read_text_file

    path = Path(path)
    try:
        data = json.loads(read_text_file(path))
    except json.JSONDecodeError as exc:
        raise InputError(f"not a JSON skeleton map ({exc})", path) from None
    if not isinstance(data, dict) or not isinstance(data.get("roles"), dict):
        raise InputError('a skeleton map is a JSON object with a "roles" object', path)
    defaults = MAPS_BY_NAME["mixamo"].roles
    roles = dict(defaults)
    for role, joints in data["roles"].items():
        joints = [joints] if isinstance(joints, str) else joints
        if not isinstance(joints, list) or not all(isinstance(j, str) and j for j in joints):
            raise InputError(f"role {role!r} must name a joint or a list of joints", path)
        roles[role] = tuple(joints)
    try:
        return SkeletonMap(str(data.get("name", path.stem)), roles,
                           units_to_metres=data.get("units_to_metres"),
                           up_axis=data.get("up_axis"))
    except (TypeError, ValueError) as exc:
        raise InputError(str(exc), path) from None


# ------------------------------------------------------------- units and axes
def detect_units(leg_length: float) -> tuple[str, float]:
    """(name, metres per unit) of :data:`UNIT_CANDIDATES` making a hip-to-ankle length of
    ``leg_length`` file units nearest :data:`TYPICAL_LEG_METRES` (by ratio)."""
    if not (math.isfinite(leg_length) and leg_length > 0):
        raise ValueError("the legs have no length")
    return min(UNIT_CANDIDATES.items(),
               key=lambda item: abs(math.log(leg_length * item[1] / TYPICAL_LEG_METRES)))


def detect_up_axis(hips: np.ndarray, head: np.ndarray) -> str:
    """``"y"`` or ``"z"``: the world axis along which the head (3,) is furthest above the hips
    (3,) in the first frame (a character standing or walking)."""
    up = np.asarray(head, dtype=float) - np.asarray(hips, dtype=float)
    return "z" if abs(up[2]) > abs(up[1]) else "y"


Z_UP_TO_Y_UP = np.array([-math.sqrt(0.5), 0.0, 0.0, math.sqrt(0.5)])
"""Quaternion (x, y, z, w) turning a Z-up world into the Y-up world: -90 degrees about +X
((x, y, z) -> (x, z, -y))."""
