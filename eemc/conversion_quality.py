"""How faithfully a converted humanoid3d motion follows its Bandai clip (thesis §5.7.1).

Figures, per clip (all measured on the whole clip, every frame):

- **bone direction error**, degrees: the mean angle between corresponding
  bones of the actor and the character, each bone expressed in its own
  skeleton's heading frame (so a heading offset counts, a world offset does not):
  upper arm, lower arm, thigh, shin (mean of both sides), spine (hip centre to
  neck joint) and neck (neck joint to the head's centre).
- **speed ratio**: humanoid root speed / (Bandai Hips speed x leg-length ratio);
  1 means speeds scale exactly with the body.
- **minimum ankle height**, metres: the lowest either ankle joint gets.
- **lowest sole point**, metres (information only): the lowest corner of either
  foot box; slightly negative where the rigid humanoid foot tips into the floor
  at heel strike or toe-off, when the actor's foot is bent at the toes.
- **durations**, seconds, of the clip and of the motion.
- **hand / ankle offset**, metres (information only): mean distance between the
  character's wrist (ankle) and the actor's Hand (Foot) joint scaled by the
  leg-length ratio, both relative to the hip centre in their heading frames.
  Bones point the same way, so this is what the different proportions do
  (humanoid3d's shoulders are wider and its arms longer than the actor's).

Acceptance (issue 2): every bone error <= 10 degrees, speed ratio within 10 %,
minimum ankle height in [0, 0.12] m, the same duration.
"""
from __future__ import annotations

import os
from dataclasses import asdict, dataclass

import numpy as np

from eemc import humanoid as hum
from eemc import rotations as rot
from eemc.bvh import Bvh
from eemc.errors import InputError
from eemc.motion import Motion
from eemc.retarget import BandaiPose, RetargetConfig, bandai_pose, leg_length_ratio, unit

MAX_BONE_ERROR_DEGREES = 10.0
MAX_SPEED_RATIO_ERROR = 0.10
ANKLE_HEIGHT_RANGE = (0.0, 0.12)
DURATION_TOLERANCE = 1e-6

LIMB_BONES = {
    # figure name: (Bandai from, Bandai to, humanoid from, humanoid to); {b}/{h} = side
    "upper_arm": ("UpperArm_{b}", "LowerArm_{b}", "{h}_shoulder", "{h}_elbow"),
    "lower_arm": ("LowerArm_{b}", "Hand_{b}", "{h}_elbow", "{h}_wrist"),
    "thigh": ("UpperLeg_{b}", "LowerLeg_{b}", "{h}_hip", "{h}_knee"),
    "shin": ("LowerLeg_{b}", "Foot_{b}", "{h}_knee", "{h}_ankle"),
}
BONE_NAMES = tuple(LIMB_BONES) + ("spine", "neck")


@dataclass(frozen=True)
class ConversionQuality:
    """Quality figures of one converted clip (see the module docstring)."""

    bone_error_degrees: dict[str, float]
    speed_ratio: float
    bandai_speed: float
    humanoid_speed: float
    min_ankle_height: float
    lowest_sole_point: float
    hand_offset: float
    ankle_offset: float
    bandai_duration: float
    humanoid_duration: float

    def failures(self) -> list[str]:
        """The acceptance criteria this clip misses, as short sentences (empty if none)."""
        out = [f"{bone} error {error:.1f} deg > {MAX_BONE_ERROR_DEGREES:g}"
               for bone, error in self.bone_error_degrees.items() if error > MAX_BONE_ERROR_DEGREES]
        if abs(self.speed_ratio - 1.0) > MAX_SPEED_RATIO_ERROR:
            out.append(f"speed ratio {self.speed_ratio:.3f} outside 1 +- {MAX_SPEED_RATIO_ERROR:g}")
        low, high = ANKLE_HEIGHT_RANGE
        if not low <= self.min_ankle_height <= high:
            out.append(f"minimum ankle height {self.min_ankle_height:.3f} m outside [{low}, {high}]")
        if abs(self.bandai_duration - self.humanoid_duration) > DURATION_TOLERANCE:
            out.append(f"duration {self.humanoid_duration:.4f} s != {self.bandai_duration:.4f} s")
        return out

    def as_dict(self) -> dict:
        return asdict(self)


def _heading_frame(vectors: np.ndarray, heading: np.ndarray) -> np.ndarray:
    """Directions (F, 3) rotated by -heading (F,) about +Y (into the heading frame)."""
    return rot.rotate(rot.from_axis_angle(rot.UP, -heading), vectors)


def bandai_heading(pose: BandaiPose) -> np.ndarray:
    """(F,) heading of the actor, radians, from the hip line (forward = up x right)."""
    right = pose.position("UpperLeg_R") - pose.position("UpperLeg_L")
    forward = np.cross(rot.UP, right)
    return np.arctan2(-forward[:, 2], forward[:, 0])


def horizontal_speed(positions: np.ndarray, duration: float) -> float:
    """Mean horizontal speed, m/s, along a path of positions (F, 3) metres."""
    if duration <= 0:
        return 0.0
    steps = np.diff(positions[:, [0, 2]], axis=0)
    return float(np.sum(np.linalg.norm(steps, axis=-1)) / duration)


def _angle_degrees(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.degrees(np.arccos(np.clip(np.sum(unit(a) * unit(b), axis=-1), -1.0, 1.0)))


def lowest_sole_point(motion: Motion) -> float:
    """Height, metres, of the lowest corner of either foot box over the whole motion."""
    centre, size = hum.collision_box("right_ankle")
    signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)])
    corners = centre + 0.5 * signs * size
    positions, orientations = motion.link_frames
    lowest = np.inf
    for ankle in (hum.LINK_INDEX["right_ankle"], hum.LINK_INDEX["left_ankle"]):
        world = positions[:, ankle, None] + rot.rotate(orientations[:, ankle, None], corners)
        lowest = min(lowest, float(world[..., 1].min()))
    return lowest


def measure(bvh: Bvh, motion: Motion, config: RetargetConfig = RetargetConfig(),
            skeleton_map=None) -> ConversionQuality:
    """Quality figures of ``motion``, the conversion of clip ``bvh`` read through
    ``skeleton_map`` (None: the built-in map that fits, :mod:`eemc.skeletons`); a
    conversion resampled to another frame rate is compared at the BVH's frames."""
    pose = bandai_pose(bvh, skeleton_map=skeleton_map)
    if motion.num_frames != bvh.num_frames:
        times = np.arange(bvh.num_frames) * bvh.frame_time    # same duration as the motion's
        times[-1] = min(times[-1], motion.duration)
        motion = motion.sample(times)
    positions, orientations = motion.link_frames
    link = hum.LINK_INDEX
    bandai_h, humanoid_h = bandai_heading(pose), motion.headings

    def error(bandai_vec: np.ndarray, humanoid_vec: np.ndarray) -> float:
        return float(np.mean(_angle_degrees(_heading_frame(bandai_vec, bandai_h),
                                            _heading_frame(humanoid_vec, humanoid_h))))

    errors = {}
    for bone, (b_from, b_to, h_from, h_to) in LIMB_BONES.items():
        errors[bone] = float(np.mean([
            error(pose.position(b_to.format(b=b)) - pose.position(b_from.format(b=b)),
                  positions[:, link[h_to.format(h=h)]] - positions[:, link[h_from.format(h=h)]])
            for b, h in (("L", "left"), ("R", "right"))]))
    errors["spine"] = error(pose.position("Neck") - pose.hip_centre(),
                            positions[:, link["neck"]] - positions[:, link["root"]])
    errors["neck"] = error(pose.head_centre(config) - pose.position("Neck"),
                           rot.rotate(orientations[:, link["neck"]], rot.UP))
    ratio = leg_length_ratio(pose)
    offsets = {}
    for end, bandai_joint in (("wrist", "Hand"), ("ankle", "Foot")):
        distances = []
        for side, b in (("left", "L"), ("right", "R")):
            actor = _heading_frame((pose.position(f"{bandai_joint}_{b}") - pose.hip_centre()) * ratio,
                                   bandai_h)
            character = _heading_frame(positions[:, link[f"{side}_{end}"]] - positions[:, link["root"]],
                                       humanoid_h)
            distances.append(np.linalg.norm(actor - character, axis=-1).mean())
        offsets[end] = float(np.mean(distances))
    bandai_duration = (bvh.num_frames - 1) * bvh.frame_time
    bandai_speed = horizontal_speed(pose.position("Hips"), bandai_duration)
    humanoid_speed = motion.root_speed()
    expected = bandai_speed * ratio
    ankles = [link["right_ankle"], link["left_ankle"]]
    return ConversionQuality(
        bone_error_degrees=errors,
        speed_ratio=humanoid_speed / expected if expected > 0 else float("nan"),
        bandai_speed=bandai_speed,
        humanoid_speed=humanoid_speed,
        min_ankle_height=float(positions[:, ankles, 1].min()),
        lowest_sole_point=lowest_sole_point(motion),
        hand_offset=offsets["wrist"],
        ankle_offset=offsets["ankle"],
        bandai_duration=bandai_duration,
        humanoid_duration=motion.duration,
    )


# ------------------------------------------------------------------ batches
@dataclass(frozen=True)
class ClipQuality:
    """The figures of one clip, or why it could not be converted."""

    path: str
    quality: ConversionQuality | None
    error: str | None = None


def clip_group(path: str) -> str:
    """The motion content of a Bandai file name ``dataset-N_CONTENT_STYLE_ID.bvh`` ("other" if not)."""
    parts = os.path.basename(path).split("_")
    return parts[1] if len(parts) == 4 and parts[0].startswith("dataset-") else "other"


def measure_files(paths: list[str | os.PathLike], progress: bool = True,
                  skeleton_map=None) -> list[ClipQuality]:
    """Convert and measure every BVH file (read through ``skeleton_map``, None: the built-in
    map that fits); a file that fails is kept with its reason."""
    from tqdm import tqdm

    from eemc.bvh import read_bvh
    from eemc.retarget import bvh_to_motion

    results = []
    for path in tqdm([str(p) for p in paths], unit="clip", desc="measure", disable=not progress):
        try:
            bvh = read_bvh(path)
            motion = bvh_to_motion(bvh, path, skeleton_map=skeleton_map)
            results.append(ClipQuality(path, measure(bvh, motion, skeleton_map=skeleton_map)))
        except InputError as exc:
            results.append(ClipQuality(path, None, str(exc)))
    return results


def summarise(results: list[ClipQuality]) -> list[dict]:
    """One row per clip group and one for all clips: means, worst values, failures."""
    groups: dict[str, list[ClipQuality]] = {}
    for result in results:
        groups.setdefault(clip_group(result.path), []).append(result)
    if len(groups) > 1:
        groups["all"] = list(results)
    rows = []
    for group, members in groups.items():
        measured = [m.quality for m in members if m.quality is not None]
        row: dict = {"group": group, "clips": len(members),
                     "not_converted": len(members) - len(measured),
                     "failing_criteria": sum(bool(q.failures()) for q in measured)}
        if measured:
            for bone in BONE_NAMES:
                errors = [q.bone_error_degrees[bone] for q in measured]
                row[f"{bone}_mean_deg"] = float(np.mean(errors))
                row[f"{bone}_max_deg"] = float(np.max(errors))
            for name in ("speed_ratio", "min_ankle_height", "lowest_sole_point", "hand_offset",
                         "ankle_offset"):
                values = [getattr(q, name) for q in measured]
                row[f"{name}_min"], row[f"{name}_max"] = float(np.min(values)), float(np.max(values))
            row["max_duration_difference_s"] = float(max(
                abs(q.bandai_duration - q.humanoid_duration) for q in measured))
            row["mean_humanoid_speed"] = float(np.mean([q.humanoid_speed for q in measured]))
        rows.append(row)
    return rows


def markdown_table(rows: list[dict]) -> str:
    """The summary rows as a Markdown table.

    Bone errors: mean over clips / worst clip, degrees; speed ratio and minimum
    ankle height: range over clips; lowest sole: lowest of all clips; hand /
    ankle offsets: worst clip; speed: mean humanoid root speed.
    """
    header = (["group", "clips"] + [f"{b} (deg)" for b in BONE_NAMES]
              + ["speed ratio", "min ankle (m)", "lowest sole (m)", "hand / ankle offset (m)",
                 "speed (m/s)", "failing"])
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for row in rows:
        if "speed_ratio_min" not in row:
            lines.append(f"| {row['group']} | {row['clips']} |" + " - |" * (len(header) - 3)
                         + f" {row['not_converted']} not converted |")
            continue
        cells = [row["group"], str(row["clips"])]
        cells += [f"{row[f'{b}_mean_deg']:.2f} / {row[f'{b}_max_deg']:.2f}" for b in BONE_NAMES]
        cells += [f"{row['speed_ratio_min']:.3f} - {row['speed_ratio_max']:.3f}",
                  f"{row['min_ankle_height_min']:.3f} - {row['min_ankle_height_max']:.3f}",
                  f"{row['lowest_sole_point_min']:.3f}",
                  f"{row['hand_offset_max']:.3f} / {row['ankle_offset_max']:.3f}",
                  f"{row['mean_humanoid_speed']:.2f}",
                  f"{row['failing_criteria'] + row['not_converted']}"]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"
