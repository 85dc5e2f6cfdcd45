"""BVH parsing and writing: hand-computed joint positions, round trips, every malformed-file error."""
from pathlib import Path

import numpy as np
import pytest

from eemc import rotations as rot
from eemc.bvh import Bvh, bvh_to_text, parse_bvh, quaternions_to_euler_degrees, read_bvh, write_bvh
from eemc.errors import InputError

FIXTURES = Path(__file__).parent / "fixtures"
TINY = FIXTURES / "tiny.bvh"
BANDAI_WALK = FIXTURES / "bandai" / "dataset-1_walk_normal_001.bvh"


def tiny_text() -> str:
    return TINY.read_text()


# ------------------------------------------------------------ hand-made file
def test_tiny_structure():
    bvh = read_bvh(TINY)
    assert bvh.joint_names == ("Hips", "Chest", "Leg")
    assert list(bvh.parents) == [-1, 0, 0]
    assert bvh.channels[1] == ("Zrotation", "Xrotation", "Yrotation")
    assert bvh.num_frames == 3 and bvh.motion.shape == (3, 15)
    assert bvh.frame_time == 0.5
    assert list(bvh.end_site_parents) == [1, 2]
    assert np.allclose(bvh.end_site_offsets, [[0, 5, 0], [0, -8, 0]])


def test_tiny_joint_positions_match_hand_calculation():
    """Frame 0 rest; frame 1 root moved to (1,2,3) and turned 90 deg about Z; frame 2
    root turned Z90 then X90 (R = Rz @ Rx), chest Z90, the leg's position channels
    (3,0,0) replacing its (2,0,0) OFFSET."""
    positions, _ = read_bvh(TINY).global_transforms()
    expected = np.array([
        [[0, 0, 0], [0, 10, 0], [2, 0, 0]],
        [[1, 2, 3], [-9, 2, 3], [1, 4, 3]],
        [[0, 0, 0], [0, 0, 10], [0, 3, 0]],
    ], dtype=float)
    assert np.allclose(positions, expected, atol=1e-9)


def test_tiny_end_sites_match_hand_calculation():
    ends = read_bvh(TINY).end_site_positions()
    expected = np.array([
        [[0, 15, 0], [2, -8, 0]],
        [[-14, 2, 3], [9, 4, 3]],
        [[0, -5, 10], [0, 3, -8]],
    ], dtype=float)
    assert np.allclose(ends, expected, atol=1e-9)


def test_write_then_read_is_identical(tmp_path):
    bvh = read_bvh(TINY)
    out = tmp_path / "again.bvh"
    write_bvh(bvh, out)
    again = read_bvh(out)
    assert again.joint_names == bvh.joint_names and again.channels == bvh.channels
    assert np.array_equal(again.parents, bvh.parents)
    assert np.allclose(again.offsets, bvh.offsets) and np.allclose(again.motion, bvh.motion)
    assert np.allclose(again.end_site_offsets, bvh.end_site_offsets)
    assert again.frame_time == pytest.approx(bvh.frame_time)


def test_writer_orders_motion_columns_depth_first():
    """Joints listed out of depth-first order still get their own columns in the file."""
    bvh = Bvh(joint_names=("root", "b", "a", "b_child"), parents=np.array([-1, 0, 0, 1]),
              offsets=np.eye(4, 3), channels=(("Xposition", "Yposition", "Zposition"),
                                               ("Zrotation",), ("Zrotation",), ("Zrotation",)),
              end_site_parents=np.array([2, 3]), end_site_offsets=np.ones((2, 3)),
              frame_time=0.1, motion=np.array([[1.0, 2.0, 3.0, 10.0, 20.0, 30.0]]))
    again = parse_bvh(bvh_to_text(bvh))
    assert again.joint_names == ("root", "b", "b_child", "a")
    values = {name: again.motion[0, list(again.channel_columns(i).values())]
              for i, name in enumerate(again.joint_names)}
    assert values["b"][0] == 10.0 and values["a"][0] == 20.0 and values["b_child"][0] == 30.0


def test_euler_conversion_inverts_channel_composition():
    rng = np.random.default_rng(0)
    q = rot.normalize(rng.normal(size=(50, 4)))
    angles = quaternions_to_euler_degrees(q, "ZXY")
    bvh = Bvh(joint_names=("j",), parents=np.array([-1]), offsets=np.zeros((1, 3)),
              channels=(("Zrotation", "Xrotation", "Yrotation"),), end_site_parents=np.array([0]),
              end_site_offsets=np.ones((1, 3)), frame_time=1.0, motion=angles)
    _, rotations = bvh.local_transforms()
    assert np.allclose(rot.angle_between(rotations[:, 0], q), 0.0, atol=1e-6)


# ------------------------------------------------------------ a real Bandai clip
def test_bandai_fixture_parses():
    bvh = read_bvh(BANDAI_WALK)
    assert bvh.num_joints == 22 and bvh.motion.shape == (75, 132)
    assert bvh.frame_time == pytest.approx(1 / 30, rel=1e-4)
    assert bvh.joint_names[:3] == ("joint_Root", "Hips", "Spine")


def test_bandai_position_channels_replace_the_offset():
    """Hips' OFFSET is (0, 93.92, -3); its first frame's position channels are the position."""
    bvh = read_bvh(BANDAI_WALK)
    positions, _ = bvh.global_transforms()
    assert np.allclose(positions[0, bvh.joint_index("Hips")], [-1.71443, 90.2704, -407.123])
    # Spine's position channels repeat its OFFSET, so the bone keeps its length.
    spine = np.linalg.norm(positions[:, 2] - positions[:, 1], axis=-1)
    assert np.allclose(spine, np.linalg.norm(bvh.offsets[2]), atol=1e-4)


# ------------------------------------------------------------ malformed files
def _cut_mid_frame(text: str) -> str:
    return text[: text.rindex("0 0 0 90") + 4]


MALFORMED = {
    "empty": (lambda t: "", "not a BVH file"),
    "no_hierarchy": (lambda t: t.replace("HIERARCHY", "HIERARCHIES"), "not a BVH file"),
    "hierarchy_cut": (lambda t: t[: t.index("JOINT Leg")], "truncated BVH"),
    "no_motion": (lambda t: t[: t.index("MOTION")], "no MOTION section"),
    "bad_offset": (lambda t: t.replace("OFFSET 0 10 0", "OFFSET 0 ten 0"), "line 8"),
    "short_offset": (lambda t: t.replace("OFFSET 0 10 0", "OFFSET 0 10"), "OFFSET needs 3 numbers"),
    "channel_count": (lambda t: t.replace("CHANNELS 3", "CHANNELS 4"), "declares 4 channels"),
    "unknown_channel": (lambda t: t.replace("Zrotation Xrotation Yrotation\n\t\tEnd",
                                            "Zrotation Xrotation Wrotation\n\t\tEnd"), "unknown"),
    "missing_brace": (lambda t: t.replace("\t\tEnd Site\n\t\t{", "\t\tEnd Site\n\t\t(", 1),
                      "malformed End Site"),
    "no_frames_line": (lambda t: t.replace("Frames: 3", "Frame count 3"), "expected 'Frames: N'"),
    "zero_frames": (lambda t: t[: t.index("Frames: 3")] + "Frames: 0\nFrame Time: 0.5\n",
                    "declares no frames"),
    "bad_frame_time": (lambda t: t.replace("Frame Time: 0.5", "Frame Time: -1"), "positive"),
    "truncated_frames": (lambda t: t[: t.index("1 2 3 90")], "declares 3 frames but only 1 follow"),
    "cut_mid_frame": (_cut_mid_frame, "truncated BVH: the last frame (line 30) has 2 of 15"),
    "short_row": (lambda t: t.replace("1 2 3 90 0 0 0 0 0 2 0 0 0 0 0", "1 2 3 90"),
                  "line 29: a frame has 4 values, expected 15"),
    "extra_frame": (lambda t: t + "0 0 0 0 0 0 0 0 0 2 0 0 0 0 0\n", "but 4 follow"),
    "not_a_number": (lambda t: t.replace("1 2 3 90", "1 2 x 90"), "line 29: a frame has a value"),
    "nan": (lambda t: t.replace("1 2 3 90", "1 2 nan 90"), "NaN"),
}


@pytest.mark.parametrize("case", sorted(MALFORMED))
def test_malformed_bvh_gives_one_clear_line(case, tmp_path):
    corrupt, expected = MALFORMED[case]
    path = tmp_path / f"{case}.bvh"
    path.write_text(corrupt(tiny_text()))
    with pytest.raises(InputError) as info:
        read_bvh(path)
    message = str(info.value)
    assert message.startswith(str(path)) and expected in message
    assert "\n" not in message


def test_binary_and_missing_files(tmp_path):
    binary = tmp_path / "binary.bvh"
    binary.write_bytes(b"\x89PNG\r\n\x1a\n\xff\xfe")
    with pytest.raises(InputError, match="not text"):
        read_bvh(binary)
    with pytest.raises(InputError, match="file not found"):
        read_bvh(tmp_path / "missing.bvh")
