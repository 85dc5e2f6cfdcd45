"""The style method's edit of a baseline (:mod:`eemc.synthesis.style` holds the learned
layers): each frame's layer offsets at its gait phase, the feet the styled legs ask
for, and the layer's tempo and stride within :class:`~eemc.synthesis.config.StyleConfig`.

Glossary: F frames; heading frame as in :mod:`eemc.rotations`.
"""
from __future__ import annotations

import numpy as np

from eemc import rotations as rot
from eemc.motion import Motion
from eemc.synthesis import feet as feet_ik
from eemc.synthesis import limb_clearance
from eemc.synthesis import pace as pace_rules
from eemc.synthesis import style as style_layers
from eemc.synthesis.baseline import Baseline, finish_feet
from eemc.synthesis.config import SynthesisConfig
from eemc.synthesis.pace import PaceFactors
from eemc.synthesis.pose_offsets import PoseArrays
from eemc.synthesis.rule_pose import multiply, rotate


def style_pace(layer: "style_layers.StyleLayer", config: SynthesisConfig,
               steps: bool) -> PaceFactors:
    """A style layer's tempo and stride within ``config.style``'s bounds; (1, 1) for a
    motion without steps or with the pace rules off."""
    if not (steps and config.pace.enabled):
        return PaceFactors()
    bounds = config.style
    return PaceFactors(float(np.clip(layer.tempo, *bounds.tempo_bounds)),
                       float(np.clip(layer.stride, *bounds.stride_bounds)))


def style_pace_note(baseline: Baseline, config: SynthesisConfig) -> str | None:
    """Why the style method kept the baseline's tempo and stride (:func:`style_pace`), or None."""
    if baseline.phase is None:
        return "no foot lifts and lands in this motion: style without phase, tempo and stride kept"
    return None if config.pace.enabled else baseline.pace_note


def style_pose(pose: PoseArrays, layer: "style_layers.StyleLayer",
               phase: np.ndarray | None, ease=None, clear: bool = True,
               allowed: np.ndarray | None = None) -> PoseArrays:
    """``pose`` (F frames) with a style layer's offsets at each frame's gait ``phase`` (F,)
    (None: the phase-independent part): the root's tilt, the joints and the hinges rotated,
    the root raised by the layer's height; the hinges kept in their range and, with
    ``clear``, the limbs out of the body (:mod:`~eemc.synthesis.limb_clearance`: the legs'
    offsets scaled back, the arms turned out or scaled back).  ``ease`` eases each give-way
    in time (a :class:`~eemc.synthesis.limb_clearance.ClipEasing` or ``StreamEasing``);
    without it they are used as found.  ``allowed``: what each pair of the collision
    shapes may overlap, (F, P) or (1, P) (default: as much as in ``pose``, plus 5 mm)."""
    rotations, hinges = layer.offsets(phase, pose.root_positions.shape[0])
    current = np.concatenate([pose.root_rotations[:, None], pose.joint_quaternions], axis=1)
    roots = np.array(pose.root_positions)
    roots[:, 1] += layer.height

    def compose(rotations: np.ndarray, hinges: np.ndarray, frames=None) -> PoseArrays:
        # The root's tilt offset is right-multiplied onto the tilt (the root rotation without
        # its heading H): H (H^-1 R) E = R E, so it is right-multiplied onto the root
        # rotation, in one product with the joints'.
        take = slice(None) if frames is None else frames
        turned = rot.normalize(multiply(current[take], rot.from_exp_map(rotations)))
        angles = (limb_clearance.bounded_hinges(pose.hinge_angles[take], hinges) if clear
                  else pose.hinge_angles[take] + hinges)
        return PoseArrays(roots[take], turned[:, 0], turned[:, 1:], angles)

    if not clear:
        return compose(rotations, hinges)
    return limb_clearance.clear_limbs(pose, rotations, hinges, compose, ease, allowed)


def apply_style(baseline: Baseline, layer: "style_layers.StyleLayer", pace: PaceFactors,
                config: SynthesisConfig) -> Motion:
    """The baseline with a style layer (already scaled by intensity) added at each frame's
    gait phase (:func:`style_pose`); then the stride (the feet put back on the baseline's
    footprints, stretched along the route), the tempo (:func:`pace.retime`) and, on the
    frames that come out, the arms once more out of the body (the feet moved the thighs,
    the resampling moved between frames; :func:`limb_clearance.clear_arms`)."""
    motion = baseline.motion
    frames = int(round(config.style.arm_ease_seconds / float(np.median(motion.frame_durations))))
    ease = limb_clearance.ClipEasing(frames, motion.loop)
    clear = config.style.keep_limbs_clear
    recorded = PoseArrays.of(motion)
    allowed = limb_clearance.allowance(recorded) if clear else None
    styled = style_pose(recorded, layer, baseline.phase, ease, clear, allowed)
    offsets = style_foot_offsets(baseline, styled, config)
    finished = finish_feet(baseline, styled, offsets, config, pace.stride)
    if clear:
        finished = keep_legs_apart(baseline, styled, offsets, finished, config, pace.stride, ease,
                                   allowed)
    edited = pace_rules.retime(finished.to_motion(motion), pace.tempo)
    if not clear:
        return edited
    reference = pace_rules.retime(motion, pace.tempo)       # the baseline at the same phases
    pose = PoseArrays.of(edited)
    cleared = limb_clearance.clear_arms(PoseArrays.of(reference), pose, ease=ease)
    return edited if cleared is pose else cleared.to_motion(edited)


def keep_legs_apart(baseline: Baseline, styled: PoseArrays, offsets: np.ndarray,
                    finished: PoseArrays, config: SynthesisConfig, stride: float,
                    ease=None, allowed: np.ndarray | None = None) -> PoseArrays:
    """``finished`` (the styled pose with its feet put on their footprints moved by
    ``offsets`` (F, 2, 3), :func:`finish_feet`), or, where that puts one leg into the other
    beyond the baseline's own overlap (:func:`limb_clearance.leg_excess`), the feet put back
    with their sideways offsets scaled by one fraction for the whole clip
    (:func:`limb_clearance.feet_fraction`, from how much the offsets narrowed the stance at
    those frames; kept only if the legs then go less deep).  One fraction keeps every
    planted foot planted (the offsets are held per stance, and scaling them all alike holds
    them still); the lift of a swinging foot is kept.  Then a knee still in the other leg
    turns out about the hip-ankle axis, the foot kept (:func:`limb_clearance.swivel_knees`,
    eased by ``ease``).  ``allowed``: the baseline's :func:`limb_clearance.allowance`, if
    already computed."""
    if allowed is None:
        allowed = limb_clearance.allowance(PoseArrays.of(baseline.motion))
    look = limb_clearance.look_at(finished)
    excess = limb_clearance.leg_excess(finished, allowed, look)
    if not (excess > 0.0).any():
        return finished
    apart = _feet_apart(baseline, styled, offsets, finished, config, stride, allowed, excess)
    return limb_clearance.swivel_knees(apart, allowed, baseline.headings, ease,
                                       look if apart is finished else None)


def _feet_apart(baseline: Baseline, styled: PoseArrays, offsets: np.ndarray, finished: PoseArrays,
                config: SynthesisConfig, stride: float, allowed: np.ndarray,
                excess: np.ndarray) -> PoseArrays:
    """:func:`keep_legs_apart`'s first step: the feet's sideways offsets scaled back."""
    right = limb_clearance.heading_right(baseline.headings)
    left_foot, right_foot = (list(feet_ik.SIDES).index(side) for side in ("left", "right"))
    narrowing = -((offsets[:, right_foot] - offsets[:, left_foot]) * right).sum(axis=-1)
    fraction = limb_clearance.feet_fraction(excess, narrowing)
    if fraction >= 1.0:
        return finished
    scaled = np.array(offsets)
    scaled[..., [0, 2]] *= fraction
    apart = finish_feet(baseline, styled, scaled, config, stride)
    again = limb_clearance.leg_excess(apart, allowed)
    return apart if again.max() < excess.max() else finished


def style_foot_offsets(baseline: Baseline, styled: PoseArrays, config: SynthesisConfig
                       ) -> np.ndarray:
    """(F, 2, 3) world offsets of the feet that the styled legs ask for: where the styled
    pose puts each ankle, relative to the baseline's, sideways (a wider or narrower
    stance) and, while the foot is well off the ground, up or down (a higher or a
    shuffling swing); not forwards (the stride rule owns that).  Planted feet hold their
    sideways offset (:func:`feet.held_per_stance`), so nothing slides."""
    motion = baseline.motion
    ankles = feet_ik.foot_frames(styled.to_motion(motion))[0]
    local = rot.to_heading_frame(ankles, motion.root_positions, baseline.headings)
    base = rot.to_heading_frame(baseline.foot_positions, motion.root_positions, baseline.headings)
    change = local - base
    change[..., 0] = 0.0                                   # forward: the stride rule's
    # Upwards only while the foot is well off the ground: the offset fades to zero as the
    # baseline's sole comes down to twice the contact height, so the foot lands where it
    # did (no dragging, no landing under the floor) and never comes lower than that.
    soles, contact = baseline.sole_heights, config.ik.foot_contact_height
    fade = np.clip((soles - 2.0 * contact) / max(contact, 1e-6), 0.0, 1.0)
    lift = np.maximum(change[..., 1], 2.0 * contact - soles) * fade
    change[..., 1] = 0.0
    limit = config.style.max_foot_offset
    change[..., 2] = np.clip(change[..., 2], -limit, limit)
    turn = rot.from_axis_angle(rot.UP, baseline.headings)[:, None]
    # held wherever the foot is near the ground, not just planted: a foot about to land or
    # just lifted moves no more than the baseline's does
    sideways = feet_ik.held_per_stance(rotate(turn, change), soles <= 2.0 * contact)
    return sideways + lift[..., None] * rot.UP
