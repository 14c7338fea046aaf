"""The manipulated object's poses around its rests: no jump at the lift-off, never in the table."""

from __future__ import annotations

import numpy as np
import trimesh

from warped.geometry import make_pose, rotation_about
from warped.retarget.track_prep import denoise_objects, keep_above_table


def _lift(n: int, cs: int, ce: int) -> np.ndarray:
    """A box at rest until cs, lifted 10 cm and put back down by ce, at rest after."""
    s = np.clip((np.arange(n) - cs) / (ce - cs), 0.0, 1.0)
    z = 0.06 + 0.10 * np.sin(np.pi * s)
    return make_pose(np.repeat(np.eye(3)[None], n, 0), np.stack([0.4 + 0 * z, 0 * z, z], 1))


def test_the_rest_corrections_fade_in_so_the_poses_do_not_jump_at_the_lift_off() -> None:
    n, cs, ce = 120, 40, 80
    true = _lift(n, cs, ce)
    # A tracker's error: growing to 6 mm (and 3 deg) over the last 10 frames of the rest, then staying.
    grow = np.clip((np.arange(n) - (cs - 10)) / 10.0, 0.0, 1.0)
    error = make_pose(
        np.stack([rotation_about([1.0, 0.0, 0.0], np.deg2rad(3.0) * g) for g in grow]), np.outer(grow, [0, 0, 0.006])
    )
    noisy = true @ error
    hard, _ = denoise_objects({"box": noisy}, {"box": noisy}, "box", cs, 0.0, 0.0, ce, 0.0)
    faded, _ = denoise_objects({"box": noisy}, {"box": noisy}, "box", cs, 0.0, 0.0, ce, 10.0)
    step = lambda T: np.linalg.norm(np.diff(T["box"][:, :3, 3], axis=0), axis=1)  # noqa: E731
    true_step = np.linalg.norm(np.diff(true[:, :3, 3], axis=0), axis=1)
    # Cut to the rest's mean at cs, the pose jumps by the error there; faded in, it moves as the box does.
    assert step(hard)[cs] - true_step[cs] > 0.004
    assert np.max(np.abs(step(faded) - true_step)) < 0.0015
    # Both rests are still (their means), the motion away from them raw.
    assert np.allclose(faded["box"][: cs + 1], faded["box"][0]) and np.allclose(faded["box"][ce:], noisy[-1])
    assert np.allclose(faded["box"][cs + 11 : ce - 10], noisy[cs + 11 : ce - 10])


def test_an_object_dipping_into_the_table_is_lifted_onto_it_and_nothing_else_moves() -> None:
    box = trimesh.creation.box(extents=[0.12, 0.06, 0.06])
    n = 30
    z = 0.03 + np.r_[np.zeros(10), -0.004 * np.ones(10), 0.02 * np.ones(10)]  # 4 mm into the table
    T = make_pose(
        np.repeat(rotation_about([0.0, 1.0, 0.0], np.deg2rad(10.0))[None], n, 0), np.stack([0 * z, 0 * z, z], 1)
    )
    lowest0 = (T[:, :3, :3] @ box.vertices.T)[:, 2].min(1) + T[:, 2, 3]
    T_obj, T_man = {"box": T.copy()}, T.copy()
    lift = keep_above_table(T_obj, T_man, "box", box.vertices, 0.0, 5)
    lowest = (T_man[:, :3, :3] @ box.vertices.T)[:, 2].min(1) + T_man[:, 2, 3]
    assert lift > 0.004
    assert lowest[5:].min() > -1e-12  # never in the table from the start frame on
    above = lowest0 >= 0
    assert np.allclose(T_man[above], T[above]) and np.allclose(T_obj["box"], T_man)
    assert np.allclose(T_man[:5], T[:5])  # before the start frame: untouched
