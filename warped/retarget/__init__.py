"""Retargeting: a HandObjectTrack (human hand + object) -> a RobotDemo (xArm7 + G1).

The paper's stage (the method's rows 8, 10-13): contact frames from object motion (the one
rule, :mod:`warped.geometry.contact`), hand -> TCP (:mod:`.hand_to_tcp`), the pre-contact
optimisation (:mod:`warped.grasp.precontact`, shared with augmentation), the grasp
refinement (:mod:`.grasp_refine`), keyframes and their interpolation (:mod:`.keyframes`),
put together in :mod:`.retarget` (its settings: :mod:`.config`).
"""

from warped.errors import DegenerateMeshError, HandNotNearObjectError, NoContactError, RetargetError
from warped.geometry.contact import ContactConfig, detect_contact, object_motion
from warped.retarget.hand_to_tcp import hand_to_tcp
from warped.retarget.retarget import RetargetConfig, retarget, retarget_track

__all__ = [
    "ContactConfig",
    "DegenerateMeshError",
    "HandNotNearObjectError",
    "NoContactError",
    "RetargetConfig",
    "RetargetError",
    "detect_contact",
    "hand_to_tcp",
    "object_motion",
    "retarget",
    "retarget_track",
]
