"""Edits written back onto the source's own rig (``export --like SOURCE.bvh``)."""
import dataclasses

import numpy as np
import pytest

from eemc import humanoid as hum
from eemc import rotations as rot
from eemc import skeletons
from eemc.bvh import read_bvh
from eemc.cli import main
from eemc.errors import InputError
from eemc.motion import save_motion
from eemc.retarget import bandai_pose, bvh_to_motion
from eemc.rig_export import export_like
from eemc.synthesis.pace import retime
from tests.test_skeletons import WALK, _scale_positions, at_120_fps, renamed


@pytest.fixture(scope="module")
def walk():
    return read_bvh(WALK)


@pytest.fixture(scope="module")
def cmu_rig(walk):
    """The walk on a CMU-named rig in CMU units at 120 fps (read from joint positions only)."""
    unit = 5.6444                                          # centimetres per CMU unit
    bvh = renamed(walk, skeletons.MAPS_BY_NAME["cmu"])
    bvh = dataclasses.replace(bvh, offsets=walk.offsets / unit,
                              end_site_offsets=walk.end_site_offsets / unit,
                              motion=_scale_positions(bvh, 1.0 / unit))
    return at_120_fps(bvh)


def _bent_left_arm(motion):
    """The left elbow bent 0.3 rad more and the left shoulder turned 0.4 rad about its X."""
    hinges = np.array(motion.hinge_angles)
    hinges[:, hum.HINGE_INDEX["left_elbow"]] += 0.3
    quats = np.array(motion.joint_quaternions)
    shoulder = hum.SPHERICAL_INDEX["left_shoulder"]
    quats[:, shoulder] = rot.multiply(quats[:, shoulder], rot.from_axis_angle(rot.FORWARD, 0.4))
    return motion.replace(joint_quaternions=quats, hinge_angles=hinges)


def _turn(u, v):
    """Degrees between direction arrays u, v (..., 3)."""
    u = u / np.linalg.norm(u, axis=-1, keepdims=True)
    v = v / np.linalg.norm(v, axis=-1, keepdims=True)
    return np.degrees(np.arccos(np.clip(np.sum(u * v, -1), -1.0, 1.0)))


def test_an_unedited_conversion_exports_as_the_source_itself(walk):
    result = export_like(bvh_to_motion(walk), walk)
    assert result.tempo == pytest.approx(1.0) and result.fixed_joints == ()
    assert result.bvh.joint_names == walk.joint_names and result.bvh.channels == walk.channels
    before, _ = walk.global_transforms()
    after, _ = result.bvh.global_transforms()
    assert np.abs(after - before).max() < 1e-6             # centimetres


def test_an_edit_comes_back_when_the_export_is_converted_again(walk):
    edited = _bent_left_arm(bvh_to_motion(walk))
    back = bvh_to_motion(export_like(edited, walk).bvh)
    elbow = hum.HINGE_INDEX["left_elbow"]
    assert np.abs(back.hinge_angles[:, elbow] - edited.hinge_angles[:, elbow]).max() < np.radians(0.5)
    _, wanted = edited.link_frames
    _, got = back.link_frames
    error = 2 * np.degrees(np.arccos(np.clip(np.abs(np.sum(wanted * got, -1)), 0.0, 1.0)))
    assert error.max() < 1.0


def test_another_rig_turns_its_bones_as_the_humanoid_turned(cmu_rig):
    """A CMU rig in CMU units at 120 fps: the exported forearm and upper arm turn away from the
    source's by what the humanoid's turned away from its baseline, the legs not at all; the
    file keeps the source's units (same hip height) and gets the edit's 30 fps."""
    baseline = bvh_to_motion(cmu_rig)
    edited = retime(_bent_left_arm(baseline), 0.8)
    result = export_like(edited, cmu_rig)
    assert result.tempo == pytest.approx(0.8) and result.bvh.num_frames == edited.num_frames
    assert result.bvh.frame_time == pytest.approx(edited.frame_durations[0])
    times = edited.frame_times * result.tempo
    source = bandai_pose(at_times(cmu_rig, times))
    exported = bandai_pose(result.bvh)
    assert exported.units_to_metres == source.units_to_metres == skeletons.UNIT_CANDIDATES["CMU units"]
    base = baseline.sample(times)
    positions = lambda m, a, b: m.link_positions[:, hum.LINK_INDEX[b]] - m.link_positions[:, hum.LINK_INDEX[a]]
    for upper, lower, a, b in (("UpperArm_L", "LowerArm_L", "left_shoulder", "left_elbow"),
                               ("LowerArm_L", "Hand_L", "left_elbow", "left_wrist")):
        rig = _turn(source.position(lower) - source.position(upper),
                    exported.position(lower) - exported.position(upper))
        humanoid = _turn(positions(base, a, b), positions(edited, a, b))
        assert humanoid.min() > 10.0 and np.abs(rig - humanoid).max() < 1.5
    for upper, lower in (("UpperLeg_L", "LowerLeg_L"), ("LowerLeg_R", "Foot_R"), ("UpperArm_R", "LowerArm_R")):
        still = _turn(source.position(lower) - source.position(upper),
                      exported.position(lower) - exported.position(upper))
        assert still.max() < 0.5


def at_times(bvh, times):
    """``bvh`` sampled at ``times`` seconds (its channels' rotations slerped), as a BVH."""
    from eemc.rig_export import _channels, sample_channels

    translations, rotations = sample_channels(bvh, times)
    motion, _ = _channels(bvh, translations, rotations)
    return dataclasses.replace(bvh, motion=motion, frame_time=float(times[1] - times[0]))


def test_export_like_from_the_command_line(walk, tmp_path):
    edited = tmp_path / "edited.json"
    save_motion(_bent_left_arm(bvh_to_motion(walk)), edited)
    out = tmp_path / "out.bvh"
    assert main(["export", str(edited), "-o", str(out), "--like", str(WALK)]) == 0
    assert read_bvh(out).joint_names == walk.joint_names
    assert main(["export", str(edited), "-o", str(tmp_path / "x.bvh"), "--like", str(WALK),
                 "--units", "cm"]) == 2
    assert main(["export", str(edited), "-o", str(tmp_path / "y.bvh"), "--skeleton-map",
                 str(tmp_path / "map.json")]) == 2
    assert not (tmp_path / "x.bvh").exists() and not (tmp_path / "y.bvh").exists()


def test_a_motion_that_is_not_an_edit_of_the_source_is_refused(walk):
    short = bvh_to_motion(walk).slice(0, 10)
    with pytest.raises(InputError, match="not an edit of this source"):
        export_like(short, walk, "walk.bvh")


def test_synthesize_writes_a_bvh_input_back_on_its_own_rig(walk, tmp_path):
    out, humanoid = tmp_path / "sad.bvh", tmp_path / "sad_humanoid.bvh"
    assert main(["synthesize", str(WALK), "--emotion", "sad", "-o", str(out)]) == 0
    written = read_bvh(out)
    assert written.joint_names == walk.joint_names and written.channels == walk.channels
    assert written.num_frames > walk.num_frames          # Sad walks slower: a longer clip
    assert main(["synthesize", str(WALK), "--emotion", "sad", "-o", str(humanoid),
                 "--humanoid-skeleton"]) == 0
    assert set(read_bvh(humanoid).joint_names) == set(hum.LINK_NAMES)
