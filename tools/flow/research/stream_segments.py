#!/usr/bin/env python3
# SPDX-License-Identifier: BSD-3-Clause
"""stream_segments.py - does the camera stream's fused f stay honest on footage it has not
been tuned on? A stand-in for held-back footage: fr1/rpy's 360 frames cut into four
segments of 90 frames (3 s each, different motion), each streamed on its own
(flowcal.track, window 5, as tools/flow/run_stream.py runs it), with and without the
Kinect's 20 ms line delay, for the defaults and --fixed-focal; fr1/desk whole.

    python3 tools/flow/research/stream_segments.py [--data ../shared/data]

Measured (2026-12-24, at bc74c67): every one of the 16 fr1/rpy segment runs fuses, within
3.2% of the calibration at |z| <= 1.04 (segment 2, without the line delay, -3.2%); 45-75
of the 86 evaluated frames answered per segment. fr1/desk: +1.3% (z 0.21) with the line
delay, +10.3% (z 2.15) without (+10.4%, z 2.26, at fddfca1, whose segments move by 0.1%
at most).
"""

import argparse
import os
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.normpath(os.path.join(HERE, "..", "..", ".."))
sys.path.insert(0, os.path.join(REPO, "tools", "flow"))


def main():
    import flowcal as fc
    import flowcal.video as fv
    import run_stream as R
    ap = argparse.ArgumentParser()
    ap.add_argument("--data", default=os.path.join(REPO, "..", "shared", "data"))
    ap.add_argument("--segments", type=int, default=4)
    a = ap.parse_args()
    for name, nseg in (("tum-fr1-rpy-a", a.segments), ("tum-fr1-desk", 1)):
        root = os.path.join(a.data, name)
        if not os.path.isfile(os.path.join(root, "rgb.txt")):
            print(f"{name}: not found under {a.data}")
            continue
        cam = fv.load_camera(R.CALIB)
        frames = fv.open_index(os.path.join(root, "rgb.txt"), quiet=True)
        tr = fv.track_frames(frames, cam)
        t, ids, xy = np.asarray(tr.t), np.asarray(tr.ids), np.asarray(tr.xy)
        times = np.asarray(frames.times)
        edges = np.linspace(times[0], times[-1] + 1e-6, nseg + 1)
        for i in range(nseg):
            sel = (t >= edges[i]) & (t < edges[i + 1])
            for readout in (R.READOUT, 0.0):
                for model in R.MODELS:
                    fu = fc.track(t[sel], ids[sel], xy[sel], cam.pp, model=model,
                                  line_delay=readout / R.HEIGHT, row0=R.HEIGHT / 2,
                                  window=R.WINDOW).fused
                    z = (fu.f - cam.fx) / fu.f_sigma if fu.ok else float("nan")
                    err = 100 * (fu.f / cam.fx - 1) if fu.ok else float("nan")
                    print("%-14s segment %d/%d  readout %.3f s  %-11s %-18s f %7.1f (%+5.1f%%) "
                          "sd %5.1f z %+5.2f  answered %d of %d"
                          % (name, i + 1, nseg, readout, model, fu.status.name.lower(), fu.f,
                             err, fu.f_sigma, z, fu.answered, fu.evaluated))
    return 0


if __name__ == "__main__":
    sys.exit(main())
