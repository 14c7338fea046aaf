"""Benchmark of issues 3 and 12: retargeting the independent synthetic human, scored on its ground truth.

Per synthetic demo (ground truth from warped.synth, no rendering; the hand posed on
contacts sampled on the object, never from the retargeter): the noise-free track and the
track with tracker errors (`warped.synth.noise.TrackerNoise`) are written to their own
folders, retargeted from there, and validated in the twin.

Printed separately for the TUNING seeds (the ones the generator and the retargeter were
developed on) and the HELD-OUT seeds (`--seeds A-B`, chosen by whoever runs it):

On reproducible grasps (the antipodal test in gt/ finds a pair within the G1's stroke):
  - each retargeted pad centre to its finger's contact centroid at contact start (median,
    needs <= 1 cm; the gripper is symmetric, so the nearer of the two pad assignments);
  - approach: TCP z to the hand's own approach direction (median, needs <= 15 deg);
  - contact start/end: the worse of the two, frames, to the generator's motion onset and
    stop (median on clean tracks, needs <= 5; noisy printed);
  - accepted by the twin (needs >= 90% clean, >= 80% noisy).
On non-reproducible grasps: rejected by retargeting (with its named reason) or by the twin
(needs >= 90%). Retargeting time per demo (needs median <= 2 s, max <= 3 s; measured in
the workers, which share the cores with the other worker: on a loaded machine, noisy).

A demo that fails to generate or to retarget counts as a failure in every figure it would
have entered (an infinite error in the medians, not accepted).

Run: .venv/bin/python eval/bench_retarget.py [--seeds 1004-1033] [--tuning-seeds 1000-1003] [--workers 2] [--quick]
     [--perception]
     [--timing: retargeting alone in one process] [--render: generating + rendering one 10-s demo]
Time: about 8-15 s per demo and worker on 2 cores, 12-22 s with --perception (5 tasks x 34
seeds with it: 31 min); --quick (2 tuning + 2 held-out seeds per task) about 3 min.
With --perception each noisy track is retargeted and validated once more with its object's
mesh replaced by a reconstruction (warped.synth.perception_mesh: remeshed, smoothed, scaled
per axis, its unseen side missing or filled, at any scale and orientation): acceptance
against the asset's mesh on the same tracks (needs within 5 points) and where the demo's
object frame lands against the true asset frame (centre, tilt; its turn about the vertical
is the frame's own convention).
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from figures import figure, summary  # noqa: E402  (eval/, the script's own folder)
from retarget_figures import report  # noqa: E402

from warped.render.gl import select_backend  # noqa: E402

select_backend()  # before anything imports mujoco

#: The seeds the synthetic human and the retargeter were developed on (issue 12's rework of
#: the retargeter: the wrist-based approach, the pad points, the retreat were tuned on these).
TUNING_SEEDS = "1000-1003"
_VALIDATOR = None


def seed_range(text: str) -> range:
    """``"A-B"`` (inclusive) or ``"A"`` -> range."""
    a, _, b = text.partition("-")
    lo, hi = int(a), int(b or a)
    if hi < lo:
        raise SystemExit(f"bench_retarget: bad seed range {text!r} (A-B with A <= B)")
    return range(lo, hi + 1)


def _scores(demo, gt, track) -> dict:
    """Pad, approach and contact errors of one retargeted demo against the ground truth."""
    cs_h, ce_h = demo.provenance["human_contact_frames"]
    t0 = demo.provenance["human_time"]["t0"]
    # The TCP at the human's contact start (robot time = slowdown x human time).
    slow = demo.provenance["config"]["slowdown"]
    t_robot = slow * (track.t[cs_h] - t0)
    retime = demo.provenance.get("retime") or {}
    if retime.get("slowed"):  # slowed where the arm could not follow: the demo's clock from the 3x one
        t_robot = float(np.interp(t_robot, retime["t_3x"], retime["t"]))
    k = int(np.argmin(np.abs(demo.t - t_robot)))
    T = demo.T_tcp[k]
    w = float(demo.provenance["grasp"]["width_m"])
    # The pads' centres from the G1's linkage at that width (+y pad first): on their arc
    # they sit up to 6 mm off the TCP's xy plane, so TCP +- w/2 y is not where they are.
    from warped.grasp.gripper_geometry import gripper_geometry

    centres = gripper_geometry().pad_points(w).numpy().mean(axis=1)  # (2, 3), TCP frame
    pads = [T[:3, :3] @ c + T[:3, 3] for c in centres]
    out = {"contact_err": max(abs(cs_h - gt.contact_start), abs(ce_h - gt.contact_end))}
    c = gt.contact_centroids_base
    if "thumb" in c:
        a = [np.linalg.norm(pads[0] - c["index"]), np.linalg.norm(pads[1] - c["thumb"])]
        b = [np.linalg.norm(pads[0] - c["thumb"]), np.linalg.norm(pads[1] - c["index"])]
        errs = a if sum(a) <= sum(b) else b
        out["pad_err_m"] = float(max(errs))
    cos = float(np.clip(T[:3, 2] @ gt.approach_base, -1.0, 1.0))
    out["approach_err_deg"] = float(np.degrees(np.arccos(cos)))
    return out


def _frame_error(demo, gt) -> dict:
    """Where the twin's object frame is against the true asset frame, at rest: the distance of
    the origins (m) and ADD-S (m: the mean distance from the asset's points placed by the
    true pose to the nearest of them placed by the demo's; FoundationPose's measure, blind to
    a symmetric object's turns about its axes, which change nothing in the twin)."""
    from scipy.spatial import cKDTree

    from warped.assets.objects import load_object
    from warped.geometry import transform_points

    man = gt.manipulated
    T_true, T_demo = gt.T_base_capture @ gt.T_obj[man][0], demo.T_obj[man][0]
    pts = np.asarray(load_object(gt.assets[man], compute_hulls=False).visual.vertices)[::3]
    add_s = cKDTree(transform_points(T_demo, pts)).query(transform_points(T_true, pts))[0].mean()
    return {"frame_err_m": float(np.linalg.norm(T_true[:3, 3] - T_demo[:3, 3])), "frame_adds_m": float(add_s)}


def _one(job: tuple[str, int, str, str, bool]) -> dict:
    """Worker: one synthetic demo, clean and noisy (and noisy with a perception mesh),
    retargeted and validated."""
    import torch

    torch.set_num_threads(1)
    from warped.errors import WarpedError
    from warped.retarget.retarget import retarget
    from warped.synth.ground_truth import generate_ground_truth, ground_truth_track, save_ground_truth_track
    from warped.synth.noise import TrackerNoise
    from warped.synth.perception_track import with_perception_mesh
    from warped.validate.validator import Validator

    global _VALIDATOR
    if _VALIDATOR is None:
        _VALIDATOR = Validator()
    task, seed, group, work, perception = job
    out: dict = {"task": task, "seed": seed, "group": group}
    try:
        gt = generate_ground_truth(task, seed)
    except Exception as e:  # a failure is a figure too: counted, named, the benchmark goes on
        out["error"] = f"generation: {type(e).__name__}: {e}"
        return out
    out["kind"] = gt.grasp["kind"]
    out["reproducible"] = bool(gt.grasp["reproducible"])
    kinds = [("clean", None), ("noisy", TrackerNoise())] + ([("perception", TrackerNoise())] if perception else [])
    for kind, noise in kinds:
        folder = Path(work) / f"{task}_{seed}_{kind}"
        track = ground_truth_track(gt, noise=noise, rng=seed)
        if kind == "perception":  # the same noisy track, its object's mesh a reconstruction
            try:
                track = with_perception_mesh(track, gt)
            except Exception as e:
                out[f"{kind}_rejected_by"] = f"perception mesh: {type(e).__name__}: {e}"
                out[f"{kind}_accepted"] = False
                continue
            mesh_errors = track.provenance["perception_mesh"]
            out["perception_mesh"] = {
                "unseen": mesh_errors["unseen_side"].get("mode"),
                "p95_mm": 1000 * mesh_errors["measured"]["symmetric"]["p95_m"],
            }
        save_ground_truth_track(track, folder / "track")
        t0 = time.perf_counter()
        try:
            demo = retarget(folder / "track", folder / "demo")
        except WarpedError as e:  # a named reason: a rejection by retargeting
            out[f"{kind}_rejected_by"] = f"retargeting: {type(e).__name__}"
            out[f"{kind}_accepted"] = False
            continue
        except Exception as e:
            out[f"{kind}_rejected_by"] = f"retargeting crashed: {type(e).__name__}: {e}"
            out[f"{kind}_accepted"] = False
            continue
        out[f"{kind}_time_s"] = time.perf_counter() - t0
        for key, v in {**_scores(demo, gt, track), **_frame_error(demo, gt)}.items():
            out[f"{kind}_{key}"] = v
        try:
            verdict = _VALIDATOR.validate_demo(demo, f"{task}_{seed}_{kind}").verdict
        except Exception as e:  # a crash is a failure of this demo, counted; the benchmark goes on
            out[f"{kind}_rejected_by"] = f"validation crashed: {type(e).__name__}: {e}"
            out[f"{kind}_accepted"] = False
            continue
        out[f"{kind}_accepted"] = verdict.accepted
        out[f"{kind}_reasons"] = verdict.reason_codes
        if not verdict.accepted:
            out[f"{kind}_rejected_by"] = "twin: " + ",".join(verdict.reason_codes)
    return out


def _single_process_times(tasks: list[str], seeds: range) -> list[float]:
    """Retargeting seconds per demo in this process alone (the first pays the one-time warm-up)."""
    import torch

    torch.set_num_threads(1)
    from warped.errors import WarpedError
    from warped.retarget.retarget import retarget
    from warped.synth.ground_truth import generate_ground_truth, ground_truth_track, save_ground_truth_track

    work = Path(tempfile.mkdtemp(prefix="warped_rt_time_"))
    times = []
    for task in tasks:
        for seed in seeds:
            folder = save_ground_truth_track(
                ground_truth_track(generate_ground_truth(task, seed)), work / f"{task}_{seed}"
            )
            t0 = time.perf_counter()
            try:
                retarget(folder, work / f"{task}_{seed}_demo")
            except WarpedError:
                pass  # a named rejection takes its time too
            times.append(time.perf_counter() - t0)
    shutil.rmtree(work, ignore_errors=True)
    return times


def _render_time() -> dict[str, float]:
    """Seconds to generate and render one 10-s demo at 640x360, per capture noise profile."""
    from warped.synth.capture import render_capture
    from warped.synth.ground_truth import generate_ground_truth

    times = {}
    for profile in ("none", "default"):
        work = Path(tempfile.mkdtemp(prefix="warped_render_"))
        t0 = time.perf_counter()
        render_capture(generate_ground_truth("can_on_plate", 1000, pad_to_s=10.0), work, noise_profile=profile)
        times[profile] = time.perf_counter() - t0
        shutil.rmtree(work, ignore_errors=True)
    return times


def main() -> None:
    from warped.tasks.registry import BUILTIN_TASKS

    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", default="1004-1033", help="held-out seeds A-B (inclusive), per task")
    ap.add_argument("--tuning-seeds", default=TUNING_SEEDS, help="the development seeds A-B, per task")
    ap.add_argument("--quick", action="store_true", help="2 tuning + 2 held-out seeds per task: a smoke run")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--tasks", default=",".join(BUILTIN_TASKS))
    ap.add_argument("--render", action="store_true", help="also time generating and rendering one 10-s demo")
    ap.add_argument("--timing", action="store_true", help="also time retargeting in one process, alone")
    ap.add_argument(
        "--perception", action="store_true", help="also the noisy tracks with a reconstructed mesh of the object"
    )
    ap.add_argument("--rows", type=Path, help="append each demo's row to this JSON-lines file as it finishes")
    ap.add_argument("--report-rows", type=Path, help="only print the figures of the rows in this JSON-lines file")
    args = ap.parse_args()
    if args.report_rows:  # e.g. a run cut short: its finished demos
        import json

        rows = [json.loads(line) for line in args.report_rows.read_text().splitlines() if line.strip()]
        for group in ("tuning", "held-out"):
            report(rows, group, sorted({r["task"] for r in rows}))
        print("\n" + summary())
        return
    tuning, held = seed_range(args.tuning_seeds), seed_range(args.seeds)
    if set(tuning) & set(held):
        raise SystemExit(f"bench_retarget: held-out seeds {args.seeds} overlap the tuning seeds {args.tuning_seeds}")
    if args.quick:
        tuning, held = tuning[:2], held[:2]
    work = Path(tempfile.mkdtemp(prefix="warped_bench_rt_"))
    tasks = args.tasks.split(",")
    jobs = [
        (t, s, g, str(work), args.perception)
        for g, seeds in (("held-out", held), ("tuning", tuning))
        for s in seeds
        for t in tasks
    ]
    t0 = time.perf_counter()
    with mp.get_context("fork").Pool(args.workers) as pool:
        rows = []
        for i, r in enumerate(pool.imap_unordered(_one, jobs), 1):
            rows.append(r)
            if args.rows:
                import json

                with open(args.rows, "a") as f:
                    f.write(json.dumps(r, default=float) + "\n")
            print(f"\r{i}/{len(jobs)} demos", end="", file=sys.stderr, flush=True)
    print(file=sys.stderr)
    print(f"{len(jobs)} synthetic demos in {time.perf_counter() - t0:.0f} s ({args.workers} workers)")
    for group in ("tuning", "held-out"):
        report(rows, group, tasks)
    if args.timing:
        single = _single_process_times(tasks, held[:2])
        print(f"\n   retargeting alone in one process, {len(single)} demos: first {single[0]:.2f} s (warm-up)")
        figure("retargeting time alone (median)", float(np.median(single[1:])), "<=", 2.0, ".2f", " s")
        figure("retargeting time alone (max after warm-up)", float(max(single[1:])), "<=", 3.0, ".2f", " s")
    if args.render:
        for profile, sec in _render_time().items():
            figure(f"generate + render one 10-s demo at 640x360, noise '{profile}'", sec, "<=", 30.0, ".1f", " s")
    print("\n" + summary())
    shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
