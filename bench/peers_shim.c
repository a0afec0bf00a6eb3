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
 * model, refine, focal: flowcal_options' fields of the same names (issue 9).
 * out[0..7] = f, fdot, omega[3], v_dir[3]; sd[0..5] = f_sigma, fdot_sigma,
 * omega_sigma[3], v_dir_sigma; info[0..3] = inliers, samples, iterations,
 * refine_iterations. Returns the flowcal_status. The structs stay on this side of the
 * call, compiled against the same flowcal.h as the library, so their layout cannot
 * drift from Python's view. */
int flowcal_peers_solve_model(const flowcal_real *xyuv, size_t n, double cx, double cy,
                              double noise_ratio, int robust, int model, int refine,
                              double focal, void *work, size_t work_size, double out[8],
                              double sd[6], unsigned info[4])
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
    opt.model = (flowcal_model)model;
    opt.refine = refine;
    opt.focal = (flowcal_real)focal;
    st = flowcal_solve((const flowcal_flow *)(const void *)xyuv, n, &opt, work, work_size,
                       &res, NULL, NULL, NULL);
    info[0] = (unsigned)res.n_inliers;
    info[1] = res.samples;
    info[2] = res.iterations;
    info[3] = res.refine_iterations;
    if (st == FLOWCAL_OK) {
        out[0] = (double)res.calib.f;
        out[1] = (double)res.calib.fdot;
        for (i = 0; i < 3; i++) {
            out[2 + i] = (double)res.calib.omega[i];
            out[5 + i] = (double)res.calib.v_dir[i];
        }
        sd[0] = (double)res.f_sigma;
        sd[1] = (double)res.fdot_sigma;
        for (i = 0; i < 3; i++) {
            sd[2 + i] = (double)res.omega_sigma[i];
        }
        sd[5] = (double)res.v_dir_sigma;
    }
    return (int)st;
}

/* The default options but for robust (issue 7's entry point). info[0..2] as above. */
int flowcal_peers_solve(const flowcal_real *xyuv, size_t n, double cx, double cy,
                        double noise_ratio, int robust, void *work, size_t work_size,
                        double out[8], unsigned info[3])
{
    double sd[6];
    unsigned info4[4];
    int st = flowcal_peers_solve_model(xyuv, n, cx, cy, noise_ratio, robust,
                                       (int)FLOWCAL_MODEL_FREE, 1, 0.0, work, work_size,
                                       out, sd, info4);
    info[0] = info4[0];
    info[1] = info4[1];
    info[2] = info4[2];
    return st;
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
