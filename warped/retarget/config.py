"""Every setting of retargeting (:mod:`warped.retarget.retarget`), and the close command's lead."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from warped.errors import ConfigError
from warped.formats.robot_demo import MAX_WIDTH_M
from warped.geometry.contact import ContactConfig
from warped.grasp.precontact import PrecontactConfig
from warped.retarget.grasp_refine import GraspConfig


@dataclass(frozen=True)
class RetargetConfig:
    """Every setting of retargeting.

    Attributes:
        contact: thresholds of the contact rule (used when the track has no contact frames).
        precontact, grasp: the two optimisations' settings.
        keyframe_step: frames of the human track between keyframes (30 Hz: 3 -> 10 per s of
            human time). The paper only asks for a sparse, even set; the spacing must still
            resolve the fastest motion people make in these tasks, a wiping stroke of about
            0.3 s (8-10 frames): at 5 frames a stroke gets one or two keys, which can fall
            on either side of a reversal, and the spline then cuts the stroke to about
            half its length; at 3 every stroke keeps >= 95% of it.
        slowdown: robot time / human time (the paper's 3x).
        fps: frame rate of the RobotDemo, Hz (robot time).
        pregrasp_margin_m: opening beyond the refined grasp width while the gripper is open.
        rest_snap_m: a manipulated object whose mesh's lowest point rests this close to
            the table (m) is moved onto it (:func:`~warped.retarget.track_prep.rest_on_table`).
        near_object_m: the tip midpoint must come this close to the object surface
            during contact (m), else HandNotNearObjectError.
        hand_smooth_frames, hand_position_smooth_frames: Gaussian sigmas (frames) of the
            temporal filter on the hand TCP's rotation and position before contact
            (:func:`~warped.retarget.track_prep.smooth_tcp`). A tracker's joint errors are correlated
            over ~0.15 s.
        object_smooth_frames: Gaussian sigma (frames) on the manipulated object's poses
            during contact. Off by default: even 1 frame (which keeps 94% of a 0.3-s
            wiping stroke) failed 3 of 3 noise-free wipe_brush demos in the twin, whose
            wiping predicate is tight.
        static_smooth_frames: Gaussian sigma (frames) on the other objects' poses.
        object_fade_frames: frames (human time) over which the manipulated object's rest
            corrections fade into its motion after t_s and before t_e
            (:func:`~warped.retarget.track_prep.denoise_objects`); a tracker's pose error
            stays correlated over about 0.3 s.
        grasp_window_frames: frames from t_s over which the hand keypoints, in the
            object's frame, are averaged for the grasp (the hand holds the object rigidly
            then, so the window only averages the tracker's errors).
        gripper_speed_mps: the closing speed the close command's lead is sized for, m/s
            (default: the slowest G1 speed the twin's perturbations sample, so the pads
            are on the object at t_s on every replay).
        retime: slow the demo down where the xArm7 would pass 80% of its joint speed,
            joint acceleration or TCP speed limits (:func:`warped.twin.retime.retime_for_limits`:
            near a singularity a slow TCP asks for fast joints); the path stays the same.
    """

    contact: ContactConfig = field(default_factory=ContactConfig)
    precontact: PrecontactConfig = field(default_factory=PrecontactConfig)
    grasp: GraspConfig = field(default_factory=GraspConfig)
    keyframe_step: int = 3
    slowdown: float = 3.0
    fps: float = 30.0
    pregrasp_margin_m: float = 0.02
    near_object_m: float = 0.05
    rest_snap_m: float = 0.02
    hand_smooth_frames: float = 3.0
    hand_position_smooth_frames: float = 0.0
    object_smooth_frames: float = 0.0
    static_smooth_frames: float = 5.0
    object_fade_frames: float = 15.0
    grasp_window_frames: int = 10
    retime: bool = True
    gripper_speed_mps: float = field(default_factory=lambda: _slowest_gripper_speed())

    def __post_init__(self) -> None:
        if self.keyframe_step < 1:
            raise ConfigError(f"RetargetConfig.keyframe_step: must be >= 1, got {self.keyframe_step}")
        if not (self.slowdown > 0 and self.fps > 0):
            raise ConfigError(f"RetargetConfig: slowdown and fps must be > 0, got {self.slowdown}, {self.fps}")
        if not (0 <= self.pregrasp_margin_m <= MAX_WIDTH_M):
            raise ConfigError(
                f"RetargetConfig.pregrasp_margin_m: must be in [0, {MAX_WIDTH_M}], got {self.pregrasp_margin_m}"
            )
        if (
            min(
                self.hand_smooth_frames,
                self.hand_position_smooth_frames,
                self.object_smooth_frames,
                self.static_smooth_frames,
                self.object_fade_frames,
            )
            < 0
            or self.grasp_window_frames < 1
        ):
            raise ConfigError(
                "RetargetConfig: smoothing sigmas must be >= 0 frames and grasp_window_frames >= 1, got "
                f"{self.hand_smooth_frames}, {self.object_smooth_frames}, {self.static_smooth_frames}, "
                f"{self.grasp_window_frames}"
            )
        if not (np.isfinite(self.gripper_speed_mps) and self.gripper_speed_mps > 0):
            raise ConfigError(f"RetargetConfig.gripper_speed_mps: must be > 0 m/s, got {self.gripper_speed_mps}")


def _slowest_gripper_speed() -> float:
    """The lowest G1 closing speed the twin samples, m/s (its physics parameters)."""
    from warped.twin.physics_params import PARAM_SPECS

    return float(PARAM_SPECS["gripper_speed_mps"].perturbation[0])


def close_lead_s(config: RetargetConfig) -> float:
    """Robot time (s) by which the close command precedes t_s: the open margin at the G1's speed."""
    return config.pregrasp_margin_m / config.gripper_speed_mps
