/* SPDX-License-Identifier: BSD-3-Clause */
/*
 * normalize.c - Hartley normalisation (docs/method.md): not in the paper, but without it the
 * algebraic fit loses an order of magnitude of accuracy, and single precision loses
 * even noise-free data.
 */
#include "normalize.h"
#include "stats.h"

static flowcal_real hyp(flowcal_real a, flowcal_real b)
{
    return FLOWCAL_SQRT(a * a + b * b);
}

flowcal_status flowcal_normalize_fit(const flowcal_flow *flow, size_t n,
                                     const uint8_t *use, flowcal_real *scratch,
                                     flowcal_norm *T)
{
    flowcal_real sx = 0, sy = 0, sd = 0, sv = 0, inv_n, med;
    size_t i, k = 0;
    for (i = 0; i < n; i++) {
        if (use == NULL || use[i]) {
            sx += flow[i].x;
            sy += flow[i].y;
            k++;
        }
    }
    if (k == 0) {
        return FLOWCAL_ERR_TOO_FEW_POINTS;
    }
    inv_n = FLOWCAL_R(1) / (flowcal_real)k;
    T->mx = sx * inv_n;
    T->my = sy * inv_n;
    for (i = 0, k = 0; i < n; i++) {
        flowcal_real sp;
        if (use != NULL && !use[i]) {
            continue;
        }
        sp = hyp(flow[i].u, flow[i].v);
        sd += hyp(flow[i].x - T->mx, flow[i].y - T->my);
        sv += sp;
        scratch[k++] = sp;
    }
    n = k;
    if (!FLOWCAL_ISFINITE(sd) || !FLOWCAL_ISFINITE(sv)) {
        return FLOWCAL_ERR_NONFINITE; /* finite inputs whose squares overflow */
    }
    if (!(sd > 0) || !(sv > 0)) {
        return FLOWCAL_ERR_DEGENERATE_DATA; /* coincident points, or no flow at all */
    }
    T->s = FLOWCAL_SQRT2 / (sd * inv_n);
    /* The median speed, so that a few wild outliers cannot shrink the inliers' flow
     * to nothing; the mean when more than half the samples do not move. */
    med = flowcal_select(scratch, n, n / 2u);
    if (!(med > 0)) {
        med = sv * inv_n;
    }
    T->tau = FLOWCAL_SQRT2 / (T->s * med);
    if (!FLOWCAL_ISFINITE(T->s) || !FLOWCAL_ISFINITE(T->tau) || !(T->s > 0) ||
        !(T->tau > 0)) {
        return FLOWCAL_ERR_NONFINITE;
    }
    return FLOWCAL_OK;
}

#if defined(__OPTIMIZE_SIZE__)
void flowcal_normalize_point(const flowcal_norm *T, const flowcal_flow *in, flowcal_real m[2],
                             flowcal_real md[2])
{
    flowcal_normalize_point_inline(T, in, m, md);
}
#endif

void flowcal_normalize_matrix(const flowcal_norm *T, flowcal_real H[9])
{
    H[0] = T->s;
    H[1] = 0;
    H[2] = -T->s * T->mx;
    H[3] = 0;
    H[4] = T->s;
    H[5] = -T->s * T->my;
    H[6] = 0;
    H[7] = 0;
    H[8] = 1;
}
