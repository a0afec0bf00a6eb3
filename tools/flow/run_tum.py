#!/usr/bin/env python3
# SPDX-License-Identifier: BSD-3-Clause
"""Regenerate the TUM fr1/desk evaluation of flowcal: flows, solves, truth, table, plots.

    python3 tools/flow/run_tum.py                      # everything, defaults below
    python3 tools/flow/run_tum.py --no-plots --no-diagnostics

For every frame k and step s (s = 1, 2, 3 where frames k-s and k+s exist):
  1. flow at frame k (flowcal.video.flow_at: corners, LK +-s frames with the
     forward-backward check, undistortion to square pixels, three-point derivative
     on the real time stamps; u, v in px/s), written to WORK/flow_k<K>_s<S>.csv;
  2. flowcal.solve (the Python package) with the library's defaults (the "primary"
     configuration), plus the comparison configurations of CONFIGS;
  3. truth at t_k - 0.010 s (the colour time stamps are ~10 ms late): f = fx,
     omega and v from the mocap trajectory by +-5 ms central differences
     (tum_truth.Trajectory.velocity), and a "window-matched" truth, the same
     three-point derivative as the flow applied to the poses at t_{k-s}, t_k, t_{k+s}
     (tum_truth.window_truth);
  4. a check of the conventions and of the tracks: the flow predicted from the truth
     and the Kinect depth of each tracked point against the measured flow, and the
     tracked points at frame k+s against their projection by the true poses;
  5. the focal lengths of successive frames fused into one by flowcal.Fusion (the
     library's flowcal_fusion_add(): Kalman filter, 3-sigma gate, challenger restart),
     per step s over k, and with one flow field per frame k (its largest s, so that no
     frame is counted twice), for every configuration and both flows;
  6. the peer on the same correspondences (poselib_column): PoseLib's shared-focal
     solver on the two views of each flow, the tracks at frames k-s and k+s
     (RS-corrected the same way for the RS flows), through realbench.py's run_poselib
     and its cache (WORK/poselib_cache.json). Optional: without `import poselib` the
     page says so and has no PoseLib column.
Outputs: docs/tum_results.md (tables and discussion; the discussion text is kept
between the markers and only the tables are regenerated), docs/tum_results.json
(every number; tests/real reads its bounds from the test file, not from here),
docs/img/*.png.

flowcal is the Python package with its video extra (pip install './tools/python[video]'):
a snapshot of src/ and of its own modules when it was installed, so install it again
after changing them. The page says which sources it was built from
(solver.library_version).
"""

from __future__ import annotations

import argparse
import copy
import json
import os
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, HERE)

import flowio  # noqa: E402
import tum_truth as T  # noqa: E402
from solver import flowcal_package, flowcal_video, fuse, library_version, solve  # noqa: E402

E = flowcal_video()

DEFAULT_DATA = os.path.join(REPO, "..", "shared", "data", "tum-fr1-desk")
DEFAULT_CALIB = os.path.join(HERE, "calib", "tum_fr1_rgb.yaml")
TIME_OFFSET = T.TIME_OFFSET
STEPS = (1, 2, 3)

# Configurations evaluated: keyword arguments of flowcal.solve (the names are those of
# the CLI's flags). "default" is the primary one (the library's defaults: IRLS-Sampson
# after LMedS); the others show what limits it. "kappa" sets noise_ratio to
# sigma(u)/sigma(x) = sqrt(2) / (t_{k+s} - t_{k-s}) 1/s, the ratio the three-point
# difference gives for independent position noise.
CONFIGS = {
    "default": {},
    # the plain fit of every sample with the zooming model: no LMedS and no model choice,
    # so tests/real can hold it frame by frame
    "no-robust": {"robust": False, "model": "free"},
    "kappa": {"noise_ratio": "KAPPA"},
    "no-robust+kappa": {"robust": False, "noise_ratio": "KAPPA", "model": "free"},
    # TUM's focal length is constant: f unknown, fdot = 0 (FLOWCAL_MODEL_FIXED_FOCAL)
    "fixed-focal": {"model": "fixed_focal"},
    # ego-motion with the calibration's f (FLOWCAL_MODEL_KNOWN_FOCAL)
    "focal": {"model": "known_focal", "focal": "F_TRUE"},
}
PER_FRAME = ("default", "no-robust", "fixed-focal")   # configurations with per-frame tables
FUSE_CONFIGS = ("default", "fixed-focal", "no-robust")
FUSION_TARGET = 0.03   # the fused focal length's target: within 3% of the calibration
PRIMARY = "default"
RS_READOUT = 0.020   # s: Kinect v1 RGB readout that best explains the truth (diagnostics D3)


def fusion_sets(res):
    """The frame sequences fused: per step s (every k, in time order), and one flow field
    per frame k (the largest s there is for that k, so no frame is used twice)."""
    rows = sorted(res["rows"], key=lambda r: (r["k"], r["s"]))
    sets = {f"s = {s}": [r for r in rows if r["s"] == s] for s in sorted({r["s"] for r in rows})}
    best = {}
    for r in rows:
        if r["k"] not in best or r["s"] > best[r["k"]]["s"]:
            best[r["k"]] = r
    sets["per frame (largest s)"] = [best[k] for k in sorted(best)]
    return sets


def fusion(res, configs=FUSE_CONFIGS, drift=None, gate=None):
    """Fused f per configuration and frame set; errors against f_true."""
    out = []
    f_true = res["f_true"]
    for c in configs:
        if c not in res["configs"]:
            continue
        for name, rows in fusion_sets(res).items():
            sol = [r["solves"][c] for r in rows]
            fu = fuse(sol, drift, gate)
            # the same frames in reverse order: the filter's answer should not depend on it
            rev = fuse(sol[::-1], drift, gate)
            okf = [o["f"] for o in sol if o["status"] == "ok"]
            e = {"config": c, "set": name, "frames_in": [[r["k"], r["s"]] for r in rows],
                 "statuses": [o["status"] for o in sol], "fuse": fu, "fuse_reversed": rev,
                 "median_f_ok": float(np.median(okf)) if okf else None}
            if fu["status"] == "ok":
                e["f_rel"] = (fu["f"] - f_true) / f_true
                e["z"] = (fu["f"] - f_true) / fu["f_sigma"] if fu["f_sigma"] else None
                e["target_met"] = abs(e["f_rel"]) <= FUSION_TARGET
            if rev["status"] == "ok":
                e["f_rel_reversed"] = (rev["f"] - f_true) / f_true
            if okf:
                e["median_f_ok_rel"] = (e["median_f_ok"] - f_true) / f_true
            out.append(e)
    return out


def flow_and_views(seq, cal, k, s, rs_readout, height):
    """The flow at frame k (flowcal.video.flow_at, rolling-shutter corrected when
    rs_readout) and the two views of the same tracks for a two-view peer (frames k-s
    and k+s), referred to their own mid-row instants as realbench's tum-rs group does
    (realbench.rs_correct_views): the same correspondences for flowcal and PoseLib."""
    ff = E.flow_at(seq, cal, k, s)
    p1, p2 = ff.track[k - s], ff.track[k + s]
    if rs_readout:
        import realbench as RB
        ff0, ff = ff, copy.copy(ff)
        ff._times, ff._uv0 = seq.times, ff0.uv
        E.rolling_shutter_correct(ff, rs_readout, height)   # = flow_at(..., rs_readout)
        p1, p2 = (RB.rs_correct_views(ff, rs_readout, height, j) for j in (k - s, k + s))
    return ff, (p1, p2)


def poselib_column(res, cache):
    """PoseLib's answer per row (row["poselib"]: realbench.score against f_true and the
    window-matched v), from the row's two views; res["poselib"] is PoseLib's version, or
    None with res["poselib_missing"] when `import poselib` fails (the column is omitted)."""
    try:
        import poselib
    except ImportError as e:
        res["poselib"], res["poselib_missing"] = None, str(e)
        return res
    import realbench as RB
    os.makedirs(cache, exist_ok=True)
    items = []
    for r in res["rows"]:
        path = os.path.join(cache, f"flow_k{r['k']:03d}_s{r['s']}.views.csv")
        RB.write_views(path, *r["_views"])
        items.append({"views": path, "pp": list(res["pp"]), "f_true": r["f_true"],
                      "v_true": r["v_win"]})
    for r, it, est in zip(res["rows"], items, RB.poselib_cached(items, cache)):
        r["poselib"] = RB.score(it, est)
        r["views"] = it["views"]
    res["poselib"] = poselib.__version__
    return res


def poselib_summary(res):
    """Per s and over all: answered, median |f err| over the answers and over all the
    flows (a failure counts as 100%, as realbench's median_f_err_all)."""
    out = {}
    for s in sorted({r["s"] for r in res["rows"]}) + ["all"]:
        sc = [r["poselib"] for r in res["rows"] if s == "all" or r["s"] == s]
        fe = [p["f_err"] for p in sc if p["ok"]]
        out[str(s)] = {"frames": len(sc), "ok": len(fe),
                       "median_abs_f_rel": float(np.median(fe)) if fe else None,
                       "median_abs_f_rel_all": float(np.median([p["f_err"] if p["ok"] else 1.0
                                                                for p in sc]))}
    return out


def errors(est: dict, f_true, omega, v):
    if est.get("status") != "ok":
        return {}
    om = np.array(est["omega"])
    vd = np.array(est["v_dir"])
    vt = v / np.linalg.norm(v)
    return {
        "f_rel": (est["f"] - f_true) / f_true,
        "omega_rel": float(np.linalg.norm(om - omega) / np.linalg.norm(omega)),
        "v_deg": float(np.degrees(np.arccos(np.clip(vd @ vt, -1, 1)))),
    }


def depth_files(data):
    d = os.path.join(data, "depth")
    names = sorted(f for f in os.listdir(d) if f.endswith(".png"))
    return np.array([float(os.path.splitext(f)[0]) for f in names]), [os.path.join(d, f) for f in names]


def evaluate(data=DEFAULT_DATA, calib=DEFAULT_CALIB, work=os.path.join(REPO, "build-tum", "flows"),
             steps=STEPS, configs=None, offset=TIME_OFFSET, progress=True, rs_readout=0.0,
             library=None):
    """Runs the whole evaluation; returns a dict (also what goes to the JSON). The flow
    of each (k, s) is written to WORK/flow_k<K>_s<S>.csv, the input of `flowcal solve`."""
    import cv2
    configs = CONFIGS if configs is None else configs
    fc = flowcal_package()
    os.makedirs(work, exist_ok=True)
    index = os.path.join(data, "rgb.txt")
    seq = E.open_index(index, quiet=True) if os.path.isfile(index) else \
        E.open_images(os.path.join(data, "rgb"))
    cal = E.load_camera(calib)
    traj = T.Trajectory(os.path.join(data, "groundtruth.txt"))
    dtimes, dpaths = depth_files(data)
    jobs = [(k, s) for s in steps for k in range(s, len(seq) - s)]
    bar = E.Progress(len(jobs), "flows", enabled=progress)
    height = seq.gray(0).shape[0]
    rows = []
    for k, s in jobs:
        ff, views = flow_and_views(seq, cal, k, s, rs_readout, height)
        csv = os.path.join(work, f"flow_k{k:03d}_s{s}.csv")
        E.write_csv(ff, csv, cal)
        span = seq.times[k + s] - seq.times[k - s]
        kappa = np.sqrt(2) / span
        f_true = cal.fx
        om5, v5 = traj.velocity(ff.t - offset, 0.005)
        omw, vw = T.window_truth(traj, seq.times, k, s, offset)
        row = {"k": k, "s": s, "t": ff.t, "detected": ff.detected, "n": len(ff.xy),
               "dt_frame": float(np.mean(np.diff(seq.times[k - s:k + s + 1]))),
               "csv": csv, "kappa": kappa, "f_true": f_true,
               "omega_true": om5.tolist(), "v_true": v5.tolist(),
               "omega_win": omw.tolist(), "v_win": vw.tolist(),
               "median_flow_px_s": float(np.median(np.linalg.norm(ff.uv, axis=1))),
               "median_fb_px": float(np.median(ff.fb)), "solves": {},
               # how far the true motion is from flowcal's degenerate cases (§5):
               # v1 w1 + v2 w2 = 0 (cos = 0), v1 = v2 = 0 (lateral = 0), v3 = 0
               "cos_v12_w12": float((vw[:2] @ omw[:2]) / (np.linalg.norm(vw[:2]) * np.linalg.norm(omw[:2]))),
               "lateral": float(np.linalg.norm(vw[:2]) / np.linalg.norm(vw))}
        for name, opts in configs.items():
            opts = {key: (kappa if val == "KAPPA" else f_true if val == "F_TRUE" else val)
                    for key, val in opts.items()}
            est = solve(ff.xy, ff.uv, cal, opts)
            est["f_true"] = f_true
            est["err"] = errors(est, f_true, om5, v5)
            est["err_win"] = errors(est, f_true, omw, vw)
            row["solves"][name] = est
        # conventions / tracking check against the Kinect depth
        j = int(np.argmin(np.abs(dtimes - ff.t)))
        dimg = cv2.imread(dpaths[j], cv2.IMREAD_UNCHANGED)
        if dimg is None:
            raise E.FlowError(f"cannot read depth image {dpaths[j]}")
        Z = T.depth_at(dimg, ff.raw)
        ok = np.isfinite(Z)
        dtf = row["dt_frame"]
        chk = {"n_depth": int(ok.sum()), "depth_dt": float(dtimes[j] - ff.t)}
        for tag, (om, v) in (("5ms", (om5, v5)), ("win", (omw, vw))):
            pf = T.predicted_flow(ff.xy[ok], Z[ok], cal.fx, cal.cx, cal.cy, om, v)
            e = np.linalg.norm(pf - ff.uv[ok], axis=1) * dtf
            chk[f"flow_err_px_frame_{tag}"] = float(np.median(e))
            chk[f"flow_err90_px_frame_{tag}"] = float(np.percentile(e, 90))
        pa, pb = traj.pose(ff.t - offset), traj.pose(seq.times[k + s] - offset)
        pr = T.project_with_poses(ff.xy[ok], Z[ok], cal.fx, cal.cx, cal.cy, pa, pb)
        chk["proj_err_px"] = float(np.median(np.linalg.norm(pr - ff.track[k + s][ok], axis=1)))
        # the same with the signs of omega / v flipped: shows the check can tell
        for tag, (om, v) in (("neg_omega", (-om5, v5)), ("neg_v", (om5, -v5))):
            pf = T.predicted_flow(ff.xy[ok], Z[ok], cal.fx, cal.cx, cal.cy, om, v)
            chk[f"flow_err_px_frame_{tag}"] = float(np.median(np.linalg.norm(pf - ff.uv[ok], axis=1)) * dtf)
        row["check"] = chk
        row["_depth"] = Z
        row["_ff"] = ff
        row["_views"] = views
        rows.append(row)
        bar.step()
    bar.close()
    return {"data": os.path.abspath(data), "calib": os.path.abspath(calib),
            "flowcal": f"Python package flowcal {fc.__version__}",
            "offset_s": offset, "f_true": cal.fx, "pp": [cal.cx, cal.cy], "rows": rows,
            "configs": {k: v for k, v in configs.items()}, "primary": PRIMARY,
            "rs_readout": rs_readout, "library": library_version(library),
            "_seq": seq, "_cal": cal}


def summary(res, config):
    out = {}
    for s in sorted({r["s"] for r in res["rows"]}) + ["all"]:
        rs = [r for r in res["rows"] if s == "all" or r["s"] == s]
        ok = [r["solves"][config] for r in rs if r["solves"][config]["status"] == "ok"]
        fe = [abs(o["err"]["f_rel"]) for o in ok]
        oe = [o["err"]["omega_rel"] for o in ok]
        oew = [o["err_win"]["omega_rel"] for o in ok]
        ve = [o["err"]["v_deg"] for o in ok]
        # |f - f_true| <= 3 f_sigma: are the library's error bars honest?
        cov = [abs(o["f"] - o["f_true"]) <= 3 * o["f_sigma"] for o in ok if o.get("f_sigma")]
        vew = [o["err_win"]["v_deg"] for o in ok]
        med = lambda a: float(np.median(a)) if a else None  # noqa: E731
        out[str(s)] = {"frames": len(rs), "ok": len(ok), "median_abs_f_rel": med(fe),
                       "median_omega_rel": med(oe), "median_omega_rel_win": med(oew),
                       "median_v_deg": med(ve), "median_v_deg_win": med(vew),
                       "median_sigma_px": med([o["sigma_px"] for o in ok if o["sigma_px"]]),
                       "median_f_sigma_rel": med([o["f_sigma"] / o["f"] for o in ok if o.get("f_sigma")]),
                       "within_3_f_sigma": int(sum(cov)), "with_f_sigma": len(cov),
                       "statuses": sorted({r["solves"][config]["status"] for r in rs})}
    return out


def summary_all_flows(res, config):
    """Median |f err| over all the flows, a status other than ok counting as 100%."""
    return float(np.median([abs(r["solves"][config]["err"]["f_rel"])
                            if r["solves"][config]["status"] == "ok" else 1.0 for r in res["rows"]]))


# ---- report ------------------------------------------------------------------------

def _fmt(x, spec):
    return "—" if x is None else format(x, spec)


def _pct(x, spec=".1f"):
    return "—" if x is None else format(x * 100, spec) + "%"


def tables_md(res, per_frame=None, check=True) -> str:
    """Summary over every configuration, per-frame tables for per_frame (default all)."""
    L = []
    rs = res.get("rs_readout", 0.0)
    L.append(f"Flows {'with the rolling-shutter correction, readout %g s' % rs if rs else 'without rolling-shutter correction'}. ")
    L.append(f"Generated by `python3 tools/flow/run_tum.py` on {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}. "
             f"Truth at t − {res['offset_s'] * 1000:.0f} ms; f_true = fx = {res['f_true']:.3f} px; "
             f"`--pp {res['pp'][0]:.6f},{res['pp'][1]:.6f}`; flow in px/s, so ω is in rad/s. "
             f"Library: {res.get('library', 'unknown')} ({res['flowcal']}).\n")
    L.append("### Summary per configuration (medians over the frames with status ok)\n")
    L.append("σ_f is the library's standard deviation of f (`f_sigma`); \"within 3σ_f\" counts the ok "
             "frames with |f − f_true| ≤ 3 σ_f (error bars that are honest would give nearly all).\n")
    L.append("| config | s | ok / frames | \\|f err\\| | σ_f / f | within 3σ_f | ω err (±5 ms) | ω err (window) | v angle ° (±5 ms) | v angle ° (window) | σ (px) | statuses |")
    L.append("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for c in res["configs"]:
        sm = summary(res, c)
        for s, d in sm.items():
            L.append(f"| {c} | {s} | {d['ok']} / {d['frames']} | {_pct(d['median_abs_f_rel'])} | "
                     f"{_pct(d['median_f_sigma_rel'])} | {d['within_3_f_sigma']} / {d['with_f_sigma']} | "
                     f"{_pct(d['median_omega_rel'], '.0f')} | "
                     f"{_pct(d['median_omega_rel_win'], '.0f')} | "
                     f"{_fmt(d['median_v_deg'], '.0f')} | {_fmt(d['median_v_deg_win'], '.0f')} | "
                     f"{_fmt(d['median_sigma_px'], '.2f')} | {', '.join(d['statuses'])} |")
    pl = res.get("poselib") is not None and all("poselib" in r for r in res["rows"])
    if pl:
        for s, d in poselib_summary(res).items():
            L.append(f"| **PoseLib** | {s} | {d['ok']} / {d['frames']} | {_pct(d['median_abs_f_rel'])} | "
                     + " | ".join(["—"] * 7) + " | — |")
    L.append("")
    if pl:
        d = poselib_summary(res)["all"]
        med_all = {c: summary_all_flows(res, c) for c in ("default", "fixed-focal") if c in res["configs"]}
        L.append(f"PoseLib {res['poselib']}: `estimate_shared_focal_relative_pose` (default RANSAC and "
                 "bundle options, principal point given) on the same correspondences, the tracks of each "
                 "flow at frames k − s and k + s"
                 + (" referred to their mid-row instants like the flow" if rs else "")
                 + " (tools/flow/realbench.py's run_poselib); its f error is in the \"PoseLib f err\" "
                 f"column of the per-frame tables. Median |f err| over all {d['frames']} flows, a failure "
                 "counting as 100%: "
                 + ", ".join(f"`{c}` {_pct(v)}" for c, v in med_all.items())
                 + f", PoseLib {_pct(d['median_abs_f_rel_all'])}.\n")
    elif res.get("poselib_missing"):
        L.append(f"PoseLib column omitted: `import poselib` failed ({res['poselib_missing']}).\n")
    for c in (per_frame or res["configs"]):
        L.append(f"### Per frame, configuration `{c}`"
                 + (" (primary: the library's defaults)" if c == res["primary"] else "")
                 + "\n")
        L.append("| k | s | t − t₀ (ms) | status | n | inliers | σ (px) | f (px) | σ_f (px) | f err | "
                 + ("PoseLib f err | " if pl else "") + "err / σ_f | ḟ (px/s) | "
                 "ω est (rad/s) | ω true (rad/s) | ω err | ω err win | v angle | v angle win | cos(v₁₂, ω₁₂) | \\|v₁₂\\|/\\|v\\| |")
        L.append("|---" * (21 if pl else 20) + "|")
        t0 = res["rows"][0]["t"] - res["rows"][0]["k"] * res["rows"][0]["dt_frame"]
        for r in res["rows"]:
            o = r["solves"][c]
            e, ew = o["err"], o["err_win"]
            om_true = "(" + ", ".join(f"{x:.2f}" for x in r["omega_true"]) + ")"
            pcell = ""
            if pl:
                p = r["poselib"]
                pcell = (f"{p['f_signed_err'] * 100:+.1f}% | " if p["ok"] else f"**{p['status']}** | ")
            if o["status"] == "ok":
                om_est = "(" + ", ".join(f"{x:.2f}" for x in o["omega"]) + ")"
                L.append(f"| {r['k']} | {r['s']} | {(r['t'] - t0) * 1000:.0f} | ok | {o['n']} | {o['n_inliers']} | "
                         f"{_fmt(o['sigma_px'] or None, '.2f')} | {o['f']:.1f} | {_fmt(o.get('f_sigma'), '.1f')} | "
                         f"{e['f_rel'] * 100:+.1f}% | {pcell}"
                         f"{_fmt(o.get('f_sigma') and (o['f'] - r['f_true']) / o['f_sigma'], '+.1f')} | {o['fdot']:.0f} | "
                         f"{om_est} | {om_true} | {e['omega_rel'] * 100:.0f}% | {ew['omega_rel'] * 100:.0f}% | "
                         f"{e['v_deg']:.0f}° | {ew['v_deg']:.0f}° | {r['cos_v12_w12']:.2f} | {r['lateral']:.2f} |")
            else:
                L.append(f"| {r['k']} | {r['s']} | {(r['t'] - t0) * 1000:.0f} | **{o['status']}** | {o['n']} | "
                         f"{o['n_inliers']} | — | — | — | — | {pcell}— | — | — | {om_true} | — | — | — | — | {r['cos_v12_w12']:.2f} | {r['lateral']:.2f} |")
        L.append("")
    if not check:
        return "\n".join(L)
    L.append("### Check of the truth's conventions against the Kinect depth\n")
    L.append("Median over the tracked points with a valid depth of |flow predicted from (ω, v, f, depth) − "
             "measured flow|, in px per frame; `proj` is the median distance between the point tracked "
             "to frame k+s and the point projected there with the two true poses and its depth. The "
             "`−ω`, `−v` columns are the same prediction with a sign flipped (a wrong convention would "
             "look like these).\n")
    L.append("| k | s | points with depth | median flow (px/frame) | err ±5 ms truth | 90th pct | err window truth | 90th pct | proj (px) | err with −ω | err with −v |")
    L.append("|---|---|---|---|---|---|---|---|---|---|---|")
    for r in res["rows"]:
        ch = r["check"]
        L.append(f"| {r['k']} | {r['s']} | {ch['n_depth']} | {r['median_flow_px_s'] * r['dt_frame']:.1f} | "
                 f"{ch['flow_err_px_frame_5ms']:.2f} | {ch['flow_err90_px_frame_5ms']:.2f} | "
                 f"{ch['flow_err_px_frame_win']:.2f} | {ch['flow_err90_px_frame_win']:.2f} | {ch['proj_err_px']:.2f} | "
                 f"{ch['flow_err_px_frame_neg_omega']:.1f} | {ch['flow_err_px_frame_neg_v']:.1f} |")
    L.append("")
    return "\n".join(L)


def fusion_md(runs) -> str:
    """runs: list of (label, res) with res["fusion"] filled."""
    L = []
    f_true = runs[0][1]["f_true"]
    L.append(f"Generated by `python3 tools/flow/run_tum.py` on {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())} "
             f"(library {runs[0][1].get('library', 'unknown')}). flowcal.Fusion, the library's "
             f"flowcal_fusion_add() as `flowcal fuse` runs it (drift 0, gate 3σ, restart "
             f"after 3 agreeing rejections), on the solves of the frames in time order "
             f"(k = 1, 2, …); frames whose status is not ok are skipped. f_true = {f_true:.3f} px; "
             f"target: |fused f − f_true| ≤ {FUSION_TARGET * 100:.0f}%. \"median\" is the plain "
             f"median of the ok frames' f, for comparison; \"reversed\" is the same fusion of the "
             f"same frames in the reverse order (k = 7, 6, …). z = (fused f − f_true) / fused σ_f.\n")
    L.append("| flow | config | frames fused | fused f (px) | σ_f (px) | f err | z | fused / rejected / skipped | fate per frame | reversed: f (err) | median of ok frames | within 3%? |")
    L.append("|---|---|---|---|---|---|---|---|---|---|---|---|")
    ab = {"fused": "F", "rejected": "R", "skipped": "S"}
    for label, res in runs:
        for e in res["fusion"]:
            fu = e["fuse"]
            fate = " ".join(ab.get(x, x) for x in fu["fate"])
            if fu["status"] == "ok":
                cells = (f"{fu['f']:.1f} | {fu['f_sigma']:.1f} | {e['f_rel'] * 100:+.1f}% | {e['z']:+.1f}")
                met = "**yes**" if e["target_met"] else "no"
            else:
                cells, met = f"{fu['status']} | — | — | —", "no"
            rv = e["fuse_reversed"]
            rv = f"{rv['f']:.1f} ({e['f_rel_reversed'] * 100:+.1f}%)" if rv["status"] == "ok" else rv["status"]
            med = "—" if e["median_f_ok"] is None else \
                f"{e['median_f_ok']:.1f} ({e['median_f_ok_rel'] * 100:+.1f}%)"
            L.append(f"| {label} | {e['config']} | {e['set']} | {cells} | "
                     f"{fu['frames']} / {fu['rejected']} / {fu['skipped']} | {fate} | {rv} | {med} | {met} |")
    L.append("\nFate: F fused, R rejected (outside the gate), S skipped (status not ok); the frame "
             "sets are, in order: s = 1: k = 1…7; s = 2: k = 2…6; s = 3: k = 3…5; per frame: "
             + ", ".join(f"(k {k}, s {s})" for k, s in runs[0][1]["fusion"][-1]["frames_in"]) + ".\n")
    return "\n".join(L)


def _replace_section(text, name, body):
    b, e = f"<!-- {name}:begin -->", f"<!-- {name}:end -->"
    if b in text and e in text:
        i, j = text.index(b), text.index(e)
        return text[:i + len(b)] + "\n" + body + "\n" + text[j:]
    return text + f"\n{b}\n{body}\n{e}\n"


def write_md(res, path, res_rs=None):
    """Regenerates the marked sections of the results page; the prose around them is kept."""
    text = open(path).read() if os.path.isfile(path) else "# flowcal on TUM RGB-D fr1/desk\n"
    per = [c for c in PER_FRAME if c in res["configs"]]
    text = _replace_section(text, "tables", tables_md(res, per))
    if res_rs is not None:
        text = _replace_section(text, "tables-rs", tables_md(res_rs, per, check=False))
    if "fusion" in res:
        runs = [("plain", res)]
        if res_rs is not None and "fusion" in res_rs:
            runs.append((f"RS {res_rs['rs_readout'] * 1000:.0f} ms", res_rs))
        text = _replace_section(text, "fusion", fusion_md(runs))
    if "diagnostics" in res:
        import diagnostics
        dg = res["diagnostics"]
        body = diagnostics.markdown(dg, res["f_true"])
        if "seeds_plain" in dg:
            body += "\n" + diagnostics.seeds_markdown(
                [("plain flow", dg["seeds_plain"])]
                + ([(f"RS-corrected {res_rs['rs_readout'] * 1000:.0f} ms", dg["seeds_rs"])]
                   if "seeds_rs" in dg else []), res["f_true"])
        if "subsets_plain" in dg:
            body += "\n" + diagnostics.subsets_markdown(dg["subsets_plain"], res["f_true"], "plain flow")
        if "subsets_rs" in dg and res_rs is not None:
            body += "\n" + diagnostics.subsets_markdown(
                dg["subsets_rs"], res["f_true"],
                f"rolling-shutter corrected flow, {res_rs['rs_readout'] * 1000:.0f} ms")
        text = _replace_section(text, "diagnostics", body)
    with open(path, "w") as fh:
        fh.write(text)


def to_json(res):
    """res without its private fields, paths relative to the repository (the page and
    the JSON are committed: no path of the machine that made them)."""
    return flowio.clean(res, path_keys=("data", "calib", "flowcal", "csv", "views"))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter,
                                 epilog=__doc__)
    ap.add_argument("--data", default=DEFAULT_DATA, help="TUM folder (default ../shared/data/tum-fr1-desk)")
    ap.add_argument("--calib", default=DEFAULT_CALIB)
    ap.add_argument("--library", metavar="TEXT",
                    help="what the installed flowcal package was built from, for the page "
                         "(default: this repository's HEAD and whether src/ or include/ "
                         "are modified)")
    ap.add_argument("--work", default=os.path.join(REPO, "build-tum", "flows"),
                    help="the flow CSVs (default build-tum/flows in the repository)")
    ap.add_argument("--docs", default=os.path.join(REPO, "docs"), help="results page and img/ (default docs/)")
    ap.add_argument("--steps", default="1,2,3")
    ap.add_argument("--rolling-shutter", type=float, default=RS_READOUT, metavar="T",
                    help="second evaluation with the flow referred to the mid-row instant for "
                         "a readout time T s (extract_flow.py --rolling-shutter); default "
                         "%(default)s (from diagnostics D3); 0 = skip it")
    ap.add_argument("--no-plots", action="store_true")
    ap.add_argument("--no-diagnostics", action="store_true",
                    help="skip the experiments on what limits the accuracy (diagnostics.py)")
    ap.add_argument("--quiet", "-q", action="store_true")
    a = ap.parse_args(argv)
    if not os.path.isdir(a.data):
        raise SystemExit(f"run_tum: data folder not found: {a.data}")
    steps = tuple(int(x) for x in a.steps.split(","))
    try:
        res = evaluate(a.data, a.calib, a.work, steps, progress=not a.quiet,
                       library=a.library)
        res_rs = None
        if a.rolling_shutter:
            res_rs = evaluate(a.data, a.calib, os.path.join(a.work, "rs"), steps,
                              progress=not a.quiet, rs_readout=a.rolling_shutter,
                              library=a.library)
    except E.FlowError as e:
        raise SystemExit(f"run_tum: {e}")
    os.makedirs(a.docs, exist_ok=True)
    for rr, work in ((res, a.work), (res_rs, os.path.join(a.work, "rs"))):
        if rr is not None:
            rr["fusion"] = fusion(rr)
            poselib_column(rr, work)
            if rr.get("poselib_missing"):
                print(f"run_tum: PoseLib column omitted: {rr['poselib_missing']}", file=sys.stderr)
    if not a.no_diagnostics:
        import diagnostics
        res["diagnostics"] = diagnostics.run(res, sys.modules[__name__])
        for tag, rr in (("plain", res), ("rs", res_rs)):
            if rr is not None:
                res["diagnostics"][f"subsets_{tag}"] = diagnostics.subsets(
                    rr, sys.modules[__name__])
                res["diagnostics"][f"seeds_{tag}"] = diagnostics.seeds(rr, sys.modules[__name__])
    if not a.no_plots:
        import plots
        plots.make_all(res, os.path.join(a.docs, "img"), res_rs)
    write_md(res, os.path.join(a.docs, "tum_results.md"), res_rs)
    with open(os.path.join(a.docs, "tum_results.json"), "w") as fh:
        json.dump({"plain": to_json(res), "rolling_shutter": to_json(res_rs) if res_rs else None},
                  fh, indent=1)
    for tag, rr in (("plain", res), (f"rs {a.rolling_shutter:g} s", res_rs)):
        if rr is None:
            continue
        for c in rr["configs"]:
            d = summary(rr, c)["all"]
            print(f"{tag:10s} {c:18s} ok {d['ok']}/{d['frames']}  median |f err| "
                  f"{_fmt(d['median_abs_f_rel'] and d['median_abs_f_rel'] * 100, '.1f')}%")
        if rr.get("poselib") is not None:
            d = poselib_summary(rr)["all"]
            print(f"{tag:10s} {'PoseLib':18s} ok {d['ok']}/{d['frames']}  median |f err| "
                  f"{_fmt(d['median_abs_f_rel'] and d['median_abs_f_rel'] * 100, '.1f')}% "
                  f"(all flows, failures 100%: {d['median_abs_f_rel_all'] * 100:.1f}%)")
        for e in rr["fusion"]:
            fu = e["fuse"]
            fe = f"{e['f_rel'] * 100:+.1f}%" if fu["status"] == "ok" else fu["status"]
            print(f"{tag:10s} fuse {e['config']:12s} {e['set']:22s} f {_fmt(fu['f'], '.1f')} "
                  f"+- {_fmt(fu['f_sigma'], '.1f')} ({fe}) fused/rejected/skipped "
                  f"{fu['frames']}/{fu['rejected']}/{fu['skipped']}")
    print(f"wrote {os.path.join(a.docs, 'tum_results.md')}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
