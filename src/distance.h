/* SPDX-License-Identifier: BSD-3-Clause */
/*
 * distance.h - the residual of eq. (12) of one sample and the distances of §7.4 built
 * on it. Inline: it is the innermost kernel of every pass over the data, and through a
 * call its parts would go through memory (93 instructions a distance at x86 gcc -O2).
 */
#ifndef FLOWCAL_DISTANCE_H
#define FLOWCAL_DISTANCE_H

#include "flowcal_internal.h"

/* C m, W mdot = w x mdot and W m = w x m for m = (m0, m1, 1), mdot = (md0, md1, 0). */
typedef struct flowcal_parts {
    flowcal_real cm[3], wd[3], wm[3];
} flowcal_parts;

static inline void flowcal_residual_parts_inline(const flowcal_cw *cw, const flowcal_real m[2],
                                                 const flowcal_real md[2], flowcal_parts *p)
{
    const flowcal_real *c = cw->c, *w = cw->w;
    p->cm[0] = c[0] * m[0] + c[1] * m[1] + c[2];
    p->cm[1] = c[1] * m[0] + c[3] * m[1] + c[4];
    p->cm[2] = c[2] * m[0] + c[4] * m[1] + c[5];
    p->wd[0] = -w[2] * md[1];
    p->wd[1] = w[2] * md[0];
    p->wd[2] = w[0] * md[1] - w[1] * md[0];
    p->wm[0] = w[1] - w[2] * m[1];
    p->wm[1] = w[2] * m[0] - w[0];
    p->wm[2] = w[0] * m[1] - w[1] * m[0];
}

/* Optimising for size, the compilers call it rather than inline it, and every file
 * that does would carry its own copy (238 bytes each on the Cortex-M4F at -Os, three
 * in the library): one copy then, in normal_matrix.c. */
#if defined(__OPTIMIZE_SIZE__)
void flowcal_residual_parts(const flowcal_cw *cw, const flowcal_real m[2],
                            const flowcal_real md[2], flowcal_parts *p);
#else
#define flowcal_residual_parts flowcal_residual_parts_inline
#endif

/* r = m.Cm + m.(W mdot) */
static inline flowcal_real flowcal_residual_of(const flowcal_parts *p,
                                               const flowcal_real m[2])
{
    return m[0] * (p->cm[0] + p->wd[0]) + m[1] * (p->cm[1] + p->wd[1]) + p->cm[2] + p->wd[2];
}

/* Residual r = m^T W mdot + m^T C m and the squared gradient norm g2 that divides r^2
 * in the chosen distance (g2 = 1 for FLOWCAL_W_NONE). */
static inline void flowcal_residual_inline(const flowcal_cw *cw, flowcal_weighting wt,
                                           flowcal_real kappa2, const flowcal_real m[2],
                                           const flowcal_real md[2], flowcal_real *r,
                                           flowcal_real *g2)
{
    flowcal_parts p;
    flowcal_real g0, g1;
    flowcal_residual_parts(cw, m, md, &p);
    g0 = FLOWCAL_R(2) * p.cm[0] + p.wd[0];
    g1 = FLOWCAL_R(2) * p.cm[1] + p.wd[1];
    *r = flowcal_residual_of(&p, m);
    switch (wt) {
    case FLOWCAL_W_SAMPSON:
        /* Sampson: gradient over the noisy x, y (g) and u, v (W^T m = -W m). */
        *g2 = g0 * g0 + g1 * g1 + kappa2 * (p.wm[0] * p.wm[0] + p.wm[1] * p.wm[1]);
        break;
    case FLOWCAL_W_PAPER: {
        /* delta of §7.4 as printed: all three components of 2Cm + W mdot and W m. */
        flowcal_real g2c = FLOWCAL_R(2) * p.cm[2] + p.wd[2];
        *g2 = g0 * g0 + g1 * g1 + g2c * g2c + p.wm[0] * p.wm[0] + p.wm[1] * p.wm[1] +
              p.wm[2] * p.wm[2];
        break;
    }
    default:
        *g2 = 1;
        break;
    }
}

/* Squared distance r^2 / g2, or FLOWCAL_REAL_MAX when g2 vanishes. */
static inline flowcal_real flowcal_distance2_inline(const flowcal_cw *cw,
                                                    flowcal_weighting wt,
                                                    flowcal_real kappa2,
                                                    const flowcal_real m[2],
                                                    const flowcal_real md[2])
{
    flowcal_real r, g2;
    flowcal_residual_inline(cw, wt, kappa2, m, md, &r, &g2);
    if (!(g2 > 0)) {
        return FLOWCAL_REAL_MAX;
    }
    return r * r / g2;
}

/* Optimising for size, one copy of each in normal_matrix.c, as flowcal_residual_parts():
 * inlined, every pass over the data carried its own (200-500 bytes each on the
 * Cortex-M4F at -Os, in eight files). */
#if defined(__OPTIMIZE_SIZE__)
void flowcal_residual(const flowcal_cw *cw, flowcal_weighting wt, flowcal_real kappa2,
                      const flowcal_real m[2], const flowcal_real md[2], flowcal_real *r,
                      flowcal_real *g2);
flowcal_real flowcal_distance2(const flowcal_cw *cw, flowcal_weighting wt,
                               flowcal_real kappa2, const flowcal_real m[2],
                               const flowcal_real md[2]);
#else
#define flowcal_residual flowcal_residual_inline
#define flowcal_distance2 flowcal_distance2_inline
#endif

/*
 * The derivative of one sample's Sampson distance d = r / |grad r| over the pair's nine
 * numbers p = (c0..c5, w0..w2): Jp = (a - (d / |grad|) G^T grad) / |grad|, with a =
 * dr/dp, G = dgrad/dp (both linear in the data), gr the gradient over (x, y, kap u,
 * kap v) as flowcal_residual_grad() gives it and sq its norm. A refinement turns it into
 * its parameters' Jacobian through the pair's derivative along them.
 */
static inline void flowcal_distance_dpair(const flowcal_real m[2], const flowcal_real md[2],
                                          const flowcal_real gr[4], flowcal_real sq,
                                          flowcal_real d, flowcal_real kap,
                                          flowcal_real Jp[9])
{
    const flowcal_real inv = FLOWCAL_R(1) / sq, t = d * inv;
    const flowcal_real g0 = t * gr[0], g1 = t * gr[1], g2 = t * kap * gr[2],
                       g3 = t * kap * gr[3];
    Jp[0] = (m[0] * m[0] - FLOWCAL_R(2) * m[0] * g0) * inv;
    Jp[1] = (FLOWCAL_R(2) * (m[0] * m[1] - m[1] * g0 - m[0] * g1)) * inv;
    Jp[2] = (FLOWCAL_R(2) * (m[0] - g0)) * inv;
    Jp[3] = (m[1] * m[1] - FLOWCAL_R(2) * m[1] * g1) * inv;
    Jp[4] = (FLOWCAL_R(2) * (m[1] - g1)) * inv;
    Jp[5] = inv;
    Jp[6] = (md[1] - g3) * inv;
    Jp[7] = (-md[0] + g2) * inv;
    Jp[8] = (md[0] * m[1] - md[1] * m[0] + md[1] * g0 - md[0] * g1 - m[1] * g2 + m[0] * g3) *
            inv;
}

#endif /* FLOWCAL_DISTANCE_H */
