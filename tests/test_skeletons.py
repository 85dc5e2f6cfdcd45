"""Other people's rigs (eemc.skeletons, eemc.retarget): one Bandai clip rebuilt as a CMU, a
Mixamo (with and without its namespace, as LaFAN1 names it) and a Rigify skeleton, in inches,
CMU units, Z-up and at 120 fps.

Each variant holds the same motion, so its conversion must equal the original's
converted the same way (from joint positions, without the Bandai joint axes);
that conversion must in turn stay close to the Bandai one.
"""
from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from eemc import rotations as rot
from eemc import skeletons
from eemc.bvh import Bvh, quaternions_to_euler_degrees, read_bvh, write_bvh
from eemc.cli import main
from eemc.errors import InputError
from eemc.motion import load_motion
from eemc.retarget import bvh_file_to_motion, bvh_to_motion

WALK = Path(__file__).parent / "fixtures" / "bandai" / "dataset-1_walk_normal_001.bvh"
POSITIONS_ONLY = skeletons.SkeletonMap(
    "bandai positions", {**skeletons.MAPS_BY_NAME["bandai"].roles,
                         "Shoulder_L": ("UpperArm_L",), "Shoulder_R": ("UpperArm_R",)},
    units_to_metres=0.01, up_axis="y")
"""The Bandai rig read the way every other rig is: from joint positions only, the shoulder
line between the upper arms."""


@pytest.fixture(scope="module")
def walk() -> Bvh:
    return read_bvh(WALK)


@pytest.fixture(scope="module")
def reference(walk):
    return bvh_to_motion(walk, skeleton_map=POSITIONS_ONLY)


def renamed(bvh: Bvh, skeleton_map: skeletons.SkeletonMap, prefix: str = "") -> Bvh:
    """``bvh`` with each Bandai joint renamed to the first name ``skeleton_map`` gives its
    role; where two roles share a name (CMU's and Mixamo's shoulder line runs between the
    upper arms) the upper arm takes it and the Bandai clavicle keeps its own name."""
    bandai = skeletons.MAPS_BY_NAME["bandai"].roles
    by_joint, taken = {}, set()
    for role in sorted(skeletons.ROLES, key=lambda r: r.startswith("Shoulder")):
        name = prefix + skeleton_map.roles[role][0].rsplit(":", 1)[-1]
        if name not in taken:
            by_joint[bandai[role][0]] = name
            taken.add(name)
    return dataclasses.replace(bvh, joint_names=tuple(by_joint.get(n, n) for n in bvh.joint_names))


def at_120_fps(bvh: Bvh) -> Bvh:
    """A 30 fps ``bvh`` with three frames interpolated between each two (channels linearly,
    angles unwrapped first: a channel going from 179 to -179 degrees turns by 2, not 358)."""
    fine = np.arange((bvh.num_frames - 1) * 4 + 1) / 4.0
    names = [name for channels in bvh.channels for name in channels]
    columns = [np.degrees(np.unwrap(np.radians(column))) if name.endswith("rotation") else column
               for name, column in zip(names, bvh.motion.T)]
    motion = np.stack([np.interp(fine, np.arange(bvh.num_frames), column)
                       for column in columns], axis=1)
    return dataclasses.replace(bvh, frame_time=bvh.frame_time / 4, motion=motion)


def assert_same_motion(a, b, atol=1e-6):
    assert a.num_frames == b.num_frames
    assert np.allclose(a.link_positions, b.link_positions, atol=atol)


@pytest.mark.parametrize("name,prefix", [("cmu", ""), ("mixamo", "mixamorig:"), ("mixamo", ""),
                                         ("rigify", "DEF-")])
def test_a_renamed_rig_is_recognised_and_converts_the_same(walk, reference, name, prefix):
    bvh = renamed(walk, skeletons.MAPS_BY_NAME[name], prefix)
    chosen, _ = skeletons.choose_map(bvh.joint_names)
    assert chosen.name == name
    assert_same_motion(bvh_to_motion(bvh), reference)


def test_inches_and_cmu_units_are_found_from_the_leg_length(walk, reference):
    for unit in (2.54, 5.6444):                 # centimetres per file unit: inches, CMU's
        scaled = dataclasses.replace(renamed(walk, skeletons.MAPS_BY_NAME["cmu"]),
                                     offsets=walk.offsets / unit,
                                     end_site_offsets=walk.end_site_offsets / unit,
                                     motion=_scale_positions(walk, 1.0 / unit))
        assert_same_motion(bvh_to_motion(scaled), reference, atol=1e-5)
    assert skeletons.detect_units(85.0)[0] == "centimetres"
    assert skeletons.detect_units(0.9)[0] == "metres"
    assert skeletons.detect_units(33.0)[0] == "inches"


def test_a_z_up_rig_is_turned_upright(walk, reference):
    turn = rot.conjugate(skeletons.Z_UP_TO_Y_UP)          # Y-up -> Z-up
    bvh = renamed(walk, skeletons.MAPS_BY_NAME["mixamo"])
    translations, rotations = bvh.local_transforms()
    root = int(np.flatnonzero(bvh.parents < 0)[0])
    columns = bvh.channel_columns(root)
    motion = np.array(bvh.motion)
    moved = rot.rotate(turn, translations[:, root])
    for axis, channel in enumerate(("Xposition", "Yposition", "Zposition")):
        motion[:, columns[channel]] = moved[:, axis]
    order = "".join(c[0] for c in bvh.channels[root] if c.endswith("rotation"))
    angles = quaternions_to_euler_degrees(rot.multiply(turn, rotations[:, root]), order)
    for axis, channel in enumerate(c for c in bvh.channels[root] if c.endswith("rotation")):
        motion[:, columns[channel]] = angles[:, axis]
    z_up = dataclasses.replace(bvh, motion=motion)
    positions, _ = z_up.global_transforms()
    head = positions[0, z_up.joint_names.index("Head")] - positions[0, z_up.joint_names.index("Hips")]
    assert abs(head[2]) > abs(head[1])                       # really lying along Z
    assert_same_motion(bvh_to_motion(z_up), reference, atol=1e-5)


def test_a_120_fps_clip_is_resampled_to_30_keeping_its_duration(walk, reference):
    fast = at_120_fps(renamed(walk, skeletons.MAPS_BY_NAME["cmu"]))
    converted = bvh_to_motion(fast)
    assert converted.duration == pytest.approx(reference.duration, abs=1e-9)
    # the in-between frames reach a little lower, so the clip sits up to 0.5 mm higher
    assert_same_motion(converted, reference, atol=5e-4)


def test_positions_only_stays_close_to_the_bandai_conversion(walk, reference):
    bandai = bvh_to_motion(walk)
    gap = np.linalg.norm(bandai.link_positions - reference.link_positions, axis=-1)
    assert gap.max() < 0.05                                  # metres, every link and frame
    # the same root path; only the ground placement (by the lowest ankle) moves it a little
    assert np.allclose(bandai.root_positions, reference.root_positions, atol=0.005)


def test_a_user_map_file_converts_any_names(walk, reference, tmp_path):
    names = {role: f"bone{i}" for i, role in enumerate(skeletons.ROLES)}
    bandai = skeletons.MAPS_BY_NAME["bandai"].roles
    by_joint = {bandai[role][0]: names[role] for role in skeletons.ROLES}
    names.update(Shoulder_L=names["UpperArm_L"], Shoulder_R=names["UpperArm_R"])
    odd = dataclasses.replace(walk, joint_names=tuple(by_joint.get(n, n) for n in walk.joint_names))
    source = tmp_path / "odd.bvh"
    write_bvh(odd, source)
    with pytest.raises(InputError, match="no skeleton map fits this BVH"):
        bvh_file_to_motion(source)
    mapping = tmp_path / "map.json"
    mapping.write_text(json.dumps({"name": "odd", "units_to_metres": 0.01,
                                   "roles": {role: [name] for role, name in names.items()}}))
    out = tmp_path / "odd.json"
    assert main(["convert", str(source), "-o", str(out), "--skeleton-map", str(mapping)]) == 0
    assert_same_motion(load_motion(out), reference, atol=1e-5)


def test_bad_map_files_are_one_line_errors(tmp_path):
    cases = {"broken.json": "{", "no_roles.json": json.dumps({"name": "x"}),
             "bad_role.json": json.dumps({"roles": {"Tail": "tail"}}),
             "bad_units.json": json.dumps({"roles": {}, "units_to_metres": -1})}
    for name, text in cases.items():
        path = tmp_path / name
        path.write_text(text)
        with pytest.raises(InputError, match=name):
            skeletons.load_map(path)
    with pytest.raises(InputError, match="not found"):
        skeletons.load_map(tmp_path / "missing.json")


def test_a_map_that_misses_a_joint_names_the_role(walk):
    cmu = skeletons.MAPS_BY_NAME["cmu"]
    with pytest.raises(InputError, match=r"finds no joint for Hips \(Hips\)"):
        skeletons.resolve_map(cmu, [n for n in renamed(walk, cmu).joint_names if n != "Hips"],
                              "x.bvh")


def test_names_compare_without_namespace_prefix_or_case():
    assert skeletons.normalise_name("mixamorig:LeftUpLeg") == "leftupleg"
    assert skeletons.normalise_name("DEF-thigh.L") == "thigh.l"
    assert skeletons.detect_up_axis(np.zeros(3), np.array([0.0, 0.1, 1.6])) == "z"
    assert skeletons.detect_up_axis(np.zeros(3), np.array([0.2, 0.7, 0.1])) == "y"


def _scale_positions(bvh: Bvh, factor: float) -> np.ndarray:
    motion = np.array(bvh.motion)
    for joint in range(bvh.num_joints):
        for channel, column in bvh.channel_columns(joint).items():
            if channel.endswith("position"):
                motion[:, column] *= factor
    return motion


def test_the_conversion_quality_measure_works_for_another_rig(walk, reference):
    from eemc.conversion_quality import measure

    original = measure(walk, bvh_to_motion(walk))
    fast = at_120_fps(renamed(walk, skeletons.MAPS_BY_NAME["cmu"]))
    cmu = renamed(walk, skeletons.MAPS_BY_NAME["cmu"])
    quality = measure(cmu, bvh_to_motion(cmu))
    assert quality.failures() == [] and original.failures() == []
    assert quality.as_dict().keys() == original.as_dict().keys()
    # a resampled conversion is compared at the BVH's own 120 fps frames
    resampled = measure(fast, bvh_to_motion(fast))
    assert resampled.speed_ratio == pytest.approx(original.speed_ratio, abs=0.01)
    assert resampled.bandai_duration == pytest.approx(original.bandai_duration)


def without_leaf_joints(bvh: Bvh, names: set[str]) -> Bvh:
    """``bvh`` without some leaf joints, each replaced by an End Site of its parent at the
    joint's first-frame position (their own End Sites dropped)."""
    translations, _ = bvh.local_transforms()
    drop = [bvh.joint_names.index(name) for name in names]
    assert all(j not in bvh.parents for j in drop), "only leaf joints"
    keep = [j for j in range(bvh.num_joints) if j not in drop]
    new_index = {old: new for new, old in enumerate(keep)}
    columns = [c for j in keep for c in sorted(bvh.channel_columns(j).values())]
    sites = [(new_index[int(p)], o) for p, o in zip(bvh.end_site_parents, bvh.end_site_offsets)
             if int(p) not in drop]
    sites += [(new_index[int(bvh.parents[j])], translations[0, j]) for j in drop]
    return Bvh(joint_names=tuple(bvh.joint_names[j] for j in keep),
               parents=np.array([new_index.get(int(bvh.parents[j]), -1) for j in keep]),
               offsets=bvh.offsets[keep], channels=tuple(bvh.channels[j] for j in keep),
               end_site_parents=np.array([p for p, _ in sites]),
               end_site_offsets=np.array([o for _, o in sites]), frame_time=bvh.frame_time,
               motion=bvh.motion[:, columns])


def test_a_rig_without_toe_joints_takes_the_toes_from_the_feet_end_sites(walk, reference):
    cmu = renamed(walk, skeletons.MAPS_BY_NAME["cmu"])
    toeless = without_leaf_joints(cmu, {"LeftToeBase", "RightToeBase"})
    assert "LeftToeBase" not in toeless.joint_names
    chosen, roles = skeletons.choose_map(toeless.joint_names,
                                         end_site_owners=[toeless.joint_names[j]
                                                          for j in toeless.end_site_parents])
    assert chosen.name == "cmu" and roles["Toes_L"] == skeletons.END_SITE
    assert_same_motion(bvh_to_motion(toeless), reference, atol=1e-5)


def with_rest_turn(bvh: Bvh, joint: str, turn: np.ndarray) -> Bvh:
    """``bvh`` with ``joint``'s rest pose turned by ``turn`` (a quaternion, in its own frame)
    and its channels compensating, so every world position stays: the joint's rotation
    R becomes R turn^-1, and each child's translation t and rotation C become turn t and
    turn C (an A-pose instead of a T-pose when ``joint`` is an upper arm)."""
    translations, rotations = bvh.local_transforms()
    motion = np.array(bvh.motion)
    offsets = np.array(bvh.offsets)

    def write(j, rotation=None, translation=None):
        columns = bvh.channel_columns(j)
        if rotation is not None:
            names = [c for c in bvh.channels[j] if c.endswith("rotation")]
            angles = quaternions_to_euler_degrees(rotation, "".join(n[0] for n in names))
            for axis, name in enumerate(names):
                motion[:, columns[name]] = angles[:, axis]
        if translation is not None:
            offsets[j] = translation[0]
            for axis, name in enumerate(("Xposition", "Yposition", "Zposition")):
                if name in columns:
                    motion[:, columns[name]] = translation[:, axis]

    index = bvh.joint_names.index(joint)
    write(index, rotation=rot.multiply(rotations[:, index], rot.conjugate(turn)))
    for child in np.flatnonzero(bvh.parents == index):
        write(child, rotation=rot.multiply(turn, rotations[:, child]),
              translation=rot.rotate(turn, translations[:, child]))
    sites = np.flatnonzero(bvh.end_site_parents == index)
    ends = np.array(bvh.end_site_offsets)
    ends[sites] = rot.rotate(turn, ends[sites])
    return dataclasses.replace(bvh, motion=motion, offsets=offsets, end_site_offsets=ends)


def test_the_rest_pose_does_not_matter(walk, reference):
    down = rot.from_axis_angle(np.array([1.0, 0.0, 0.0]), np.radians(40.0))
    a_pose = with_rest_turn(with_rest_turn(renamed(walk, skeletons.MAPS_BY_NAME["cmu"]),
                                           "LeftArm", down), "RightArm", rot.conjugate(down))
    rest_before = renamed(walk, skeletons.MAPS_BY_NAME["cmu"]).offsets
    assert not np.allclose(a_pose.offsets, rest_before)         # the rest pose did change
    assert_same_motion(bvh_to_motion(a_pose), reference, atol=1e-5)


@pytest.mark.parametrize("joint,role,lender,tolerance", [
    ("Spine2", "Chest", "Spine", 1e-6),      # the chest joint is never read
    ("Neck", "Neck", "Head", 0.03),          # metres: the neck and head move a little
])
def test_a_rig_without_a_joint_lends_another_roles(walk, reference, joint, role, lender, tolerance):
    bvh = renamed(walk, skeletons.MAPS_BY_NAME["mixamo"])
    names = tuple(f"{name}x" if name == joint else name for name in bvh.joint_names)
    found = skeletons.MAPS_BY_NAME["mixamo"].resolve(names)
    assert found[role] == found[lender] == lender
    converted = bvh_to_motion(dataclasses.replace(bvh, joint_names=names),
                              skeleton_map=skeletons.MAPS_BY_NAME["mixamo"])
    gap = np.linalg.norm(converted.link_positions - reference.link_positions, axis=-1)
    assert np.all(np.isfinite(gap)) and gap.max() < tolerance
