# SPDX-License-Identifier: BSD-3-Clause
"""Ground truth for flowcal from a TUM RGB-D trajectory (groundtruth.txt).

groundtruth.txt: `timestamp tx ty tz qx qy qz qw`, the camera-to-world transform
X_world = R(q) X_cam + t (quaternion scalar last), camera frame = OpenCV optical frame.

flowcal's motion convention (include/flowcal.h): a static point X in camera coordinates
moves as Xdot = -omega x X - v. With X_cam = R^T (X_world - t):
    Xdot = Rdot^T R X_cam - R^T tdot = -[R^T Rdot]_vee x X_cam - R^T tdot,
because R^T Rdot = hat(w_body) is antisymmetric. So
    omega = vee(R^T Rdot)  (the camera's angular velocity in the camera frame),
    v     = R^T tdot       (the camera's velocity in the camera frame).
Derivatives by central differences of the interpolated trajectory (SLERP for the
rotation, linear for the position) over t +- h (h = 5 ms):
    omega = log(R(t-h)^T R(t+h)) / 2h,   v = R(t)^T (t(t+h) - t(t-h)) / 2h.
The "window-matched" truth (window_truth) applies the flow's own three-point derivative
to the poses at the frames it was computed from instead.
"""

from __future__ import annotations

import numpy as np

TIME_OFFSET = 0.010   # s: TUM fr1's colour time stamps are this much late w.r.t. the mocap


def load_trajectory(path: str):
    rows = []
    with open(path) as fh:
        for line in fh:
            line = line.strip()
            if not line or line.startswith("#"):
                continue
            rows.append([float(x) for x in line.split()[:8]])
    a = np.array(rows)
    if a.ndim != 2 or a.shape[1] != 8:
        raise ValueError(f"{path}: expected `t tx ty tz qx qy qz qw` lines")
    a = a[np.argsort(a[:, 0])]
    q = a[:, 4:8] / np.linalg.norm(a[:, 4:8], axis=1, keepdims=True)
    # consistent hemisphere, so SLERP takes the short way
    for i in range(1, len(q)):
        if np.dot(q[i], q[i - 1]) < 0:
            q[i] = -q[i]
    return a[:, 0], a[:, 1:4], q


def quat_to_R(q):
    x, y, z, w = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def slerp(q0, q1, a):
    d = float(np.dot(q0, q1))
    if d < 0:
        q1, d = -q1, -d
    if d > 0.9999995:
        q = q0 + a * (q1 - q0)
    else:
        th = np.arccos(d)
        q = (np.sin((1 - a) * th) * q0 + np.sin(a * th) * q1) / np.sin(th)
    return q / np.linalg.norm(q)


class Trajectory:
    def __init__(self, path: str):
        self.t, self.p, self.q = load_trajectory(path)

    def pose(self, t: float):
        """(R, p) camera-to-world at time t (SLERP + linear interpolation)."""
        if t < self.t[0] or t > self.t[-1]:
            raise ValueError(f"t = {t:.4f} outside the trajectory "
                             f"[{self.t[0]:.4f}, {self.t[-1]:.4f}]")
        i = int(np.searchsorted(self.t, t, side="right")) - 1
        i = min(max(i, 0), len(self.t) - 2)
        a = (t - self.t[i]) / (self.t[i + 1] - self.t[i])
        q = slerp(self.q[i], self.q[i + 1], a)
        p = (1 - a) * self.p[i] + a * self.p[i + 1]
        return quat_to_R(q), p

    def velocity(self, t: float, h: float = 0.005):
        """(omega, v) in the camera frame (flowcal's convention), rad/s and m/s."""
        Rm, pm = self.pose(t - h)
        Rp, pp = self.pose(t + h)
        R0, _ = self.pose(t)
        omega = log_so3(Rm.T @ Rp) / (2 * h)
        v = R0.T @ (pp - pm) / (2 * h)
        return omega, v


def log_so3(R):
    c = np.clip((np.trace(R) - 1) / 2, -1, 1)
    th = np.arccos(c)
    w = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]]) / 2
    if th < 1e-8:
        return w
    return w * th / np.sin(th)


def predicted_flow(xy, Z, f, cx, cy, omega, v):
    """Image velocity (px per unit time) of static points at pixels xy (N, 2) with depths
    Z (N,) when the camera moves with (omega, v): Xdot = -omega x X - v."""
    x = (xy[:, 0] - cx) / f
    y = (xy[:, 1] - cy) / f
    X = np.c_[x * Z, y * Z, Z]
    Xd = -np.cross(omega, X) - v
    u = f * (Xd[:, 0] * Z - X[:, 0] * Xd[:, 2]) / Z ** 2
    w = f * (Xd[:, 1] * Z - X[:, 1] * Xd[:, 2]) / Z ** 2
    return np.c_[u, w]


def project_with_poses(xy, Z, f, cx, cy, pose_a, pose_b):
    """Pixels xy with depths Z seen at pose_a (R, p camera-to-world) -> pixels at pose_b."""
    Ra, pa = pose_a
    Rb, pb = pose_b
    X = np.c_[(xy[:, 0] - cx) / f * Z, (xy[:, 1] - cy) / f * Z, Z]
    Xw = X @ Ra.T + pa
    Xb = (Xw - pb) @ Rb
    return np.c_[f * Xb[:, 0] / Xb[:, 2] + cx, f * Xb[:, 1] / Xb[:, 2] + cy]


def depth_at(depth_img, raw_xy, scale=5000.0, r=2):
    """Median of the valid depths (m) in a (2r+1)^2 window at raw pixel positions; NaN
    where none is valid. TUM depth is registered to the raw (distorted) colour image."""
    h, w = depth_img.shape
    out = np.full(len(raw_xy), np.nan)
    for i, (x, y) in enumerate(raw_xy):
        xi, yi = int(round(x)), int(round(y))
        patch = depth_img[max(yi - r, 0):min(yi + r + 1, h), max(xi - r, 0):min(xi + r + 1, w)]
        vals = patch[patch > 0]
        if vals.size >= 3:
            out[i] = np.median(vals) / scale
    return out


def window_truth(traj, times, k, s, off=TIME_OFFSET):
    """omega, v by the flow's own three-point derivative (flowcal.video.deriv_weights)
    applied to the poses at t_{k-s}, t_k, t_{k+s} (frame times minus off)."""
    from flowcal.video import deriv_weights
    tm, t0, tp = times[k - s] - off, times[k] - off, times[k + s] - off
    a, b, c = deriv_weights(tm, t0, tp)
    (Rm, pm), (R0, p0), (Rp, pp) = traj.pose(tm), traj.pose(t0), traj.pose(tp)
    rm = log_so3(R0.T @ Rm)
    rp = log_so3(R0.T @ Rp)
    omega = a * rm + c * rp
    v = R0.T @ (a * pm + b * p0 + c * pp)
    return omega, v


def pose_noise(gt_path):
    """(rotation sd in rad per component, position sd in m) of the mocap's white pose noise,
    from groundtruth.txt at 100 Hz: for white noise of sd s per pose, the 10 ms rotation
    increments' first differences have variance 6 s^2 and their second differences 20 s^2
    (tools/flow/research/truth_noise_probe.py checks that both agree: noise, not motion)."""
    d = np.loadtxt(gt_path)
    q, p = d[:, 4:8], d[:, 1:4]

    def qmul(a, b):
        x1, y1, z1, w1 = a.T
        x2, y2, z2, w2 = b.T
        return np.stack([w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                         w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
                         w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
                         w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2], 1)
    rel = qmul(q[:-1] * np.array([-1, -1, -1, 1]), q[1:])
    rel *= np.sign(rel[:, 3:4])
    n = np.linalg.norm(rel[:, :3], axis=1)
    r = rel[:, :3] / np.maximum(n, 1e-12)[:, None] * (2 * np.arctan2(n, rel[:, 3]))[:, None]
    dd = r[2:] - 2 * r[1:-1] + r[:-2]
    pd = p[2:] - 2 * p[1:-1] + p[:-2]
    return (float(np.sqrt(np.mean(np.sum(dd ** 2, 1)) / 3 / 20)),
            float(np.sqrt(np.mean(np.sum(pd ** 2, 1)) / 3 / 6)))


def window_truth_sd(noise, times, k, s, v):
    """The window truth's own error from the pose noise (pose_noise()): per omega
    component sqrt(2) s_rot / span (the three-point derivative over t_{k-s}..t_{k+s}),
    and v's angle sqrt(2) s_pos / span / |v| in degrees."""
    span = times[k + s] - times[k - s]
    return (float(np.sqrt(2) * noise[0] / span),
            float(np.degrees(np.sqrt(2) * noise[1] / span / np.linalg.norm(v))))
