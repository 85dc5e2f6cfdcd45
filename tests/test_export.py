"""humanoid3d Motion -> BVH export: joint positions survive the round trip, files Blender can read."""
from pathlib import Path

import numpy as np
import pytest

from eemc import humanoid as hum
from eemc.bvh import read_bvh, write_bvh
from eemc.errors import InputError
from eemc.export import export_motion_bvh, humanoid_bvh_to_motion, is_humanoid_bvh, motion_to_bvh
from eemc.loading import load_any_motion
from eemc.motion import load_motion

CONVERTED = Path(__file__).parent / "fixtures" / "bandai" / "converted"
MILLIMETRE = 1e-3


@pytest.fixture(params=["bandai_walk", "deepmimic_walk"])
def motion(request, deepmimic_walk):
    if request.param == "deepmimic_walk":
        return deepmimic_walk
    return load_motion(CONVERTED / "dataset-1_walk_normal_001.json")


def bvh_link_positions(path: Path, units_per_metre: float) -> np.ndarray:
    """(F, 15, 3) metres: FK of the exported file by our BVH reader, in humanoid.LINK_NAMES order."""
    bvh = read_bvh(path)
    positions, _ = bvh.global_transforms()
    return positions[:, [bvh.joint_index(n) for n in hum.LINK_NAMES]] / units_per_metre


@pytest.mark.parametrize("units, per_metre", [("m", 1.0), ("cm", 100.0)])
def test_export_reproduces_joint_positions_to_a_millimetre(motion, tmp_path, units, per_metre):
    out = tmp_path / "motion.bvh"
    export_motion_bvh(motion, out, units=units)
    positions = bvh_link_positions(out, per_metre)
    assert positions.shape == motion.link_positions.shape
    assert np.abs(positions - motion.link_positions).max() < MILLIMETRE


def test_exported_file_reads_back_as_the_same_motion(motion, tmp_path):
    out = tmp_path / "motion.bvh"
    export_motion_bvh(motion, out)
    again = load_any_motion(out)  # .bvh with the humanoid3d skeleton: read directly
    assert again.num_frames == motion.num_frames
    assert np.abs(again.link_positions - motion.link_positions).max() < MILLIMETRE
    assert np.allclose(again.hinge_angles, motion.hinge_angles, atol=1e-6)
    assert again.duration == pytest.approx(motion.duration, rel=1e-6)


def test_exported_file_has_the_shape_blender_expects(tmp_path):
    """Frame count line = frame rows; one value per channel; rest pose stands on its feet."""
    motion = load_motion(CONVERTED / "dataset-1_walk_normal_001.json")
    out = tmp_path / "walk.bvh"
    export_motion_bvh(motion, out)
    lines = out.read_text().splitlines()
    assert lines[0] == "HIERARCHY" and lines[1] == "ROOT root"
    start = lines.index("MOTION")
    assert lines[start + 1] == f"Frames: {motion.num_frames}"
    assert lines[start + 2].startswith("Frame Time: 0.0333")
    rows = lines[start + 3:]
    assert len(rows) == motion.num_frames
    assert {len(r.split()) for r in rows} == {6 + 3 * (hum.NUM_LINKS - 1)}
    bvh = read_bvh(out)
    assert is_humanoid_bvh(bvh)
    assert np.allclose(bvh.offsets[0], 0.0)
    assert len(bvh.end_site_parents) == 5  # head, two toes, two hands
    # Rest pose: head End Site above the root, toe End Sites below it and in front (+X).
    ends = dict(zip([bvh.joint_names[j] for j in bvh.end_site_parents], bvh.end_site_offsets))
    assert ends["neck"][1] > 0 and ends["right_ankle"][0] > 0 and ends["right_ankle"][1] < 0


def test_uneven_frame_durations_are_resampled(deepmimic_walk):
    durations = np.array(deepmimic_walk.frame_durations)
    durations[:-1] = np.where(np.arange(durations.shape[0] - 1) % 2 == 0, 0.02, 0.04)
    uneven = deepmimic_walk.replace(frame_durations=durations)
    bvh = motion_to_bvh(uneven)
    assert bvh.frame_time == pytest.approx(1.0 / uneven.fps)
    assert bvh.num_frames == int(np.floor(uneven.duration * uneven.fps + 1e-9)) + 1


def test_a_humanoid_bvh_with_other_proportions_is_refused(deepmimic_walk, tmp_path):
    bvh = motion_to_bvh(deepmimic_walk)
    offsets = np.array(bvh.offsets)
    offsets[hum.LINK_INDEX["right_knee"]] *= 1.5
    stretched = tmp_path / "stretched.bvh"
    write_bvh(type(bvh)(**{**bvh.__dict__, "offsets": offsets}), stretched)
    with pytest.raises(InputError, match="offsets differ from humanoid3d"):
        humanoid_bvh_to_motion(read_bvh(stretched), stretched)


def test_units_must_be_known(deepmimic_walk):
    with pytest.raises(ValueError, match="units"):
        motion_to_bvh(deepmimic_walk, units="inch")
