/*
 * peers_shim.c - a flat C entry point for tools/peers/peers.py (ctypes), so the Python
 * side never mirrors flowcal_options or flowcal_result (whose layout may change).
 * Built only into libflowcal_peers.so, with tests/scene.c for the scene parameters.
 */
#include <stdlib.h>

#include "flowcal.h"
#include "scene.h"

size_t flowcal_peers_workspace(size_t n)
{
    return flowcal_workspace_size(n, NULL);
}

size_t flowcal_peers_real_size(void)
{
    return sizeof(flowcal_real);
}

/* xyuv: n rows of x, y, u, v (flowcal_real, the layout of flowcal_flow).
 * out[0..7] = f, fdot, omega[3], v_dir[3]; info[0..2] = inliers, samples, iterations.
 * Returns the flowcal_status. */
int flowcal_peers_solve(const flowcal_real *xyuv, size_t n, double cx, double cy,
                        double noise_ratio, int robust, void *work, size_t work_size,
                        double out[8], unsigned info[3])
{
    flowcal_options opt;
    flowcal_result res;
    flowcal_status st;
    int i;
    flowcal_options_init(&opt);
    opt.cx = (flowcal_real)cx;
    opt.cy = (flowcal_real)cy;
    opt.noise_ratio = (flowcal_real)noise_ratio;
    opt.robust = robust;
    st = flowcal_solve((const flowcal_flow *)(const void *)xyuv, n, &opt, work, work_size,
                       &res, NULL, NULL, NULL);
    info[0] = (unsigned)res.n_inliers;
    info[1] = res.samples;
    info[2] = res.iterations;
    if (st == FLOWCAL_OK) {
        out[0] = (double)res.calib.f;
        out[1] = (double)res.calib.fdot;
        for (i = 0; i < 3; i++) {
            out[2 + i] = (double)res.calib.omega[i];
            out[5 + i] = (double)res.calib.v_dir[i];
        }
    }
    return (int)st;
}

/* The parameters of scene_random(seed, fmin, fmax, flow_px) (tests/scene.c):
 * p = f, fdot, cx, cy, omega[3], v[3], width, height, zmin, zmax, outlier_speed. */
void flowcal_peers_scene(unsigned long long seed, double fmin, double fmax,
                         double flow_px, double p[15])
{
    scene s;
    int i;
    scene_random(&s, (uint64_t)seed, fmin, fmax, flow_px);
    p[0] = s.f;
    p[1] = s.fdot;
    p[2] = s.cx;
    p[3] = s.cy;
    for (i = 0; i < 3; i++) {
        p[4 + i] = s.omega[i];
        p[7 + i] = s.v[i];
    }
    p[10] = s.width;
    p[11] = s.height;
    p[12] = s.zmin;
    p[13] = s.zmax;
    p[14] = s.outlier_speed;
}
