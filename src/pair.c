/* SPDX-License-Identifier: BSD-3-Clause */
/*
 * pair.c - the pair (C, W) of eq. (12): its 9-vector, normalisation, matrices,
 * change of image coordinates, and the pair of given key parameters (eqs. 10-11).
 */
#include "pair.h"

/* The entries of the 9-vector that carry a factor sqrt 2 (the off-diagonal ones), bit i
 * for entry i: c12, c13, c23 and w. */
#define CW_OFF_DIAGONAL 0x1D6u

#if defined(__OPTIMIZE_SIZE__) /* one loop each; written out, the -O2 build's are faster */
void flowcal_cw_to_vec(const flowcal_cw *cw, flowcal_real e[9])
{
    int i;
    for (i = 0; i < 9; i++) {
        const flowcal_real x = (i < 6) ? cw->c[i] : cw->w[i - 6];
        e[i] = ((CW_OFF_DIAGONAL >> i) & 1u) ? FLOWCAL_SQRT2 * x : x;
    }
}

void flowcal_cw_from_vec(const flowcal_real e[9], flowcal_cw *cw)
{
    int i;
    for (i = 0; i < 9; i++) {
        const flowcal_real x = ((CW_OFF_DIAGONAL >> i) & 1u) ? FLOWCAL_RSQRT2 * e[i] : e[i];
        if (i < 6) {
            cw->c[i] = x;
        } else {
            cw->w[i - 6] = x;
        }
    }
}
#else
void flowcal_cw_to_vec(const flowcal_cw *cw, flowcal_real e[9])
{
    e[0] = cw->c[0];
    e[1] = FLOWCAL_SQRT2 * cw->c[1];
    e[2] = FLOWCAL_SQRT2 * cw->c[2];
    e[3] = cw->c[3];
    e[4] = FLOWCAL_SQRT2 * cw->c[4];
    e[5] = cw->c[5];
    e[6] = FLOWCAL_SQRT2 * cw->w[0];
    e[7] = FLOWCAL_SQRT2 * cw->w[1];
    e[8] = FLOWCAL_SQRT2 * cw->w[2];
}

void flowcal_cw_from_vec(const flowcal_real e[9], flowcal_cw *cw)
{
    const flowcal_real h = FLOWCAL_RSQRT2;
    cw->c[0] = e[0];
    cw->c[1] = h * e[1];
    cw->c[2] = h * e[2];
    cw->c[3] = e[3];
    cw->c[4] = h * e[4];
    cw->c[5] = e[5];
    cw->w[0] = h * e[6];
    cw->w[1] = h * e[7];
    cw->w[2] = h * e[8];
}
#endif

int flowcal_cw_normalize(flowcal_cw *cw)
{
    flowcal_real e[9], big = 0, s2 = 0, k;
    int i;
    flowcal_cw_to_vec(cw, e);
    for (i = 0; i < 9; i++) {
        flowcal_real a = FLOWCAL_FABS(e[i]);
        big = a > big ? a : big;
    }
    if (!(big > 0) || !FLOWCAL_ISFINITE(big)) {
        return 0;
    }
    /* Scale by the largest entry first so that the sum of squares cannot overflow. */
    for (i = 0; i < 9; i++) {
        e[i] /= big;
        s2 += e[i] * e[i];
    }
    k = FLOWCAL_R(1) / FLOWCAL_SQRT(s2);
    for (i = 0; i < 9; i++) {
        e[i] *= k;
    }
    flowcal_cw_from_vec(e, cw);
    return 1;
}

void flowcal_cw_to_mat(const flowcal_cw *cw, flowcal_real C[9], flowcal_real W[9])
{
    C[0] = cw->c[0];
    C[1] = C[3] = cw->c[1];
    C[2] = C[6] = cw->c[2];
    C[4] = cw->c[3];
    C[5] = C[7] = cw->c[4];
    C[8] = cw->c[5];
    W[0] = W[4] = W[8] = 0;
    W[1] = -cw->w[2];
    W[3] = cw->w[2];
    W[2] = cw->w[1];
    W[6] = -cw->w[1];
    W[5] = -cw->w[0];
    W[7] = cw->w[0];
}

void flowcal_cw_from_mat(const flowcal_real C[9], const flowcal_real W[9],
                         flowcal_cw *cw)
{
    const flowcal_real h = FLOWCAL_R(0.5);
    /* Symmetric and antisymmetric parts, so a slightly asymmetric input is read as
     * the nearest valid pair. */
    cw->c[0] = C[0];
    cw->c[1] = h * (C[1] + C[3]);
    cw->c[2] = h * (C[2] + C[6]);
    cw->c[3] = C[4];
    cw->c[4] = h * (C[5] + C[7]);
    cw->c[5] = C[8];
    cw->w[0] = h * (W[7] - W[5]);
    cw->w[1] = h * (W[2] - W[6]);
    cw->w[2] = h * (W[3] - W[1]);
}

/* out = H^T A H for 3x3 row-major matrices; out may be A (A is read into A H first),
 * not H. */
static void congruence(const flowcal_real A[9], const flowcal_real H[9],
                       flowcal_real out[9])
{
    flowcal_real AH[9];
    int i, j, k;
    for (i = 0; i < 3; i++) {
        for (j = 0; j < 3; j++) {
            flowcal_real s = 0;
            for (k = 0; k < 3; k++) {
                s += A[3 * i + k] * H[3 * k + j];
            }
            AH[3 * i + j] = s;
        }
    }
    for (i = 0; i < 3; i++) {
        for (j = 0; j < 3; j++) {
            flowcal_real s = 0;
            for (k = 0; k < 3; k++) {
                s += H[3 * k + i] * AH[3 * k + j];
            }
            out[3 * i + j] = s;
        }
    }
}

void flowcal_cw_transform(const flowcal_cw *cw, const flowcal_real H[9],
                          flowcal_real wscale, flowcal_cw *out)
{
    /* in place, two matrices rather than four: flowcal_solve()'s stack is small */
    flowcal_real C[9], W[9];
    int i;
    flowcal_cw_to_mat(cw, C, W);
    congruence(C, H, C);
    congruence(W, H, W);
    for (i = 0; i < 9; i++) {
        W[i] *= wscale;
    }
    flowcal_cw_from_mat(C, W, out);
}

void flowcal_key_to_cw(const flowcal_key *k, flowcal_cw *cw)
{
    /* With A = diag(1, 1, -f) and B = Adot A^-1 = diag(0, 0, fdot/f):
     * W = A^T hat(v) A (eq. 11), so w = (-f v1, -f v2, v3); and C = A^T S A / 2 with
     * S = hat(v) hat(omega) + hat(omega) hat(v) + hat(v) B - B^T hat(v) (eq. 10)
     *   = omega v^T + v omega^T - 2 (v . omega) I + (fdot/f) [0 0 v2; 0 0 -v1; v2 -v1 0]. */
    const flowcal_real f = k->f, fd = k->fdot, *o = k->omega, *v = k->v;
    flowcal_real vo = v[0] * o[0] + v[1] * o[1] + v[2] * o[2];
    cw->c[0] = o[0] * v[0] - vo;
    cw->c[1] = FLOWCAL_R(0.5) * (o[0] * v[1] + v[0] * o[1]);
    cw->c[2] = FLOWCAL_R(-0.5) * (f * (o[0] * v[2] + v[0] * o[2]) + fd * v[1]);
    cw->c[3] = o[1] * v[1] - vo;
    cw->c[4] = FLOWCAL_R(-0.5) * (f * (o[1] * v[2] + v[1] * o[2]) - fd * v[0]);
    cw->c[5] = f * f * (o[2] * v[2] - vo);
    cw->w[0] = -f * v[0];
    cw->w[1] = -f * v[1];
    cw->w[2] = v[2];
}
