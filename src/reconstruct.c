/* SPDX-License-Identifier: BSD-3-Clause */
/*
 * reconstruct.c - scene structure from the key parameters and the flow (§6): eq. (18)
 * is three linear equations in the depth x3 and its rate, solved per sample in least
 * squares; the sign of v is the one that puts the scene in front of the camera.
 */
#include <stddef.h>

#include "reconstruct.h"
#include "calibrate.h"
#include "options.h"

/* Offsets of the calibration's reals, for the check that they are finite. */
#define CALIB_AT(m) ((uint8_t)offsetof(flowcal_calibration, m))
static const uint8_t calib_reals[8] = {
    CALIB_AT(f), CALIB_AT(fdot), CALIB_AT(omega),
    (uint8_t)(CALIB_AT(omega) + sizeof(flowcal_real)),
    (uint8_t)(CALIB_AT(omega) + 2u * sizeof(flowcal_real)), CALIB_AT(v_dir),
    (uint8_t)(CALIB_AT(v_dir) + sizeof(flowcal_real)),
    (uint8_t)(CALIB_AT(v_dir) + 2u * sizeof(flowcal_real))};

static void cross(const flowcal_real a[3], const flowcal_real b[3], flowcal_real out[3])
{
    out[0] = a[1] * b[2] - a[2] * b[1];
    out[1] = a[2] * b[0] - a[0] * b[2];
    out[2] = a[0] * b[1] - a[1] * b[0];
}

/* What the depth of a sample needs, in the paper's frame: the principal point, omega
 * and v (unit), f and fdot of the key, and the tolerance below which a depth is not
 * fixed. */
typedef struct depth_frame {
    flowcal_real cx, cy, om[3], vp[3], f, fdot, tol;
} depth_frame;

/* Depth x3 of one sample, in the paper's frame, for v = vp (unit), or 0 if the sample
 * lies on the line of translation (a parallel to p: eq. (18) has no unique solution). */
static flowcal_real depth_of(const flowcal_flow *s, const depth_frame *fr)
{
    /* p = A m and pdot = A mdot + Adot m with A of eq. (14). Dividing eq. (18) by f:
     *   x3 a - x3dot p + f v = 0,  a = (fdot/f) p - (pdot + omega x p).
     * Its least-squares solution, by Lagrange's identity on the normal equations, is
     *   x3 = -f (v x p) . (a x p) / |a x p|^2,
     * and a x p = -(pdot + omega x p) x p: the large zoom term along p drops out
     * exactly, as does the cancellation of |a|^2 |p|^2 - (a . p)^2. */
    const flowcal_real f = fr->f, tol = fr->tol;
    flowcal_real p[3], g[3], c[3], vxp[3], cc, gg, pp;
    p[0] = s->x - fr->cx;
    p[1] = s->y - fr->cy;
    p[2] = -f;
    cross(fr->om, p, g);
    g[0] += s->u;
    g[1] += s->v;
    g[2] += -fr->fdot;
    cross(g, p, c);
    cross(fr->vp, p, vxp);
    cc = c[0] * c[0] + c[1] * c[1] + c[2] * c[2];
    gg = g[0] * g[0] + g[1] * g[1] + g[2] * g[2];
    pp = p[0] * p[0] + p[1] * p[1] + p[2] * p[2];
    if (!(cc > tol * tol * gg * pp)) {
        return 0;
    }
    return f * (vxp[0] * c[0] + vxp[1] * c[1] + vxp[2] * c[2]) / cc;
}

/* The frame of calib (OpenCV -> paper, diag(-1, -1, 1)) with the principal point. */
static void paper_frame(const flowcal_calibration *calib, flowcal_real cx, flowcal_real cy,
                        depth_frame *fr)
{
    int i;
    fr->cx = cx;
    fr->cy = cy;
    for (i = 0; i < 3; i++) {
        fr->om[i] = (i < 2) ? -calib->omega[i] : calib->omega[i];
        fr->vp[i] = (i < 2) ? -calib->v_dir[i] : calib->v_dir[i];
    }
    fr->f = calib->f;
    fr->fdot = calib->fdot;
    fr->tol = flowcal_default_tol();
}

size_t flowcal_depth_signs(const flowcal_flow *flow, size_t n, flowcal_real cx,
                           flowcal_real cy, const uint8_t *use,
                           const flowcal_calibration *calib, size_t *pos)
{
    depth_frame fr;
    size_t i, neg = 0;
    paper_frame(calib, cx, cy, &fr);
    *pos = 0;
    for (i = 0; i < n; i++) {
        flowcal_real z;
        if (use != NULL && use[i] == 0) {
            continue;
        }
        z = depth_of(&flow[i], &fr);
        *pos += (z > 0) ? 1u : 0u;
        neg += (z < 0) ? 1u : 0u;
    }
    return neg;
}

flowcal_status flowcal_reconstruct(const flowcal_flow *flow, size_t n,
                                   flowcal_real cx, flowcal_real cy,
                                   const uint8_t *use, flowcal_calibration *calib,
                                   flowcal_real *depth, flowcal_real *points)
{
    depth_frame fr;
    flowcal_real sign = 1, f;
    size_t i, pos = 0, neg = 0;
    if (flow == NULL || calib == NULL) {
        return FLOWCAL_ERR_BAD_ARG;
    }
    f = calib->f;
    /* every sample gets a depth, used or not: a NaN one would get NaN (under
     * -ffinite-math-only the !(cc > ...) guard of depth_of() no longer catches it) */
    if (!flowcal_finite_at(calib, calib_reals, 8) || !FLOWCAL_ISFINITE(cx) ||
        !FLOWCAL_ISFINITE(cy) || !flowcal_flow_finite(flow, n)) {
        return FLOWCAL_ERR_NONFINITE;
    }
    if (!(f > 0)) {
        return FLOWCAL_ERR_BAD_ARG;
    }
    paper_frame(calib, cx, cy, &fr);
    neg = flowcal_depth_signs(flow, n, cx, cy, use, calib, &pos);
    if (pos + neg == 0) {
        return FLOWCAL_ERR_NO_DEPTH;
    }
    if (4u * (pos < neg ? pos : neg) > pos + neg) {
        /* A rigid scene lies in front of the camera. With more than a quarter of the
         * depths behind it for either sign of v, the flow shows no parallax above its
         * noise: without translation the depth signs are a coin toss (a camera at
         * rest, pure rotation). On realbench's flows, answers with v within 15
         * degrees put at most 19% behind (TUM, Oxford: 1.7%), rest flows 47%, the
         * answers with v 54-143 degrees off 30-49%. */
        return FLOWCAL_ERR_NO_TRANSLATION;
    }
    if (neg > pos) {
        /* Depths are linear in v: -v puts the majority in front (§6). */
        sign = -1;
        calib->v_dir[0] = -calib->v_dir[0];
        calib->v_dir[1] = -calib->v_dir[1];
        calib->v_dir[2] = -calib->v_dir[2];
    }
    for (i = 0; i < n && (depth != NULL || points != NULL); i++) {
        flowcal_real z = sign * depth_of(&flow[i], &fr);
        if (depth != NULL) {
            depth[i] = z;
        }
        if (points != NULL) {
            /* x = -x3 p / f (eq. 7) in the paper's frame, mapped to OpenCV's. */
            points[3 * i] = z * (flow[i].x - cx) / f;
            points[3 * i + 1] = z * (flow[i].y - cy) / f;
            points[3 * i + 2] = z;
        }
    }
    return FLOWCAL_OK;
}
