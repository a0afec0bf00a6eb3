#!/usr/bin/env python3
# SPDX-License-Identifier: BSD-3-Clause
"""truth_noise_probe.py - how much of the known-focal answers' miss on TUM is the mocap's.

The question: `--focal` (FLOWCAL_MODEL_KNOWN_FOCAL) covers TUM's truth within 3 sigma on
few flows. Is the truth itself (the mocap's omega and v over the flow's window,
tum_truth.window_truth) precise enough to judge a sigma of that size?

The mocap's pose noise, from groundtruth.txt at 100 Hz: for white noise of sd s per pose
the 10 ms rotation increments' first differences have variance 6 s^2 and their second
differences 20 s^2; both give s (they agree, so it is noise and not motion). The window's
omega is a three-point derivative over t_{k-s}..t_{k+s}, so its error per component is
about sqrt(2) s / (t_{k+s} - t_{k-s}); the same for v from the positions. The probe
solves every cached TUM flow with the known f and counts the answers within 3 sigma with
flowcal's sigma alone and with the truth's added in quadrature.

    python3 tools/flow/realbench.py -q          # caches the flows in build-realbench/flows
    python3 tools/flow/research/truth_noise_probe.py [--tum DIR]

Measured (2026-12-24): pose noise 0.73 mrad and 0.16 mm; the truth's omega error is about
the size of flowcal's sigma (median ratio 0.86 plain, 0.93 RS-corrected), v's is a
seventh of it. Within 3 sigma, omega: 2 -> 6 of 15 (plain), 7 -> 12 (RS-corrected); v: 2
and 10 of 15 either way. So half of omega's miss is the truth's; v's is flowcal's (the
plain flow's rolling shutter: a model error the jackknife does not see).
"""

import argparse
import json
import math
import os
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.normpath(os.path.join(HERE, "..", "..", ".."))
sys.path.insert(0, os.path.join(REPO, "tools", "flow"))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--tum", default=os.environ.get(
        "FLOWCAL_TUM_DATA", os.path.join(REPO, "..", "shared", "data", "tum-fr1-desk")))
    ap.add_argument("--cache", default=os.path.join(REPO, "build-realbench"))
    args = ap.parse_args()
    import flowcal as fc
    import gyro_study as G
    from tum_truth import pose_noise
    from flowcal.video import open_index
    s_rot, s_pos = pose_noise(os.path.join(args.tum, "groundtruth.txt"))
    times = open_index(os.path.join(args.tum, "rgb.txt"), quiet=True).times
    print("mocap pose noise: %.2f mrad, %.2f mm" % (1e3 * s_rot, 1e3 * s_pos))
    for group in ("tum", "tum-rs"):
        folder = os.path.join(args.cache, "flows", group)
        items = json.load(open(os.path.join(folder, "manifest.json")))["items"]
        cnt = {"o": 0, "ot": 0, "v": 0, "vt": 0, "n": 0}
        ratio = []
        for it in items:
            xy, uv = G.read_xyuv(os.path.join(folder, it["csv"]))
            r = fc.solve(xy, uv, it["pp"], model="known_focal", focal=it["f_true"])
            if not r.ok:
                continue
            span = times[it["k"] + it["s"]] - times[it["k"] - it["s"]]
            ot, vt = np.asarray(it["omega_true"]), np.asarray(it["v_true"])
            so, st = np.asarray(r.omega_sigma), math.sqrt(2) * s_rot / span
            sv = math.sqrt(2) * s_pos / span / np.linalg.norm(vt)
            err = np.abs(np.asarray(r.omega) - ot)
            vd = math.radians(G.angle_deg(r.v_dir, vt))
            cnt["n"] += 1
            cnt["o"] += bool(np.all(err <= 3 * so))
            cnt["ot"] += bool(np.all(err <= 3 * np.sqrt(so ** 2 + st ** 2)))
            cnt["v"] += vd <= 3 * r.v_dir_sigma
            cnt["vt"] += vd <= 3 * math.hypot(r.v_dir_sigma, sv)
            ratio.append((np.median(so) / st, r.v_dir_sigma / sv))
        ratio = np.array(ratio)
        print("%s: %d answers; within 3 sigma, omega %d -> %d with the truth's error, v %d -> "
              "%d; median sigma / the truth's: omega %.2f, v %.2f"
              % (group, cnt["n"], cnt["o"], cnt["ot"], cnt["v"], cnt["vt"],
                 np.median(ratio[:, 0]), np.median(ratio[:, 1])))
    return 0


if __name__ == "__main__":
    sys.exit(main())
