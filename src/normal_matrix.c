/*
 * normal_matrix.c - the design row u_i of §7.2, the residual of eq. (12) with the
 * gradient that turns it into a distance (§7.4), and the streamed 9x9 normal matrix
 * U^T R U of §7.5. The n x 9 matrix U is never stored.
 */
#include "flowcal_internal.h"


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

/* a (the upper triangle of U^T R U, packed row by row) += w u u^T, written out: as a
 * loop over k >= j the compiler kept a load, a store and the loop's own count around
 * each of the 45 products (measured at x86 gcc -O2: 388 of a sample's ~520
 * instructions). */
static void accumulate(flowcal_real a[45], const flowcal_real u[9], flowcal_real w)
{
    flowcal_real wu;
    wu = w * u[0];
    a[0] += wu * u[0]; a[1] += wu * u[1]; a[2] += wu * u[2];
    a[3] += wu * u[3]; a[4] += wu * u[4]; a[5] += wu * u[5];
    a[6] += wu * u[6]; a[7] += wu * u[7]; a[8] += wu * u[8];
    wu = w * u[1];
    a[9] += wu * u[1]; a[10] += wu * u[2]; a[11] += wu * u[3];
    a[12] += wu * u[4]; a[13] += wu * u[5]; a[14] += wu * u[6];
    a[15] += wu * u[7]; a[16] += wu * u[8];
    wu = w * u[2];
    a[17] += wu * u[2]; a[18] += wu * u[3]; a[19] += wu * u[4];
    a[20] += wu * u[5]; a[21] += wu * u[6]; a[22] += wu * u[7];
    a[23] += wu * u[8];
    wu = w * u[3];
    a[24] += wu * u[3]; a[25] += wu * u[4]; a[26] += wu * u[5];
    a[27] += wu * u[6]; a[28] += wu * u[7]; a[29] += wu * u[8];
    wu = w * u[4];
    a[30] += wu * u[4]; a[31] += wu * u[5]; a[32] += wu * u[6];
    a[33] += wu * u[7]; a[34] += wu * u[8];
    wu = w * u[5];
    a[35] += wu * u[5]; a[36] += wu * u[6]; a[37] += wu * u[7];
    a[38] += wu * u[8];
    wu = w * u[6];
    a[39] += wu * u[6]; a[40] += wu * u[7]; a[41] += wu * u[8];
    wu = w * u[7];
    a[42] += wu * u[7]; a[43] += wu * u[8];
    wu = w * u[8];
    a[44] += wu * u[8];
}

size_t flowcal_normal_matrix(const flowcal_flow *flow, size_t n, const uint8_t *use,
                             const flowcal_norm *T, const flowcal_cw *weight_cw,
                             flowcal_weighting wt, flowcal_real kappa2, flowcal_real c2,
                             flowcal_real M[81])
{
    flowcal_real acc[45]; /* the upper triangle, as accumulate() packs it */
    size_t i, used = 0;
    int j, k, q;
    for (q = 0; q < 45; q++) {
        acc[q] = 0;
    }
    for (i = 0; i < n; i++) {
        flowcal_real m[2], md[2], u[9], wgt;
        if (use != NULL && (use[i] & 1u) == 0) {
            continue;
        }
        flowcal_normalize_point(T, &flow[i], m, md);
        wgt = flowcal_weight(weight_cw, wt, kappa2, c2, m, md);
        if (!(wgt > 0)) {
            continue;
        }
        flowcal_design_row(m, md, u);
        accumulate(acc, u, wgt);
        used++;
    }
    for (j = 0, q = 0; j < 9; j++) {
        for (k = j; k < 9; k++, q++) {
            M[j * 9 + k] = acc[q];
            M[k * 9 + j] = acc[q];
        }
    }
    return used;
}
