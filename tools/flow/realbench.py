#!/usr/bin/env python3
# SPDX-License-Identifier: BSD-3-Clause
"""realbench: flowcal on real (and model-error) flow against PoseLib, in one minute.

The measuring instrument of the library's accuracy: run it after every change to it.

    python3 tools/flow/realbench.py                          # run, print the tables
    python3 tools/flow/realbench.py --json new.json          # ... and write every number
    python3 tools/flow/realbench.py --compare tools/flow/realbench_baseline.json
    python3 tools/flow/realbench.py --compare old.json --new new.json   # no run, two files
    python3 tools/flow/realbench.py --groups tum,oxford

Groups (one table each; every method sees the SAME correspondences):
  tum          TUM RGB-D fr1/desk (../shared/data/tum-fr1-desk, or $FLOWCAL_TUM_DATA):
               the 15 flows of tools/flow/run_tum.py (frames k, steps s = 1..3), built by
               flowcal.video.flow_at (u, v in px/s); truth f = fx, v = the window-matched
               truth of tum_truth.window_truth (the flow's own three-point derivative of
               the mocap poses).
  tum-rs       the same flows referred to the mid-row instant of a 20 ms rolling-shutter
               readout (flowcal.video.rolling_shutter_correct, as run_tum.py does); PoseLib
               gets the two views corrected the same way (rs_correct_views).
  oxford       Oxford VGG "Model House" (../shared/data/oxford-house, or
               $FLOWCAL_OXFORD_DATA): the 9 pairs of consecutive views; the corners matched
               in both views, midpoint positions and the difference as velocity (px per
               view step); truth from the given cameras. The given K drift from view to
               view (f 669 -> 616 px, skew and principal point moving in views 6-9), so
               each pair's corners are mapped to one camera K_c (x' = K_c K_i^-1 x; f the
               mean of the two views' fx, fy, square pixels, the mean principal point):
               then one f and one principal point hold exactly for both views, and the
               truth check (flow predicted from the cameras and the 3D points) holds to
               0.3-1.4 px. Large motion (15-76 px/step after the mapping, 8-13 deg of
               rotation): the differential model does not hold here, a model-error case.
  synthetic    tools/flow/model_error.py: rigid scenes seen in two discrete views at +-dt
               with large motion, a rolling shutter and spatially correlated tracker noise
               (40 scenes, seeds 1..40; --synthetic KEY=VALUE changes a parameter).
  synthetic-control  the same scenes without the model errors (no rolling shutter, no
               correlated noise, 2-5 px/frame; white noise and outliers kept): where the
               noise model holds, flowcal's sigma should be calibrated (~68% within 1 sigma),
               so the difference between the two groups is the model error.
  synthetic-degenerate  10 scenes of nearly straight forward motion (|v_xy|/|v| <= 0.03)
               and 10 of a camera at rest (correlated 0.1 px + white 0.05 px tracker noise,
               no motion): f is not determined, so "answered" counts false answers here
               (the right status is focal_undetermined or another refusal).

Methods:
  default      flowcal.solve(points, flows, (cx, cy)) (the Python package, tools/python;
               the library's defaults) on the flow CSV's numbers: the same answer as
               `flowcal solve --pp CX,CY FLOW.csv`
  fixed-focal  the same with model='fixed_focal' (`--fixed-focal`)
  poselib      poselib.estimate_shared_focal_relative_pose on the two discrete views
               (TUM: frames k-s and k+s of the tracks; Oxford and synthetic: the two
               views), default RANSAC and bundle options, principal point known (as in
               tools/peers/peers.py: run_poselib). Its translation direction is compared
               too (turned halfway into the middle frame). PoseLib depends on nothing in
               this repository, so its answers are cached with the flows.

Per flow: status, |f err| %, f_sigma, |f err| / f_sigma, the angle of v_dir from the true
translation direction (deg), whether v is in the wrong basin (> 90 deg off: sign flipped),
and PoseLib's |f err| and v angle. Per method: answered / total, median |f err| over the
answers, median over all flows (a failure counts as 100%), the share of answers within
1 and 3 f_sigma of the truth, wrong-basin answers.

The flows (CSV x,y,u,v, as `flowcal solve` reads them, and the two views x1,y1,x2,y2 for PoseLib)
and their truth are cached in --cache (default build-realbench/ in the repository,
ignored by git); the cache is rebuilt when flowcal.video (the installed one), tum_truth.py,
model_error.py, this file's extraction code or the data change. With a warm cache a run is the flowcal
solves only (278 solves: ~3 s on 2 cores; cold, with PoseLib, ~45 s).

Which model error costs what (same scenes, one error switched off at a time):
    realbench.py --groups synthetic --synthetic corr_px=0     # no correlated tracker noise
    realbench.py --groups synthetic --synthetic readout=0     # global shutter
    realbench.py --groups synthetic --synthetic flow_px=2,5   # small motion
("ms / solve" is the wall time of one flowcal.solve call, reading the CSV included, with
--jobs solves in parallel threads on a shared machine: a rough cost, not a benchmark;
PoseLib's is the time when its answer was computed, before caching.)

flowcal is the Python package with its video extra (pip install './tools/python[video]'),
a snapshot of src/ and of its modules when it was installed: install it again after
changing them, or the run measures the old ones. Exit status: 0, or 2 when the package is missing or a flow cannot be built; a data
set that is absent only skips its groups (said in the output, the JSON's "skipped" and
--compare).
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import copy
import json
import math
import os
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)

import solver  # noqa: E402
from flowio import (REPO, clean, read_views, read_xyuv, sha_files,  # noqa: E402
                    write_views, write_xyuv)

DEFAULT_CACHE = os.path.join(REPO, "build-realbench")
DEFAULT_TUM = os.path.join(REPO, "..", "shared", "data", "tum-fr1-desk")
DEFAULT_OXFORD = os.path.join(REPO, "..", "shared", "data", "oxford-house")
DEFAULT_CALIB = os.path.join(HERE, "calib", "tum_fr1_rgb.yaml")
RS_READOUT = 0.020        # s, as run_tum.RS_READOUT (Kinect v1 colour camera)
STEPS = (1, 2, 3)
EXTRACT_VERSION = 1       # bump when the extraction code in this file changes
METHODS = ("default", "fixed-focal", "poselib")
FLOWCAL_ARGS = {"default": {}, "free": {"model": "free"},
                "fixed-focal": {"model": "fixed_focal"},
                "focal": {"model": "known_focal"}}   # flowcal.solve; focal: the truth's f
FOCAL = "focal"          # the known-focal method: scored on omega and v, not on f
F_METHODS = [m for m in FLOWCAL_ARGS if m != FOCAL]   # the methods that estimate f
GROUP_TITLES = {
    "tum": "TUM fr1/desk, plain flow (15 flows, steps 1-3)",
    "tum-rs": "TUM fr1/desk, rolling-shutter corrected 20 ms (15 flows)",
    "oxford": "Oxford Model House, consecutive views (large motion: model error)",
    "synthetic": "Synthetic model error (tools/flow/model_error.py: discrete views, "
                 "rolling shutter, correlated noise)",
    "synthetic-control": "Synthetic control: the same scenes without model error (no rolling "
                         "shutter, no correlated noise, small motion 2-5 px/frame)",
    "synthetic-degenerate": "Synthetic degenerate: nearly straight forward motion (lateral "
                            "≤ 0.03) and a camera at rest (tracker noise only): the flow does "
                            "not fix f, so every answer is a false answer",
}
ALL_GROUPS = ("tum", "tum-rs", "oxford", "synthetic", "synthetic-control",
              "synthetic-degenerate")
# the degenerate group: (kind, parameters) of model_error.py, seeds 1..DEGENERATE_COUNT each
DEGENERATE = (("forward", {"kind": "forward"}),
              ("rest", {"kind": "rest", "corr_px": 0.1, "white_px": 0.05, "outliers": 0.0}))
DEGENERATE_COUNT = 10
# the control group: model_error.py's scenes with the model errors switched off; white
# noise and outliers kept. Where flowcal's sigma is calibrated, this group shows it.
CONTROL = {"readout": 0.0, "corr_px": 0.0, "flow_px": [2.0, 5.0]}


class BenchError(Exception):
    pass


class NoData(BenchError):
    """A data set is absent: its groups are skipped (and listed as skipped), the rest run."""


def log(msg):
    sys.stderr.write(f"realbench: {msg}\n")
    sys.stderr.flush()


def rel(path):
    """A path for the report: relative to the repository when inside it, else its name
    (no machine paths in committed files)."""
    if path is None:
        return None
    a = os.path.abspath(path)
    r = os.path.relpath(a, REPO)
    return r if not r.startswith("..") else os.path.basename(a)


# ---- flowcal -------------------------------------------------------------------------

def flowcal_package():
    """solver.flowcal_package(), its exit a BenchError (exit status 2)."""
    try:
        return solver.flowcal_package()
    except SystemExit as e:
        raise BenchError(str(e)) from None


def flowcal_video():
    """solver.flowcal_video(), its exit a BenchError (exit status 2)."""
    try:
        return solver.flowcal_video()
    except SystemExit as e:
        raise BenchError(str(e)) from None


# ---- flow items and the cache --------------------------------------------------------
#
# An item: {"id", "csv", "views" (x1,y1,x2,y2 CSV or None), "f_true", "pp": [cx, cy],
#           "omega_true", "v_true", "n", ...}; the manifest of a group holds the items
# (paths relative to the group's folder) and the key it was built with.

def load_group(folder, key):
    man = os.path.join(folder, "manifest.json")
    if not os.path.isfile(man):
        return None
    try:
        with open(man) as fh:
            m = json.load(fh)
    except ValueError:
        return None
    if m.get("key") != key:
        return None
    for it in m["items"]:
        for f in ("csv", "views"):
            if it.get(f):
                it[f] = os.path.join(folder, it[f])
                if not os.path.isfile(it[f]):
                    return None
    return m


def save_group(folder, key, items, meta):
    out = []
    for it in items:
        it = dict(it)
        for f in ("csv", "views"):
            if it.get(f):
                it[f] = os.path.relpath(it[f], folder)
        out.append(it)
    with open(os.path.join(folder, "manifest.json"), "w") as fh:
        json.dump({"key": key, "meta": meta, "items": out}, fh, indent=1)


# ---- TUM -----------------------------------------------------------------------------

def rs_correct_views(ff, readout, height, j):
    """The view at frame j of a FlowField referred to its own mid-row instant, as
    flowcal.video.rolling_shutter_correct does for frame k: a sample seen on row r of
    frame j was read at t_j + readout (r - h/2)/h; it is moved back by that delay with
    its track's velocity at t_j (the same quadratic: u + (t_j - t_k) a). The row is the
    undistorted y (the raw rows of frame j are not kept; the difference is a few px)."""
    p = ff.track[j]
    tj_minus_tk = ff._times[j] - ff.t
    vel = ff._uv0 + tj_minus_tk * ff.acc
    d = readout * (p[:, 1] - height / 2.0) / height
    return p - d[:, None] * vel


def tum_items(data, cache, readouts=(0.0, RS_READOUT), calib=DEFAULT_CALIB, steps=STEPS):
    """{'tum': items, 'tum-rs': items}, from the cache or extracted now."""
    import tum_truth as T
    index = os.path.join(data, "rgb.txt")
    gt = os.path.join(data, "groundtruth.txt")
    if not (os.path.isfile(index) and os.path.isfile(gt)):
        raise NoData(f"TUM data not found (rgb.txt, groundtruth.txt) in {rel(data)}; "
                     "set FLOWCAL_TUM_DATA")
    E = flowcal_video()
    seq = E.open_index(index, quiet=True)
    key = sha_files([E.__file__, os.path.join(HERE, "tum_truth.py"), calib, index, gt],
                     f"v{EXTRACT_VERSION} steps {steps} readouts {readouts} "
                     f"frames {[os.path.basename(p) for p in seq.paths]}")
    names = {0.0: "tum"}
    for r in readouts:
        if r:
            names[r] = "tum-rs"
    folders = {n: os.path.join(cache, "flows", n) for n in names.values()}
    got = {n: load_group(f, key) for n, f in folders.items()}
    if all(got.values()):
        return (with_truth_sd({n: m["items"] for n, m in got.items()}, gt, seq.times),
                {n: m["meta"] for n, m in got.items()})
    log("extracting the TUM flows (once; cached)")
    cal = E.load_camera(calib)
    traj = T.Trajectory(gt)
    jobs = [(k, s) for s in steps for k in range(s, len(seq) - s)]
    items = {n: [] for n in names.values()}
    for f in folders.values():
        os.makedirs(f, exist_ok=True)
    h = seq.gray(0).shape[0]
    for k, s in jobs:
        ff0 = E.flow_at(seq, cal, k, s)
        omw, vw = T.window_truth(traj, seq.times, k, s, T.TIME_OFFSET)
        om5, v5 = traj.velocity(ff0.t - T.TIME_OFFSET, 0.005)
        for r, name in names.items():
            ff = copy.copy(ff0)
            ff._times, ff._uv0 = seq.times, ff0.uv
            p1, p2 = ff0.track[k - s], ff0.track[k + s]
            if r:
                E.rolling_shutter_correct(ff, r, h)
                p1 = rs_correct_views(ff, r, h, k - s)
                p2 = rs_correct_views(ff, r, h, k + s)
            base = os.path.join(folders[name], f"k{k:03d}_s{s}")
            E.write_csv(ff, base + ".csv", cal)
            write_views(base + ".views.csv", p1, p2)
            items[name].append({
                "id": f"k{k} s{s}", "k": k, "s": s, "csv": base + ".csv",
                "views": base + ".views.csv", "n": int(len(ff.xy)), "f_true": cal.fx,
                "pp": [cal.cx, cal.cy], "omega_true": omw.tolist(), "v_true": vw.tolist(),
                "omega_true_5ms": om5.tolist(), "v_true_5ms": v5.tolist(),
                "rs_readout": r, "time_unit": "s",
                "median_flow_px_frame": float(np.median(np.linalg.norm(ff0.uv, axis=1)) *
                                              (seq.times[k + s] - seq.times[k - s]) / (2 * s)),
                "lateral": float(np.linalg.norm(vw[:2]) / np.linalg.norm(vw))})
    metas = {}
    for r, name in names.items():
        metas[name] = {"data": os.path.basename(os.path.normpath(data)), "rs_readout": r,
                       "truth": "f = fx; omega, v: window-matched (tum_truth.window_truth)"}
        save_group(folders[name], key, items[name], metas[name])
    return with_truth_sd(items, gt, seq.times), metas


def with_truth_sd(groups, gt, times):
    """Each TUM item with the error of its window truth from the mocap's pose noise
    (tum_truth.window_truth_sd): the known-focal answers are scored with it too."""
    import tum_truth as T
    noise = T.pose_noise(gt)
    for items in groups.values():
        for it in items:
            it["omega_truth_sd"], it["v_truth_sd_deg"] = T.window_truth_sd(
                noise, times, it["k"], it["s"], it["v_true"])
    return groups


# ---- Oxford Model House --------------------------------------------------------------

def rq3(M):
    """M = K R, K upper triangular with a positive diagonal, R orthogonal."""
    J = np.flipud(np.eye(3))
    Q, U = np.linalg.qr((J @ M).T)
    K = J @ U.T @ J
    R = J @ Q.T
    D = np.diag(np.sign(np.diag(K)))
    return K @ D, D @ R


def decompose_P(P, X):
    """K (K[2,2] = 1), R (det may be -1: the reconstruction is mirrored), t with
    x ~ K (R X + t) and positive depths of the points X."""
    Xh = np.c_[X, np.ones(len(X))]
    if np.median(Xh @ P[2]) < 0:
        P = -P
    K, R = rq3(P[:, :3])
    sc = K[2, 2]
    K = K / sc
    t = np.linalg.solve(K, P[:, 3]) / sc
    return K, R, t


def so3_log(R):
    import tum_truth as T
    return T.log_so3(R)


def so3_exp(w):
    th = np.linalg.norm(w)
    if th < 1e-12:
        return np.eye(3)
    k = w / th
    Kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + math.sin(th) * Kx + (1 - math.cos(th)) * (Kx @ Kx)


def oxford_pairs(data):
    """Per pair (i, i+1): the corners matched in both views, mapped to one common camera
    K_c (f = mean of the two views' fx, fy; square pixels, no skew, principal point the
    mean of the two), x' = K_c K_i^-1 x, so one f and one principal point hold for both
    views (the given K drift from view to view, SOURCE.md). Truth from the given cameras:
    omega = -log(R_j R_i^T) per view step, v = R_mid (C_j - C_i) in the middle camera
    (R_mid = R_i turned halfway to R_j). Also a check: the flow predicted from the truth
    and the 3D points against the measured difference (and with -v)."""
    import tum_truth as T
    d2, d3 = os.path.join(data, "2D"), os.path.join(data, "3D")
    X = np.loadtxt(os.path.join(d3, "house.p3d"))
    views = sorted(int(f.split(".")[1]) for f in os.listdir(d3) if f.endswith(".P"))
    cams, corners = {}, {}
    for v in views:
        P = np.loadtxt(os.path.join(d3, f"house.{v:03d}.P"))
        cams[v] = decompose_P(P, X)
        corners[v] = np.loadtxt(os.path.join(d2, f"house.{v:03d}.corners"), ndmin=2)
    match = []
    with open(os.path.join(d2, "house.nview-corners")) as fh:
        for line in fh:
            parts = line.split()
            if parts:
                match.append([-1 if p == "*" else int(p) for p in parts])
    match = np.array(match)
    out = []
    for i, j in zip(views[:-1], views[1:]):
        Ki, Ri, ti = cams[i]
        Kj, Rj, tj = cams[j]
        both = (match[:, i] >= 0) & (match[:, j] >= 0)
        xi = corners[i][match[both, i]]
        xj = corners[j][match[both, j]]
        Xw = X[both]
        f = float(np.mean([Ki[0, 0], Ki[1, 1], Kj[0, 0], Kj[1, 1]]))
        cx = float((Ki[0, 2] + Kj[0, 2]) / 2)
        cy = float((Ki[1, 2] + Kj[1, 2]) / 2)
        Kc = np.array([[f, 0, cx], [0, f, cy], [0, 0, 1.0]])

        def remap(x, K):
            h = np.c_[x, np.ones(len(x))] @ (Kc @ np.linalg.inv(K)).T
            return h[:, :2] / h[:, 2:]
        pi, pj = remap(xi, Ki), remap(xj, Kj)
        Rrel = Rj @ Ri.T
        r = so3_log(Rrel)
        omega = -r
        Rmid = so3_exp(0.5 * r) @ Ri
        Ci, Cj = -Ri.T @ ti, -Rj.T @ tj
        v = Rmid @ (Cj - Ci)
        mid = 0.5 * (pi + pj)
        vel = pj - pi
        # truth check: depth of each point in the middle camera
        Xm = (Xw - 0.5 * (Ci + Cj)) @ Rmid.T
        pf = T.predicted_flow(mid, Xm[:, 2], f, cx, cy, omega, v)
        pf_neg = T.predicted_flow(mid, Xm[:, 2], f, cx, cy, omega, -v)
        proj = lambda R, t: (lambda h: h[:, :2] / h[:, 2:])((Xw @ R.T + t) @ Kc.T)  # noqa: E731
        out.append({
            "id": f"views {i}-{j}", "i": i, "j": j, "p1": pi, "p2": pj, "mid": mid, "vel": vel,
            "f_true": f, "pp": [cx, cy], "omega_true": omega.tolist(), "v_true": v.tolist(),
            "rotation_deg": float(np.degrees(np.linalg.norm(r))),
            "median_flow_px_frame": float(np.median(np.linalg.norm(vel, axis=1))),
            "lateral": float(np.linalg.norm(v[:2]) / np.linalg.norm(v)),
            "check_flow_err_px": float(np.median(np.linalg.norm(pf - vel, axis=1))),
            "check_flow_err_px_neg_v": float(np.median(np.linalg.norm(pf_neg - vel, axis=1))),
            "check_reproj_px": float(np.median(np.r_[
                np.linalg.norm(proj(Ri, ti) - pi, axis=1),
                np.linalg.norm(proj(Rj, tj) - pj, axis=1)])),
            "K_drift": [float(Ki[0, 0]), float(Kj[0, 0]), float(Ki[0, 1]), float(Kj[0, 1])]})
    return out


def oxford_items(data, cache):
    if not os.path.isfile(os.path.join(data, "3D", "house.p3d")):
        raise NoData(f"Oxford Model House data not found in {rel(data)}; "
                     "set FLOWCAL_OXFORD_DATA")
    files = sorted(os.path.join(dp, f) for dp, _, fs in os.walk(data) for f in fs
                   if not f.endswith(".md"))
    key = sha_files(files + [os.path.join(HERE, "tum_truth.py"), os.path.abspath(__file__)],
                    f"oxford v{EXTRACT_VERSION}")
    folder = os.path.join(cache, "flows", "oxford")
    m = load_group(folder, key)
    if m:
        return m["items"], m["meta"]
    log("building the Oxford flows (once; cached)")
    os.makedirs(folder, exist_ok=True)
    items = []
    for p in oxford_pairs(data):
        base = os.path.join(folder, f"v{p['i']}_{p['j']}")
        write_xyuv(base + ".csv", p["mid"], p["vel"],
                   f"Oxford Model House views {p['i']}, {p['j']}: midpoints, difference "
                   f"(px per view step)\nf = {p['f_true']:.6f}, --pp {p['pp'][0]:.6f},"
                   f"{p['pp'][1]:.6f}")
        write_views(base + ".views.csv", p["p1"], p["p2"])
        it = {k: v for k, v in p.items() if k not in ("p1", "p2", "mid", "vel")}
        it.update(csv=base + ".csv", views=base + ".views.csv", n=int(len(p["mid"])),
                  time_unit="view step")
        items.append(it)
    meta = {"data": os.path.basename(os.path.normpath(data)),
            "truth": "given cameras, mapped to one K per pair (f = mean of the two views)"}
    save_group(folder, key, items, meta)
    return items, meta


# ---- synthetic -----------------------------------------------------------------------

def synthetic_items(cache, count, params, name="synthetic", families=None):
    """Scenes of model_error.py, seeds 1..count; `families` [(label, overrides)] makes
    several families of `count` scenes each (ids "label seed")."""
    import model_error as M
    fam = families or [("seed", {})]
    key = sha_files([os.path.join(HERE, "model_error.py")],
                    f"synthetic v{EXTRACT_VERSION} {count} {sorted(params.items())} {fam}")
    folder = os.path.join(cache, "flows", name)
    m = load_group(folder, key)
    if m:
        return m["items"], m["meta"]
    os.makedirs(folder, exist_ok=True)
    items = []
    for label, over, seed in [(lb, ov, sd) for lb, ov in fam for sd in range(1, count + 1)]:
        sc = M.scene(seed, **{**params, **over})
        base = os.path.join(folder, f"{label}{seed:03d}")
        write_xyuv(base + ".csv", sc["mid"], sc["vel"], M.describe(sc))
        write_views(base + ".views.csv", sc["p1"], sc["p2"])
        it = {k: v for k, v in M.truth(sc).items()}
        it.update(id=f"{label} {seed}", csv=base + ".csv", views=base + ".views.csv",
                  n=int(len(sc["mid"])), time_unit="frame")
        items.append(clean(it))
    meta = {"generator": "tools/flow/model_error.py", "params": params, "count": count,
            "families": fam}
    save_group(folder, key, items, meta)
    return items, meta


# ---- solving -------------------------------------------------------------------------

def angle_deg(a, b):
    a, b = np.asarray(a, float), np.asarray(b, float)
    na, nb = np.linalg.norm(a), np.linalg.norm(b)
    if na == 0 or nb == 0 or not (np.isfinite(na) and np.isfinite(nb)):
        return None
    return float(np.degrees(np.arccos(np.clip(a @ b / (na * nb), -1, 1))))


def run_flowcal(item, options):
    """flowcal.solve on the item's flow CSV with the keyword arguments `options`, as a
    record with the fields of the CLI's JSON line (solver.as_record)."""
    fc = flowcal_package()
    t0 = time.perf_counter()
    xy, uv = read_xyuv(item["csv"])
    try:
        out = solver.as_record(fc.solve(xy, uv, item["pp"], **options))
    except (TypeError, ValueError) as e:   # input the package refuses: a result too
        out = {"status": "bad_input", "error": str(e)[:300]}
    out["seconds"] = time.perf_counter() - t0
    return {k: v for k, v in out.items() if not k.startswith("_")}


def run_poselib(item):
    """PoseLib shared-focal relative pose, called as tools/peers/peers.py's run_poselib
    (default RANSAC and bundle options), keeping the pose for the direction of v."""
    import poselib
    p1, p2 = read_views(item["views"])
    t0 = time.perf_counter()
    try:
        img_pair, info = poselib.estimate_shared_focal_relative_pose(
            p1, p2, np.array(item["pp"], float), {}, {})
        f = float(img_pair.camera1.focal())
        R = np.asarray(img_pair.pose.R)
        t = np.asarray(img_pair.pose.t)
        # camera 2's centre in camera 1, turned halfway to camera 2's orientation: the
        # direction of the velocity in the middle frame (flowcal's v convention)
        c = -R.T @ t
        v = so3_exp(0.5 * so3_log(R)) @ c
        ninl = int(info.get("num_inliers", 0)) if isinstance(info, dict) else None
        ok = np.isfinite(f) and f > 0
        out = {"status": "ok" if ok else "failed", "f": f if ok else None,
               "v_dir": (v / np.linalg.norm(v)).tolist() if ok and np.linalg.norm(v) > 0 else None,
               "n_inliers": ninl}
    except Exception as e:  # noqa: BLE001 - a peer failure is a result
        out = {"status": "failed", "f": None, "error": str(e)[:200]}
    out["seconds"] = time.perf_counter() - t0
    return out


def poselib_cached(items, cache):
    """PoseLib per item, cached by the views' content and PoseLib's version."""
    import poselib
    path = os.path.join(cache, "poselib_cache.json")
    try:
        with open(path) as fh:
            store = json.load(fh)
    except (OSError, ValueError):
        store = {}
    out, dirty = [], False
    for it in items:
        k = sha_files([it["views"]], f"poselib {poselib.__version__} pp {it['pp']}")
        if k not in store:
            store[k] = run_poselib(it)
            dirty = True
        out.append(store[k])
    if dirty:
        tmp = path + ".tmp"
        with open(tmp, "w") as fh:
            json.dump(store, fh)
        os.replace(tmp, path)
    return out


def score(item, est):
    """Errors of one answer against the item's truth."""
    f_true = item["f_true"]
    ok = est.get("status") == "ok" and est.get("f") is not None
    e = {"status": est.get("status"), "ok": bool(ok)}
    if not ok:
        for k in ("n_inliers", "model", "error", "stderr"):
            if est.get(k) is not None:
                e[k] = est[k]
        return e
    f = float(est["f"])
    e["f"] = f
    e["f_err"] = abs(f - f_true) / f_true
    e["f_signed_err"] = (f - f_true) / f_true
    fs = est.get("f_sigma")
    e["f_sigma"] = fs
    e["z"] = abs(f - f_true) / fs if fs else None
    if est.get("v_dir") is not None:
        e["v_deg"] = angle_deg(est["v_dir"], item["v_true"])
        e["wrong_basin"] = e["v_deg"] is not None and e["v_deg"] > 90
    if est.get("omega") is not None and item.get("omega_true") is not None:
        ot = np.asarray(item["omega_true"])
        e["omega_err"] = float(np.linalg.norm(np.asarray(est["omega"]) - ot) / np.linalg.norm(ot))
        if est.get("omega_sigma") is not None:
            # each component's error in its sd, the largest; also with the truth's own
            # error in quadrature (the mocap's, where the item knows it)
            d = np.abs(np.asarray(est["omega"]) - ot)
            so = np.asarray(est["omega_sigma"], float)
            st = float(item.get("omega_truth_sd", 0.0))
            e["z_omega"] = float(np.max(d / so))
            e["z_omega_t"] = float(np.max(d / np.sqrt(so ** 2 + st ** 2)))
            if e.get("v_deg") is not None and est.get("v_dir_sigma_deg"):
                sv, vt = float(est["v_dir_sigma_deg"]), float(item.get("v_truth_sd_deg", 0.0))
                e["z_v"] = e["v_deg"] / sv
                e["z_v_t"] = e["v_deg"] / float(np.hypot(sv, vt))
    for k in ("model", "n_inliers", "fdot", "fdot_sigma", "v_dir_sigma_deg", "sigma_px",
              "refine_iterations"):
        if k in est:
            e[k] = est[k]
    return e


def summarize(rows, method):
    n = len(rows)
    sc = [r[method] for r in rows]
    ans = [s for s in sc if s["ok"]]
    fe = [s["f_err"] for s in ans]
    fall = [s["f_err"] if s["ok"] else 1.0 for s in sc]
    zs = [s["z"] for s in ans if s.get("z") is not None]
    med = lambda a: float(np.median(a)) if a else None  # noqa: E731
    statuses = {}
    for s in sc:
        statuses[s["status"]] = statuses.get(s["status"], 0) + 1
    return {"total": n, "answered": len(ans), "median_f_err_answers": med(fe),
            "median_f_err_all": med(fall),
            "within_1sigma": (sum(z <= 1 for z in zs) / len(zs)) if zs else None,
            "within_3sigma": (sum(z <= 3 for z in zs) / len(zs)) if zs else None,
            "with_sigma": len(zs),
            "wrong_basin": sum(bool(s.get("wrong_basin")) for s in ans),
            "median_v_deg": med([s["v_deg"] for s in ans if s.get("v_deg") is not None]),
            "median_ms": med([1000 * s["seconds"] for s in sc if s.get("seconds") is not None]),
            "statuses": statuses}


def summarize_focal(rows):
    """The known-focal method: answers, median omega error and v angle, and the share of
    answers whose sd covers the truth within 3: omega (every component) and v apart, and
    with the truth's own error added in quadrature (the same where the item has none)."""
    sc = [r[FOCAL] for r in rows if FOCAL in r]
    ans = [s for s in sc if s["ok"]]
    med = lambda a: float(np.median(a)) if a else None  # noqa: E731
    share = lambda k: (sum(s[k] <= 3 for s in ans if s.get(k) is not None) /  # noqa: E731
                       max(1, sum(s.get(k) is not None for s in ans))) if ans else None
    return {"total": len(sc), "answered": len(ans),
            "median_omega_err": med([s["omega_err"] for s in ans if "omega_err" in s]),
            "median_v_deg": med([s["v_deg"] for s in ans if s.get("v_deg") is not None]),
            "omega_within_3sigma": share("z_omega"), "v_within_3sigma": share("z_v"),
            "omega_within_3sigma_t": share("z_omega_t"), "v_within_3sigma_t": share("z_v_t")}


def focal_line(g, s):
    return (f"{g:20s} {FOCAL:11s} answered {s['answered']:2d}/{s['total']:<2d}  median |ω err| "
            f"{pct(s['median_omega_err']):>7s}  v {num(s['median_v_deg'], '.1f'):>5s}°  within 3σ: "
            f"ω {pct(s['omega_within_3sigma'], '.0f'):>4s} v {pct(s['v_within_3sigma'], '.0f'):>4s}"
            f"  (with the truth's error: ω {pct(s['omega_within_3sigma_t'], '.0f')} "
            f"v {pct(s['v_within_3sigma_t'], '.0f')})")


def evaluate(groups, jobs=2):
    """groups: {name: items}. Returns {name: {"rows": [...], "summary": {...}}}."""
    tasks = []
    for g, items in groups.items():
        for i, it in enumerate(items):
            for m, opts in FLOWCAL_ARGS.items():
                tasks.append((g, i, m, opts))
    results = {}
    with cf.ThreadPoolExecutor(max_workers=max(1, jobs)) as ex:
        futs = {ex.submit(run_flowcal, groups[g][i],
                          {**opts, "focal": groups[g][i]["f_true"]} if m == FOCAL else opts):
                (g, i, m) for g, i, m, opts in tasks}
        for fu in cf.as_completed(futs):
            results[futs[fu]] = fu.result()
    out = {}
    for g, items in groups.items():
        pl = poselib_cached(items, CACHE_DIR)
        rows = []
        for i, it in enumerate(items):
            row = {"id": it["id"], "n": it["n"], "f_true": it["f_true"]}
            for m in FLOWCAL_ARGS:
                row[m] = score(it, results[(g, i, m)])
                row[m]["seconds"] = results[(g, i, m)]["seconds"]
            row["poselib"] = score(it, pl[i])
            row["poselib"]["seconds"] = pl[i].get("seconds")   # when it was computed (cached)
            for k in ("median_flow_px_frame", "lateral", "rotation_deg", "rs_readout",
                      "check_flow_err_px", "check_flow_err_px_neg_v", "readout", "flow_px"):
                if k in it:
                    row[k] = it[k]
            rows.append(row)
        out[g] = {"rows": rows, "summary": {m: summarize(rows, m) for m in METHODS},
                  "focal_summary": summarize_focal(rows)}
    return out


CACHE_DIR = DEFAULT_CACHE


# ---- report --------------------------------------------------------------------------

def pct(x, spec=".1f"):
    return "—" if x is None else format(100 * x, spec) + "%"


def num(x, spec):
    return "—" if x is None else format(x, spec)


def cell_status(s):
    return "ok" if s["ok"] else f"**{s['status']}**"


def group_md(name, res, meta=None):
    L = [f"### {GROUP_TITLES.get(name, name)}", ""]
    if name == "oxford" and res["rows"] and "check_flow_err_px" in res["rows"][0]:
        L.append("Truth check (flow predicted from the given cameras and 3D points vs the "
                 "measured difference, median px; with -v): " + ", ".join(
                     f"{r['id'].split()[-1]}: {r['check_flow_err_px']:.1f} "
                     f"({r['check_flow_err_px_neg_v']:.0f})" for r in res["rows"]) + ".")
        L.append("")
    hdr = ["flow", "n", "flow px/frame"]
    for m in F_METHODS:
        hdr += [f"{m} status", "\\|f err\\|", "σ_f", "err/σ_f", "v °", "basin"]
    hdr += ["PoseLib \\|f err\\|", "PoseLib v °"]
    L.append("| " + " | ".join(hdr) + " |")
    L.append("|" + "---|" * len(hdr))
    for r in res["rows"]:
        c = [r["id"], str(r["n"]), num(r.get("median_flow_px_frame"), ".1f")]
        for m in F_METHODS:
            s = r[m]
            if s["ok"]:
                c += ["ok" + (f" ({s['model']})" if s.get("model") else ""), pct(s["f_err"]),
                      num(s.get("f_sigma"), ".1f"), num(s.get("z"), ".1f"),
                      num(s.get("v_deg"), ".0f"), "**WRONG**" if s.get("wrong_basin") else ""]
            else:
                inl = s.get("n_inliers")
                c += [f"**{s['status']}**" + (f" ({inl} inl.)" if inl else ""), "—", "—", "—",
                      "—", ""]
        p = r["poselib"]
        c += [pct(p.get("f_err")) if p["ok"] else f"**{p['status']}**",
              num(p.get("v_deg"), ".0f") + (" WRONG" if p.get("wrong_basin") else "")]
        L.append("| " + " | ".join(c) + " |")
    L.append("")
    L.append("| method | answered | median \\|f err\\| (answers) | median (all, failure = 100%) "
             "| within 1σ_f | within 3σ_f | wrong basin | median v ° | ms / solve | statuses |")
    L.append("|---|---|---|---|---|---|---|---|---|---|")
    for m in METHODS:
        s = res["summary"][m]
        L.append(f"| {m} | {s['answered']}/{s['total']} | {pct(s['median_f_err_answers'])} | "
                 f"{pct(s['median_f_err_all'])} | {pct(s['within_1sigma'], '.0f')} | "
                 f"{pct(s['within_3sigma'], '.0f')} | {s['wrong_basin']} | "
                 f"{num(s['median_v_deg'], '.1f')} | {num(s.get('median_ms'), '.0f')} | "
                 + ", ".join(f"{k} {v}" for k, v in sorted(s["statuses"].items())) + " |")
    L.append("")
    if res["rows"] and FOCAL in res["rows"][0]:
        L.append("Known focal length (`--focal` the truth's f): ω's largest component error "
                 "and v's angle in their sd (z), and with the truth's own error added (z_t)")
        L.append("")
        L.append("| flow | status | \\|ω err\\| | z ω | z_t ω | v ° | z v | z_t v |")
        L.append("|---|---|---|---|---|---|---|---|")
        for r in res["rows"]:
            s = r[FOCAL]
            if s["ok"]:
                L.append(f"| {r['id']} | ok | {pct(s.get('omega_err'))} | "
                         f"{num(s.get('z_omega'), '.1f')} | {num(s.get('z_omega_t'), '.1f')} | "
                         f"{num(s.get('v_deg'), '.1f')} | {num(s.get('z_v'), '.1f')} | "
                         f"{num(s.get('z_v_t'), '.1f')} |")
            else:
                L.append(f"| {r['id']} | **{s['status']}** | — | — | — | — | — | — |")
        L.append("")
        L.append(focal_line("summary:", res["focal_summary"]))
        L.append("")
    return "\n".join(L)


def summary_line(g, m, s):
    return (f"{g:20s} {m:11s} answered {s['answered']:2d}/{s['total']:<2d}  median |f err| "
            f"{pct(s['median_f_err_answers']):>7s} (answers) {pct(s['median_f_err_all']):>7s} "
            f"(all)  1σ {pct(s['within_1sigma'], '.0f'):>4s}  3σ "
            f"{pct(s['within_3sigma'], '.0f'):>4s}  wrong basin {s['wrong_basin']}")


# ---- compare -------------------------------------------------------------------------

SUMMARY_KEYS = (("answered", "answered", "d"),
                ("median_f_err_answers", "median \\|f err\\| (answers)", "%"),
                ("median_f_err_all", "median (all)", "%"), ("within_1sigma", "within 1σ_f", "%"),
                ("within_3sigma", "within 3σ_f", "%"), ("wrong_basin", "wrong basin", "d"),
                ("median_ms", "median ms / solve", "ms"))


def compare_md(old, new):
    L = [f"## Change: {old.get('library', '?')} ({old.get('date', '?')}) → "
         f"{new.get('library', '?')} ({new.get('date', '?')})", ""]
    for g in old.get("groups", {}):
        if g not in new["groups"]:
            L.append(f"**{g}: in the old file, not in the new one** "
                     f"({new.get('skipped', {}).get(g, 'not run')})")
            L.append("")
    for g in new["groups"]:
        if g not in old.get("groups", {}):
            L.append(f"{g}: not in the old file")
            L.append("")
            continue
        go, gn = old["groups"][g], new["groups"][g]
        L.append(f"### {GROUP_TITLES.get(g, g)}")
        L.append("")
        L.append("| method | " + " | ".join(k[1] for k in SUMMARY_KEYS) + " |")
        L.append("|---|" + "---|" * len(SUMMARY_KEYS))
        for m in METHODS:
            if m not in go["summary"] or m not in gn["summary"]:
                continue
            so, sn = go["summary"][m], gn["summary"][m]
            cells = []
            for k, _, kind in SUMMARY_KEYS:
                a, b = so.get(k), sn.get(k)
                if kind == "ms":   # PoseLib's is from its cache: no change to show
                    txt = num(b, ".0f") if m == "poselib" else f"{num(a, '.0f')} → {num(b, '.0f')}"
                    cells.append(txt)
                    continue
                if kind == "d":
                    same = a == b
                    txt = f"{b}" if same else f"{a} → {b}"
                else:
                    same = pct(a) == pct(b)
                    txt = pct(b) if same else f"{pct(a)} → {pct(b)}"
                if a is not None and b is not None and not same:
                    d = b - a
                    txt += f" ({d:+d})" if kind == "d" else f" ({100 * d:+.1f})"
                cells.append(txt)
            L.append(f"| {m} | " + " | ".join(cells) + " |")
        L.append("")
        # per flow: what changed
        oldrows = {r["id"]: r for r in go["rows"]}
        ch = []
        for r in gn["rows"]:
            o = oldrows.get(r["id"])
            if o is None:
                continue
            for m in FLOWCAL_ARGS:
                if m not in r:
                    continue
                a, b = o.get(m, {}), r[m]
                da = a.get("f_err") if a.get("ok") else None
                db = b.get("f_err") if b.get("ok") else None
                diff = (a.get("status") != b.get("status")
                        or (da is not None and db is not None and abs(db - da) > 0.01)
                        or bool(a.get("wrong_basin")) != bool(b.get("wrong_basin")))
                if diff:
                    fmt = lambda s, e: (f"{s.get('status')}" + (f" {pct(e)}" if e is not None else "")  # noqa: E731
                                        + (" WRONG basin" if s.get("wrong_basin") else ""))
                    ch.append(f"| {r['id']} | {m} | {fmt(a, da)} | {fmt(b, db)} |")
        if ch:
            L.append("| flow | method | old | new |")
            L.append("|---|---|---|---|")
            L.extend(ch)
        else:
            L.append("No flow changed by more than 1 point of |f err|, in status or in basin.")
        L.append("")
    return "\n".join(L)


# ---- main ----------------------------------------------------------------------------

def main(argv=None):
    global CACHE_DIR
    import signal
    if hasattr(signal, "SIGPIPE"):
        signal.signal(signal.SIGPIPE, signal.SIG_DFL)   # `realbench.py | head` is fine
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter,
                                 epilog=__doc__)
    ap.add_argument("--library", metavar="TEXT", help="what the installed flowcal package "
                    "was built from, for the report (default: HEAD and whether src/ or "
                    "include/ are modified)")
    ap.add_argument("--cache", default=DEFAULT_CACHE, help="flows, PoseLib answers "
                    "(default build-realbench/ in the repository)")
    ap.add_argument("--tum", default=os.environ.get("FLOWCAL_TUM_DATA", DEFAULT_TUM),
                    help="TUM fr1/desk folder (default $FLOWCAL_TUM_DATA or "
                         "../shared/data/tum-fr1-desk)")
    ap.add_argument("--oxford", default=os.environ.get("FLOWCAL_OXFORD_DATA", DEFAULT_OXFORD),
                    help="Oxford Model House folder (default $FLOWCAL_OXFORD_DATA or "
                         "../shared/data/oxford-house)")
    ap.add_argument("--groups", default=",".join(ALL_GROUPS),
                    help="comma list of %s (default all)" % ", ".join(ALL_GROUPS))
    ap.add_argument("--synthetic-count", type=int, default=40,
                    help="synthetic scenes (seeds 1..N; default %(default)s)")
    ap.add_argument("--synthetic", action="append", default=[], metavar="KEY=VALUE",
                    help="override a model_error.py parameter (repeatable; VALUE is a "
                         "number or LO,HI), e.g. --synthetic readout=0 --synthetic corr_px=0")
    ap.add_argument("--jobs", "-j", type=int, default=2, help="parallel solves (default 2)")
    ap.add_argument("--json", metavar="OUT.json", help="write every number here")
    ap.add_argument("--compare", metavar="OLD.json", help="print the change from OLD.json")
    ap.add_argument("--new", metavar="NEW.json", help="with --compare: compare OLD with this "
                    "file instead of running")
    ap.add_argument("--quiet", "-q", action="store_true", help="summary lines only")
    a = ap.parse_args(argv)
    if a.new:
        if not a.compare:
            ap.error("--new needs --compare OLD.json")
        with open(a.compare) as fh:
            old = json.load(fh)
        with open(a.new) as fh:
            new = json.load(fh)
        print(compare_md(old, new))
        return 0
    t_start = time.perf_counter()
    CACHE_DIR = os.path.abspath(a.cache)
    os.makedirs(CACHE_DIR, exist_ok=True)
    # one run at a time per cache (its files are shared)
    import fcntl
    lock = open(os.path.join(CACHE_DIR, "lock"), "w")
    try:
        fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        log(f"another realbench run holds {rel(CACHE_DIR)}/lock; waiting")
        fcntl.flock(lock, fcntl.LOCK_EX)
    wanted = [g.strip() for g in a.groups.split(",") if g.strip()]
    bad = [g for g in wanted if g not in ALL_GROUPS]
    if bad:
        ap.error(f"unknown group(s) {bad}; choose from {ALL_GROUPS}")
    try:
        fc = flowcal_package()
        groups, metas, skipped = {}, {}, {}
        if "tum" in wanted or "tum-rs" in wanted:
            try:
                it, me = tum_items(a.tum, CACHE_DIR)
                for g in ("tum", "tum-rs"):
                    if g in wanted:
                        groups[g], metas[g] = it[g], me[g]
            except NoData as e:
                log(f"SKIPPED tum, tum-rs: {e}")
                skipped.update({g: str(e) for g in ("tum", "tum-rs") if g in wanted})
        if "oxford" in wanted:
            try:
                groups["oxford"], metas["oxford"] = oxford_items(a.oxford, CACHE_DIR)
            except NoData as e:
                log(f"SKIPPED oxford: {e}")
                skipped["oxford"] = str(e)
        if any(g.startswith("synthetic") for g in wanted):
            import model_error as M
            params = dict(M.DEFAULTS)
            for kv in a.synthetic:
                k, _, v = kv.partition("=")
                if k not in M.DEFAULTS or not v:
                    raise BenchError(f"--synthetic {kv}: parameters are {', '.join(M.DEFAULTS)}")
                vals = [float(x) for x in v.split(",")]
                params[k] = vals[0] if len(vals) == 1 else tuple(vals)
                if k in ("n", "width", "height"):
                    params[k] = int(vals[0])
            params = {k: list(v) if isinstance(v, tuple) else v for k, v in params.items()}
            if "synthetic" in wanted:
                groups["synthetic"], metas["synthetic"] = synthetic_items(
                    CACHE_DIR, a.synthetic_count, params)
            if "synthetic-control" in wanted:
                groups["synthetic-control"], metas["synthetic-control"] = synthetic_items(
                    CACHE_DIR, a.synthetic_count, {**params, **CONTROL}, "synthetic-control")
            if "synthetic-degenerate" in wanted:
                groups["synthetic-degenerate"], metas["synthetic-degenerate"] = synthetic_items(
                    CACHE_DIR, DEGENERATE_COUNT, params, "synthetic-degenerate", DEGENERATE)
    except BenchError as e:
        log(f"error: {e}")
        return 2
    except Exception as e:  # the extractors' own errors (flowcal.video.FlowError, ...)
        log(f"error while building the flows: {type(e).__name__}: {e}")
        return 2
    t_flows = time.perf_counter() - t_start
    res = evaluate(groups, a.jobs)
    if "tum" in res and "oxford" in res:
        rows = res["tum"]["rows"] + res["oxford"]["rows"]
        combined = {m: summarize(rows, m) for m in METHODS}
    else:
        combined = None
    t_total = time.perf_counter() - t_start
    import poselib
    import cv2
    doc = {"tool": "tools/flow/realbench.py", "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
           "library": solver.library_version(a.library),
           "flowcal": f"Python package flowcal {fc.__version__}", "poselib": poselib.__version__,
           "opencv": cv2.__version__, "numpy": np.__version__,
           "methods": {**{m: "flowcal.solve(points, flows, (cx, cy)"
                          + "".join(f", {k}={v!r}" for k, v in x.items()) + ")"
                          for m, x in FLOWCAL_ARGS.items()},
                                                "poselib": "estimate_shared_focal_relative_pose, default options"},
           "seconds": {"flows": round(t_flows, 1),
                       "total": round(t_total, 1)},
           "groups": {g: {"title": GROUP_TITLES[g], "meta": metas[g], **res[g]} for g in res},
           "real_plain_summary": combined, "skipped": skipped}
    doc = clean(doc)
    if not a.quiet:
        print(f"# realbench: flowcal {doc['library']} vs PoseLib {doc['poselib']} "
              f"({doc['date']})\n")
        for g in res:
            print(group_md(g, res[g], metas[g]))
    print("Summary (median |f err| over the answers, over all with failures = 100%; "
          "share of answers within 1 and 3 f_sigma; wrong basin = v more than 90° off):")
    for g in res:
        for m in METHODS:
            print(summary_line(g, m, res[g]["summary"][m]))
        if res[g]["focal_summary"]["total"]:
            print(focal_line(g, res[g]["focal_summary"]))
    if combined:
        for m in METHODS:
            print(summary_line("real", m, combined[m]))
        print("(real = tum + oxford: every real flow without rolling-shutter correction)")
    for g, why in skipped.items():
        print(f"{g:20s} SKIPPED: {why}")
    print(f"({t_total:.1f} s: flows {t_flows:.1f} s, solves {t_total - t_flows:.1f} s)")
    if a.json:
        with open(a.json, "w") as fh:
            json.dump(doc, fh, indent=1)
            fh.write("\n")
        log(f"wrote {a.json}")
    if a.compare:
        with open(a.compare) as fh:
            old = json.load(fh)
        print()
        print(compare_md(old, doc))
    return 0


if __name__ == "__main__":
    sys.exit(main())
