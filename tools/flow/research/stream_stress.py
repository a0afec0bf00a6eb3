#!/usr/bin/env python3
# SPDX-License-Identifier: BSD-3-Clause
"""stream_stress.py - does the stream's fused f stay honest when the tracks are not the
ones it was developed on? Stand-ins for another user's tracker and camera, on fr1/rpy's
360 frames cut into four 3 s segments (as stream_segments.py), each streamed alone
(flowcal.track), with and without the Kinect's 20 ms line delay, defaults and
--fixed-focal:

  step S     every S-th frame only, re-tracked (a slower camera or a tracker that
             skips frames: 30 / S Hz); S = 5 and 10 over the whole 360 frames
  fewer      150 corners at most (topped up below 100) instead of 600 / 400
  loose      Lucas-Kanade window 11 px, forward-backward check 2 px (a sloppier tracker)
  noise N    Gaussian noise of N px added to every tracked position (a noisier tracker)
  window K   the stream's window of 3 or 7 frames instead of 5

    python3 tools/flow/research/stream_stress.py [--data ../shared/data]

Measured (2026-12-24, at fddfca1; 132 runs): every fused f at |z| <= 2.6 but one:
noise 1.0 px, segment 4, line delay, defaults, +7.8% at z 3.26. Tracker noise biases f
upward (per-frame median over the 360 frames with the line delay: -0.5% at 0 px, +2.0%
at 0.5 px, +4.8% at 1.0 px; fusing q = 1/f^2 instead of f makes it worse, +1.4 / +4.9 /
+8.1%, so it is not the mean of a convex function), which the sigma does not hold at
1 px (0.5 px: within 5.6%, |z| <= 2.54). Step 2: within 6.6%, |z| <= 1.16; step 3:
within 16.0% (segment 1, defaults, line delay, z -2.34), |z| <= 2.43; step 5: -4.9% to
+5.5%, |z| <= 1.16 (--fixed-focal without the line delay: 12 of 68 frames answered, no
fused f); step 10 (3 Hz): no frame answers (the tracks do not last a window of 5
steps), no fused f. Fewer corners: within 2.9%, |z| <= 1.37; loose tracking: within
3.5%; windows 3 and 7: within 6.8%, |z| <= 1.48.
"""

import argparse
import os
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.normpath(os.path.join(HERE, "..", "..", ".."))
sys.path.insert(0, os.path.join(REPO, "tools", "flow"))


def stream(fc, R, cam, t, ids, xy, window, label):
    for readout in (R.READOUT, 0.0):
        for model in R.MODELS:
            fu = fc.track(t, ids, xy, cam.pp, model=model, line_delay=readout / R.HEIGHT,
                          row0=R.HEIGHT / 2, window=window).fused
            z = (fu.f - cam.fx) / fu.f_sigma if fu.ok else float("nan")
            err = 100 * (fu.f / cam.fx - 1) if fu.ok else float("nan")
            flag = "  <<< |z| > 3" if fu.ok and abs(z) > 3 else ""
            print("%-30s readout %.3f s  %-11s %-18s f %7.1f (%+6.1f%%) sd %6.1f z %+6.2f  "
                  "answered %d of %d%s" % (label, readout, model, fu.status.name.lower(), fu.f,
                                           err, fu.f_sigma, z, fu.answered, fu.evaluated, flag),
                  flush=True)


def segments(fc, R, cam, tr, window, label, noise=0.0, rng=None, count=4):
    t, ids, xy = np.asarray(tr.t), np.asarray(tr.ids), np.asarray(tr.xy)
    if noise:
        xy = xy + rng.normal(0.0, noise, xy.shape)
    edges = np.linspace(t.min(), t.max() + 1e-6, count + 1)
    for i in range(count):
        sel = (t >= edges[i]) & (t < edges[i + 1])
        stream(fc, R, cam, t[sel], ids[sel], xy[sel], window,
               "%s segment %d/%d" % (label, i + 1, count))


def main():
    import flowcal as fc
    import flowcal.video as fv
    import run_stream as R
    ap = argparse.ArgumentParser()
    ap.add_argument("--data", default=os.path.join(REPO, "..", "shared", "data"))
    a = ap.parse_args()
    root = os.path.join(a.data, "tum-fr1-rpy-a")
    if not os.path.isfile(os.path.join(root, "rgb.txt")):
        print(f"tum-fr1-rpy-a: not found under {a.data}")
        return 0
    cam = fv.load_camera(R.CALIB)
    frames = fv.open_index(os.path.join(root, "rgb.txt"), quiet=True)
    rng = np.random.default_rng(7)
    base = fv.track_frames(frames, cam)
    for step in (2, 3, 5, 10):
        sub = fv.Frames(paths=frames.paths[::step], times=np.asarray(frames.times)[::step])
        tr = fv.track_frames(sub, cam)
        segments(fc, R, cam, tr, R.WINDOW, "step %d" % step, count=4 if step <= 3 else 1)
    segments(fc, R, cam, fv.track_frames(frames, cam, prm=fv.TrackParams(max_corners=150),
                                         min_tracks=100), R.WINDOW, "fewer corners")
    segments(fc, R, cam, fv.track_frames(frames, cam, prm=fv.TrackParams(fb_max=2.0, win=11)),
             R.WINDOW, "loose tracking")
    for noise in (0.5, 1.0):
        segments(fc, R, cam, base, R.WINDOW, "noise %.1f px" % noise, noise=noise, rng=rng)
    for window in (3, 7):
        segments(fc, R, cam, base, window, "window %d" % window)
    return 0


if __name__ == "__main__":
    sys.exit(main())
