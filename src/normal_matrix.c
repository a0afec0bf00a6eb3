/* SPDX-License-Identifier: BSD-3-Clause */
/*
 * normal_matrix.c - the design row u_i of §7.2, the residual of eq. (12) with the
 * gradient that turns it into a distance (§7.4), and the streamed 9x9 normal matrix
 * U^T R U of §7.5. The n x 9 matrix U is never stored.
 */
#include "normal_matrix.h"
#include "distance.h"
#include "normalize.h"

#if defined(__OPTIMIZE_SIZE__)
void flowcal_residual_parts(const flowcal_cw *cw, const flowcal_real m[2],
                            const flowcal_real md[2], flowcal_parts *p)
{
    flowcal_residual_parts_inline(cw, m, md, p);
}

void flowcal_residual(const flowcal_cw *cw, flowcal_weighting wt, flowcal_real kappa2,
                      const flowcal_real m[2], const flowcal_real md[2], flowcal_real *r,
                      flowcal_real *g2)
{
    flowcal_residual_inline(cw, wt, kappa2, m, md, r, g2);
}

flowcal_real flowcal_distance2(const flowcal_cw *cw, flowcal_weighting wt,
                               flowcal_real kappa2, const flowcal_real m[2],
                               const flowcal_real md[2])
{
    return flowcal_distance2_inline(cw, wt, kappa2, m, md);
}
#endif

void flowcal_design_row(const flowcal_real m[2], const flowcal_real md[2],
                        flowcal_real u[9])
{
    /* m^T C m in the e-coordinates of flowcal_cw_to_vec(), and
     * m^T hat(w) mdot = w . (mdot x m) with mdot x m = (md1, -md0, md0 m1 - md1 m0). */
    u[0] = m[0] * m[0];
    u[1] = FLOWCAL_SQRT2 * m[0] * m[1];
    u[2] = FLOWCAL_SQRT2 * m[0];
    u[3] = m[1] * m[1];
    u[4] = FLOWCAL_SQRT2 * m[1];
    u[5] = 1;
    u[6] = FLOWCAL_RSQRT2 * md[1];
    u[7] = -FLOWCAL_RSQRT2 * md[0];
    u[8] = FLOWCAL_RSQRT2 * (md[0] * m[1] - md[1] * m[0]);
}

void flowcal_residual_grad(const flowcal_cw *cw, flowcal_real kappa,
                           const flowcal_real m[2], const flowcal_real md[2],
                           flowcal_real *r, flowcal_real g[4])
{
    flowcal_parts p;
    flowcal_residual_parts(cw, m, md, &p);
    *r = flowcal_residual_of(&p, m);
    /* d r / d(x, y) = 2 Cm + W mdot; d r / d(u, v) = W^T m = -W m */
    g[0] = FLOWCAL_R(2) * p.cm[0] + p.wd[0];
    g[1] = FLOWCAL_R(2) * p.cm[1] + p.wd[1];
    g[2] = -kappa * p.wm[0];
    g[3] = -kappa * p.wm[1];
}

flowcal_real flowcal_weight(const flowcal_cw *cw, flowcal_weighting wt,
                            flowcal_real kappa2, flowcal_real c2, const flowcal_real m[2],
                            const flowcal_real md[2])
{
    flowcal_real r, g2, w;
    if (cw == NULL || wt == FLOWCAL_W_NONE) {
        return 1;
    }
    flowcal_residual(cw, wt, kappa2, m, md, &r, &g2);
    if (!(g2 > 0)) {
        return 0; /* the distance is undefined here: no weight to give */
    }
    w = FLOWCAL_R(1) / g2;
    if (c2 > 0) {
        /* Tukey's biweight on the distance: (1 - d^2/c^2)^2 inside c, 0 outside. */
        flowcal_real u = r * r / (g2 * c2);
        w = (u < 1) ? w * (FLOWCAL_R(1) - u) * (FLOWCAL_R(1) - u) : FLOWCAL_R(0);
    }
    return w;
}

#if defined(__OPTIMIZE_SIZE__)
void flowcal_add_outer(flowcal_real *H, const flowcal_real *J, int n, flowcal_real w)
{
    int a, b;
    for (a = 0; a < n; a++) {
        const flowcal_real wa = w * J[a];
        for (b = a; b < n; b++) {
            H[n * a + b] += wa * J[b];
        }
    }
}
#endif

/* M's upper triangle += w u u^T, written out: as a loop over k >= j the compiler kept a
 * load, a store and the loop's count around each of the 45 products (x86 gcc -O2: 388
 * of a sample's ~520 instructions); u in locals, so that the stores into M cannot alias
 * it. */
static void accumulate_row(flowcal_real M[81], const flowcal_real u[9], flowcal_real w)
{
#if defined(__OPTIMIZE_SIZE__)
    flowcal_add_outer(M, u, 9, w);
#else
    const flowcal_real u0 = u[0], u1 = u[1], u2 = u[2], u3 = u[3], u4 = u[4],
                       u5 = u[5], u6 = u[6], u7 = u[7], u8 = u[8];
    flowcal_real wu;
    wu = w * u0;
    M[0] += wu * u0; M[1] += wu * u1; M[2] += wu * u2;
    M[3] += wu * u3; M[4] += wu * u4; M[5] += wu * u5;
    M[6] += wu * u6; M[7] += wu * u7; M[8] += wu * u8;
    wu = w * u1;
    M[10] += wu * u1; M[11] += wu * u2; M[12] += wu * u3;
    M[13] += wu * u4; M[14] += wu * u5; M[15] += wu * u6;
    M[16] += wu * u7; M[17] += wu * u8;
    wu = w * u2;
    M[20] += wu * u2; M[21] += wu * u3; M[22] += wu * u4;
    M[23] += wu * u5; M[24] += wu * u6; M[25] += wu * u7;
    M[26] += wu * u8;
    wu = w * u3;
    M[30] += wu * u3; M[31] += wu * u4; M[32] += wu * u5;
    M[33] += wu * u6; M[34] += wu * u7; M[35] += wu * u8;
    wu = w * u4;
    M[40] += wu * u4; M[41] += wu * u5; M[42] += wu * u6;
    M[43] += wu * u7; M[44] += wu * u8;
    wu = w * u5;
    M[50] += wu * u5; M[51] += wu * u6; M[52] += wu * u7;
    M[53] += wu * u8;
    wu = w * u6;
    M[60] += wu * u6; M[61] += wu * u7; M[62] += wu * u8;
    wu = w * u7;
    M[70] += wu * u7; M[71] += wu * u8;
    wu = w * u8;
    M[80] += wu * u8;
#endif
}

size_t flowcal_normal_matrix_ws(const flowcal_ctx *cx, const uint8_t *use,
                                const flowcal_cw *weight_cw, flowcal_real c2,
                                flowcal_real M[81], flowcal_sample_ws *s)
{
    const flowcal_flow *flow = cx->flow;
    const size_t n = cx->n;
    const flowcal_norm *T = &cx->T;
    const flowcal_weighting wt = cx->wt;
    const flowcal_real kappa2 = cx->kappa2;
    flowcal_real *m = s->m, *md = s->md, *u = s->row;
    size_t i, used = 0;
    int j, k;
    for (j = 0; j < 81; j++) {
        M[j] = 0;
    }
    for (i = 0; i < n; i++) {
        flowcal_real wgt;
        if (use != NULL && (use[i] & 1u) == 0) {
            continue;
        }
        flowcal_normalize_point(T, &flow[i], m, md);
        wgt = flowcal_weight(weight_cw, wt, kappa2, c2, m, md);
        if (!(wgt > 0)) {
            continue;
        }
        flowcal_design_row(m, md, u);
        accumulate_row(M, u, wgt);
        used++;
    }
    for (j = 0; j < 9; j++) {
        for (k = 0; k < j; k++) {
            M[j * 9 + k] = M[k * 9 + j];
        }
    }
    return used;
}
