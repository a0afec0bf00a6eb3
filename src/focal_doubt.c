/* SPDX-License-Identifier: BSD-3-Clause */
/*
 * focal_doubt.c - model error in a known focal length's ego-motion.
 *
 * Why. The block jackknife (uncertainty.c) sees errors that vary over the image; it
 * cannot see one that the whole image shares, and an uncorrected rolling shutter, a
 * tracker's bias or a finite difference over a large motion are of that kind. On TUM
 * fr1/desk's plain flow with the true f, 2 of 15 answers held the truth's omega and 2 its
 * v within 3 sd. What the model holds fixed is a check the flow can be put to, though:
 * fitted with f and fdot free, and with the rows of a rolling shutter reading a rotation
 * that changes, it moves omega and v where such an error acts on them. So, as AUTO
 * doubts a constant focal length by the shift a zoom would make (model.c), the
 * known-focal answer is doubted by the shift that freeing these makes, weighted as AUTO
 * weights it, 1 - 1/phi with phi the jackknife's dispersion (the evidence of model
 * error; egomotion.c asks only beyond FLOWCAL_DOUBT_PHI).
 *
 * The shutter's coordinates. A rolling shutter reads row y at t + g y (g the line
 * delay). Its first-order effects on a sample's velocity: the factor 1 / (1 + g mdot_y)
 * on it (rolling_shutter.c), and with the angular velocity changing at a rate alpha,
 * the velocity of the rotation omega + g y alpha (beta = g alpha: the rotation's field
 * at the sample times its row, for the three axes). With the rotation constant over
 * the readout only the factor is left; positions need nothing (rolling_shutter.c).
 * Freeing them moves (omega, v) toward what the correction from tracks gives (section 8
 * of docs/method.md): on TUM's plain flow, the shift from the tracks' correction, taken
 * as doubt, covers omega on 14 and v on 15 of the 15.
 *
 * What. Gauss-Newton steps from the answer on the least-squares normal equations of the
 * Sampson distances on the mask over the eleven coordinates (the derivative of the pair
 * along the free model's, param.c; the derivative of the residual along the velocity
 * for the shutter's), Jacobi-scaled: one for each combination of the three nuisances
 * freed (f and fdot, the changing rotation, the line delay), the rest held, and each
 * quantity takes the largest shift of the seven (flowcal_focal_doubt()). Steps and not
 * refinements: the quadratic model at the answer is what the jackknife reads too, and a
 * refinement of the free model leaves for another basin (TUM: v 140-170 degrees off on
 * 5 of 15 flows).
 *
 * Cost: one pass over the mask (a residual, its derivative over the pair, eleven
 * coordinates' sums), seven 11 x 11 Cholesky factors (M4F: 0.24 M instructions in
 * all at n = 200); egomotion.c calls it only where the jackknife's dispersion shows
 * model error, so flow that meets the noise model seldom pays it (2 of ICOUNT's 12
 * scenes with 25% outliers, whose residue the jackknife partly sees as such).
 */
#include "focal_doubt.h"
#include "distance.h"
#include "normal_matrix.h"
#include "normalize.h"
#include "pair.h"
#include "param.h"
#include "stats.h"

#if FLOWCAL_WITH_SELF_CALIBRATION /* the whole file (flowcal_config.h) */

#define NPD FLOWCAL_DOUBT_NP

/* The coordinates each step holds (bit a: coordinate a): f and fdot are 0 and 1, the
 * changing rotation 7 to 9, the line delay 10. */
#define HOLD_F 0x003u
#define HOLD_ROTATION 0x380u
#define HOLD_DELAY 0x400u
static const unsigned block[3] = {HOLD_F, HOLD_ROTATION, HOLD_DELAY};
typedef char flowcal_doubt_np_is_11[(NPD == 11) ? 1 : -1];

/* The shutter's velocity fields at the sample (m, md; calibration frame, focal f): the
 * rotation's field about each axis j times the row m[1], B[j], and the line delay's,
 * B[3] = -md md[1] (the factor 1 / (1 + g md[1]) at g = 0; rolling_shutter.c). Any basis
 * of that space gives the same step. */
static void shutter_field(const flowcal_real m[2], const flowcal_real md[2], flowcal_real f,
                          flowcal_real B[4][2])
{
    const flowcal_real x = m[0], y = m[1], xy = x * y / f;
    B[0][0] = y * xy;
    B[0][1] = y * (f + y * y / f);
    B[1][0] = -y * (f + x * x / f);
    B[1][1] = -y * xy;
    B[2][0] = y * y;
    B[2][1] = -y * x;
    B[3][0] = -md[0] * md[1];
    B[3][1] = -md[1] * md[1];
}

/* The Cholesky factor of the n x n A (full, symmetric) in its lower triangle, in place;
 * 0 when A is not positive definite to working precision. */
static int cholesky(flowcal_real *A, int n)
{
    int i, j, k;
    for (j = 0; j < n; j++) {
        flowcal_real s = A[j * n + j];
        for (k = 0; k < j; k++) {
            s -= A[j * n + k] * A[j * n + k];
        }
        if (!(s > FLOWCAL_EPS * FLOWCAL_R(64))) {
            return 0; /* the scaled diagonal is 1: a relative pivot */
        }
        A[j * n + j] = FLOWCAL_SQRT(s);
        for (i = j + 1; i < n; i++) {
            flowcal_real t = A[i * n + j];
            for (k = 0; k < j; k++) {
                t -= A[i * n + k] * A[j * n + k];
            }
            A[i * n + j] = t / A[j * n + j];
        }
    }
    return 1;
}

/* The normal equations of the Sampson distances over the mask into ws->H (upper
 * triangle), ws->g; the samples used. */
FLOWCAL_NOINLINE static size_t doubt_sums(const flowcal_ctx *cx, const flowcal_cw *cw,
                                          flowcal_doubt_ws *ws)
{
    const flowcal_real kap = FLOWCAL_SQRT(cx->ks2), f = cx->key.f;
    flowcal_real *H = ws->H, *g = ws->g, *Jp = ws->Jp, *J = ws->J, (*B)[2] = ws->B;
    size_t i, used = 0;
    int a, b, q;
    for (a = 0; a < NPD * NPD; a++) {
        H[a] = 0;
    }
    for (a = 0; a < NPD; a++) {
        g[a] = 0;
    }
    for (i = 0; i < cx->n; i++) {
        flowcal_real m[2], md[2], gr[4], wm[2], r, gg, sq, d;
        if (!cx->mask[i]) {
            continue;
        }
        flowcal_normalize_point(&cx->Tc, &cx->flow[i], m, md);
        flowcal_residual_grad(cw, kap, m, md, &r, gr);
        /* W m (distance.h's wm): r's derivative along the velocity is -W m */
        wm[0] = cw->w[1] - cw->w[2] * m[1];
        wm[1] = cw->w[2] * m[0] - cw->w[0];
        gg = gr[0] * gr[0] + gr[1] * gr[1] + gr[2] * gr[2] + gr[3] * gr[3];
        if (!(gg > 0)) {
            continue;
        }
        sq = FLOWCAL_SQRT(gg);
        d = r / sq;
        flowcal_distance_dpair(m, md, gr, sq, d, kap, Jp);
        for (a = 0; a < FLOWCAL_NP; a++) {
            flowcal_real s = 0;
            for (q = 0; q < 9; q++) {
                s += Jp[q] * ws->D[q * FLOWCAL_NP + a];
            }
            J[a] = s;
        }
        /* the shutter moves the velocity by B: r moves by -W m . B (r's velocity term
         * is m . (w x mdot) = -mdot . (w x m)) */
        shutter_field(m, md, f, B);
        for (a = 0; a < 4; a++) {
            J[FLOWCAL_NP + a] = -(wm[0] * B[a][0] + wm[1] * B[a][1]) / sq;
        }
        for (a = 0; a < NPD; a++) {
            for (b = a; b < NPD; b++) {
                H[a * NPD + b] += J[a] * J[b];
            }
            g[a] += J[a] * d;
        }
        used++;
    }
    return used;
}

/* The step with the coordinates whose bit is set in `held` held at 0 (ws->H: the
 * scaled equations in its upper triangle, ws->g their scaled gradient, ws->sc the
 * scaling), in ws->x; 0 when the free block is not positive definite. The factor goes
 * into H's lower triangle and diagonal, so the upper triangle serves every call. */
static int doubt_step(flowcal_doubt_ws *ws, unsigned held)
{
    flowcal_real *H = ws->H, *x = ws->x, *sc = ws->sc;
    int a, b;
    for (a = 0; a < NPD; a++) {
        const unsigned ha = (held >> a) & 1u;
        for (b = 0; b < a; b++) {
            H[a * NPD + b] = (ha | ((held >> b) & 1u)) ? FLOWCAL_R(0) : H[b * NPD + a];
        }
        H[a * NPD + a] = 1; /* Jacobi-scaled */
        x[a] = ha ? FLOWCAL_R(0) : -ws->g[a];
    }
    if (!cholesky(H, NPD)) {
        return 0;
    }
    flowcal_chol_solve(H, NPD, x);
    for (a = 0; a < NPD; a++) {
        x[a] *= sc[a];
    }
    return 1;
}

/* The squared shifts of omega (per component) and of v (the chord between the unit
 * directions: the angle to first order, the order the jackknife's tangent angles are
 * taken to) that the step ws->x makes, each into ws->s2 where it is larger; 0 when the
 * step leaves f's range (the flow does not fix f). */
static int largest_shift(const flowcal_key *k, flowcal_key *key2, flowcal_doubt_ws *ws)
{
    flowcal_real *s2 = ws->s2, v2 = 0;
    int a;
    if (!flowcal_param_step(k, ws->x, FLOWCAL_MODEL_FREE, key2, &ws->dir)) {
        return 0;
    }
    for (a = 0; a < 3; a++) {
        const flowcal_real dw = key2->omega[a] - k->omega[a], dv = key2->v[a] - k->v[a];
        s2[a] = (dw * dw > s2[a]) ? dw * dw : s2[a];
        v2 += dv * dv;
    }
    s2[3] = (v2 > s2[3]) ? v2 : s2[3];
    return 1;
}

/*
 * Every combination of the nuisances freed, the largest shift of each quantity taken:
 * each is a way the model can be wrong; together one can cancel another's shift (TUM
 * k5 s1: omega's shift with f and the rotation free a third of f's alone), and reach
 * what none does alone; and the largest over every combination cannot shrink when a
 * nuisance is added, which the largest over a few chosen ones did (TUM k4 s1: v's
 * shift with all free a fifth of that with f and the rotation). Measured on realbench's
 * known-focal rows, within 3 sd of omega / v of 15: TUM plain, f alone 9 / 8, f and
 * the rotation apart and together 13 / 13, every combination of the three 14 / 14;
 * RS-corrected 11 / 13, 15 / 15, 15 / 15; the synthetic control unchanged (34 / 34
 * of 36).
 */
void flowcal_focal_doubt(flowcal_ctx *cx, flowcal_real phi, flowcal_doubt_ws *ws,
                         flowcal_key *key2, flowcal_cw *cw)
{
    const flowcal_key *k = &cx->key;
    flowcal_real *H = ws->H, *g = ws->g, *sc = ws->sc, *s2 = ws->s2, w;
    int a, b, q;
    flowcal_param_derivative(k, FLOWCAL_MODEL_FREE, ws->D, &ws->dir);
    flowcal_key_to_cw(k, cw);
    if (doubt_sums(cx, cw, ws) < (size_t)(4 * NPD)) {
        return;
    }
    /* Jacobi-scaled: the coordinates' units differ by orders */
    for (a = 0; a < 4; a++) {
        s2[a] = 0;
    }
    for (a = 0; a < NPD; a++) {
        if (!(H[a * NPD + a] > 0)) {
            return;
        }
        sc[a] = FLOWCAL_R(1) / FLOWCAL_SQRT(H[a * NPD + a]);
    }
    for (a = 0; a < NPD; a++) {
        for (b = a + 1; b < NPD; b++) {
            H[a * NPD + b] *= sc[a] * sc[b];
        }
        g[a] *= sc[a];
    }
    /* every combination of the three freed (f and fdot, the changing rotation, the line
     * delay), the others held: bit j of q frees block j */
    for (q = 1; q < 8; q++) {
        unsigned held = 0;
        for (a = 0; a < 3; a++) {
            held |= ((q >> a) & 1) ? 0u : block[a];
        }
        if (doubt_step(ws, held)) {
            (void)largest_shift(k, key2, ws);
        }
    }
    w = FLOWCAL_R(1) - FLOWCAL_R(1) / phi;
    for (a = 0; a < 4; a++) {
        flowcal_real *sd = &cx->sd[(a < 3) ? 2 + a : 5];
        if (*sd < FLOWCAL_REAL_MAX) {
            const flowcal_real var = *sd * *sd + w * s2[a];
            /* a shift past the range of reals: the direction is not fixed */
            *sd = (var < FLOWCAL_REAL_MAX) ? FLOWCAL_SQRT(var) : FLOWCAL_REAL_MAX;
        }
    }
}

#endif /* FLOWCAL_WITH_SELF_CALIBRATION */
