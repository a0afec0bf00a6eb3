/* SPDX-License-Identifier: BSD-3-Clause */
/*
 * egomotion.c - ego-motion with a known focal length (FLOWCAL_MODEL_KNOWN_FOCAL): the
 * pair LMedS found (eight-point samples and local optimisation by least-squares refits,
 * lmeds.c), its motion (essential.c), then Levenberg-Marquardt with Tukey's loss on the
 * Sampson distances over theta = (omega, two tangent angles of v) only, the pair built
 * from theta by eqs. (10)-(11) with f fixed and fdot = 0; the mask at inlier_k sigma;
 * the standard deviations by a spatial block jackknife of the least-squares fit on the
 * mask, as uncertainty.c does for the full model. Works in the calibration frame.
 *
 * Cost: the motion 3 passes over the inliers, each LM step one pass over all samples
 * (a Sampson distance, its derivative over the pair and 5 x 5 normal equations), the
 * mask one pass, the jackknife two (its box, then every sample into its cell's sums).
 * Against the model with f unknown this has no seed search, no second start, no
 * model choice, and 5 coordinates in the steps instead of 7.
 */
#include "egomotion.h"
#include "distance.h"
#include "essential.h"
#include "focal_doubt.h"
#include "foe.h"
#include "irls.h"
#include "normal_matrix.h"
#include "normalize.h"
#include "pair.h"
#include "stats.h"

/* Tukey's c in robust sigmas, as starts.c's (97.3% efficiency at the normal). */
#define EGO_TUKEY_C FLOWCAL_R(5.5)
#define EGO_LAMBDA0 FLOWCAL_R(1e-4) /* the first damping, relative to H's diagonal */
#define EGO_GRID 3                  /* the jackknife's cells per side */
#define EGO_MIN_CELLS 6             /* fewer cells with samples: s^2 H^-1 instead */

typedef char flowcal_ego_grid_is_3[(EGO_GRID * EGO_GRID == 9) ? 1 : -1];

/* Two unit vectors completing the unit v to an orthonormal basis. */
static void v_tangents(const flowcal_real v[3], flowcal_real t1[3], flowcal_real t2[3])
{
    /* t1 = v x e for the axis e least parallel to v, then t2 = v x t1 */
    const flowcal_real a0 = FLOWCAL_FABS(v[0]), a1 = FLOWCAL_FABS(v[1]),
                       a2 = FLOWCAL_FABS(v[2]);
    flowcal_real n;
    if (a0 <= a1 && a0 <= a2) {
        t1[0] = 0, t1[1] = v[2], t1[2] = -v[1];
    } else if (a1 <= a2) {
        t1[0] = -v[2], t1[1] = 0, t1[2] = v[0];
    } else {
        t1[0] = v[1], t1[1] = -v[0], t1[2] = 0;
    }
    n = FLOWCAL_SQRT(t1[0] * t1[0] + t1[1] * t1[1] + t1[2] * t1[2]);
    t1[0] /= n, t1[1] /= n, t1[2] /= n;
    t2[0] = v[1] * t1[2] - v[2] * t1[1];
    t2[1] = v[2] * t1[0] - v[0] * t1[2];
    t2[2] = v[0] * t1[1] - v[1] * t1[0];
}

/* The pair's derivative along theta at k, as nine numbers a column (c0..c5, w0..w2):
 * the pair is linear in omega for a given v and linear in v for a given omega (eqs.
 * 10-11 with fdot = 0), so each column is the pair of a basis direction. */
static void derivative(const flowcal_key *k, flowcal_ego_ws *ws)
{
    flowcal_key *d = &ws->next;
    flowcal_cw *p = &ws->cw, *base = &ws->base;
    int j, i;
    *d = *k;
    v_tangents(k->v, ws->t1, ws->t2);
    d->omega[0] = 0, d->omega[1] = 0, d->omega[2] = 0;
    flowcal_key_to_cw(d, base);
    /* d: k with omega = e_j (j < 3), then k with v = t1, t2 */
    for (j = 0; j < FLOWCAL_NQ; j++) {
        flowcal_real *col = &ws->D[(size_t)9 * (size_t)j];
        for (i = 0; i < 3; i++) {
            if (j < 3) {
                d->omega[i] = (i == j) ? FLOWCAL_R(1) : FLOWCAL_R(0);
            } else {
                d->omega[i] = k->omega[i];
                d->v[i] = ((j == 3) ? ws->t1 : ws->t2)[i];
            }
        }
        flowcal_key_to_cw(d, p);
        for (i = 0; i < 6; i++) {
            col[i] = p->c[i] - ((j < 3) ? base->c[i] : FLOWCAL_R(0));
        }
        for (i = 0; i < 3; i++) {
            col[6 + i] = (j < 3) ? FLOWCAL_R(0) : p->w[i];
        }
    }
}

/* H's upper triangle += w J J^T and g += w J d, written out (as loops the compiler
 * kept a load and a store around each product: H is in the workspace and may alias). */
typedef char flowcal_nq_is_5[(FLOWCAL_NQ == 5) ? 1 : -1];
static void accumulate(flowcal_real *H, flowcal_real *g, const flowcal_real J[FLOWCAL_NQ],
                       flowcal_real w, flowcal_real d)
{
#if defined(__OPTIMIZE_SIZE__)
    int a;
    for (a = 0; a < FLOWCAL_NQ; a++) {
        g[a] += (w * J[a]) * d;
    }
    flowcal_add_outer(H, J, FLOWCAL_NQ, w);
#else
    const flowcal_real j0 = J[0], j1 = J[1], j2 = J[2], j3 = J[3], j4 = J[4];
    flowcal_real wa;
    wa = w * j0;
    g[0] += wa * d;
    H[0] += wa * j0; H[1] += wa * j1; H[2] += wa * j2; H[3] += wa * j3; H[4] += wa * j4;
    wa = w * j1;
    g[1] += wa * d;
    H[6] += wa * j1; H[7] += wa * j2; H[8] += wa * j3; H[9] += wa * j4;
    wa = w * j2;
    g[2] += wa * d;
    H[12] += wa * j2; H[13] += wa * j3; H[14] += wa * j4;
    wa = w * j3;
    g[3] += wa * d;
    H[18] += wa * j3; H[19] += wa * j4;
    wa = w * j4;
    g[4] += wa * d;
    H[24] += wa * j4;
#endif
}

/* One sample's Gauss-Newton sums, weight w, into its cell of the 3 x 3 grid over
 * ws->lo + [0, ws->span): J = D^T Jp (Jp: the distance's derivative over the pair,
 * distance.h), then w J J^T and w J d. */
static void sample_sums(const flowcal_real m[2], const flowcal_real Jp[9], flowcal_real w,
                        flowcal_real d, flowcal_ego_sums *sums, const flowcal_ego_ws *ws)
{
    const flowcal_real *D = ws->D;
    flowcal_real J[FLOWCAL_NQ];
    int a, c0, c1;
    /* omega's columns have no W part (eq. 11) */
    for (a = 0; a < 3; a++) {
        const flowcal_real *col = &D[(size_t)9 * (size_t)a];
        J[a] = Jp[0] * col[0] + Jp[1] * col[1] + Jp[2] * col[2] + Jp[3] * col[3] +
               Jp[4] * col[4] + Jp[5] * col[5];
    }
    for (a = 3; a < FLOWCAL_NQ; a++) {
        const flowcal_real *col = &D[(size_t)9 * (size_t)a];
        J[a] = Jp[0] * col[0] + Jp[1] * col[1] + Jp[2] * col[2] + Jp[3] * col[3] +
               Jp[4] * col[4] + Jp[5] * col[5] + Jp[6] * col[6] + Jp[7] * col[7] +
               Jp[8] * col[8];
    }
    c0 = (int)((flowcal_real)EGO_GRID * (m[0] - ws->lo[0]) / ws->span[0]);
    c1 = (int)((flowcal_real)EGO_GRID * (m[1] - ws->lo[1]) / ws->span[1]);
    c0 = c0 < 0 ? 0 : (c0 > EGO_GRID - 1 ? EGO_GRID - 1 : c0);
    c1 = c1 < 0 ? 0 : (c1 > EGO_GRID - 1 ? EGO_GRID - 1 : c1);
    sums->filled[c0 * EGO_GRID + c1] += w;
    accumulate(sums->Hb[c0 * EGO_GRID + c1], sums->gb[c0 * EGO_GRID + c1], J, w, d);
    sums->wd2 += w * d * d;
}

/* The sums zeroed, or their totals over the cells into sums->H, g: H's upper triangle,
 * the only part accumulate() writes and chol5() reads. */
static void motion_cells(flowcal_ego_sums *sums, int total)
{
    int a, c, b;
    for (a = 0; a < FLOWCAL_NQ; a++) {
        for (c = a; c < FLOWCAL_NQ; c++) {
            flowcal_real t = 0;
            for (b = 0; b < EGO_GRID * EGO_GRID; b++) {
                t += sums->Hb[b][a * FLOWCAL_NQ + c];
                sums->Hb[b][a * FLOWCAL_NQ + c] = total ? sums->Hb[b][a * FLOWCAL_NQ + c]
                                                        : FLOWCAL_R(0);
            }
            sums->H[a * FLOWCAL_NQ + c] = t;
        }
    }
    for (a = 0; a < FLOWCAL_NQ; a++) {
        flowcal_real t = 0;
        for (b = 0; b < EGO_GRID * EGO_GRID; b++) {
            t += sums->gb[b][a];
            sums->gb[b][a] = total ? sums->gb[b][a] : FLOWCAL_R(0);
        }
        sums->g[a] = t;
    }
    for (b = 0; b < EGO_GRID * EGO_GRID && !total; b++) {
        sums->filled[b] = 0;
    }
    sums->wd2 = total ? sums->wd2 : FLOWCAL_R(0);
}

/* The gyro's omega as a Gaussian prior (ws->prior 0: none), in the data's units
 * (sigma^2 / gyro_sigma^2: the cost is the data's log-likelihood times sigma^2): its
 * cost at k, and its terms added to the totals of sums (may be NULL). Not inlined: its
 * two callers would each hold a copy. */
FLOWCAL_NOINLINE static flowcal_real motion_prior(const flowcal_key *k, flowcal_ego_sums *sums,
                          const flowcal_ego_ws *ws)
{
    flowcal_real cost = 0;
    int a;
    for (a = 0; a < 3 && ws->prior > 0; a++) {
        const flowcal_real e = k->omega[a] - ws->gyro[a];
        cost += FLOWCAL_R(0.5) * ws->prior * e * e;
        if (sums != NULL) {
            sums->H[a * FLOWCAL_NQ + a] += ws->prior;
            sums->g[a] += ws->prior * e;
        }
    }
    return cost;
}

/*
 * The cost at k: the sum of rho(d_i) over all samples, rho = d^2/2 for c2 = 0, else
 * Tukey's biweight with c^2 = c2. Into `sums` the Gauss-Newton normal equations with
 * the IRLS weight, each sample's into its cell (sample_sums(): the jackknife's cells,
 * motion_deviations()), and their totals; *used counts the samples with a positive
 * weight. Every sample's squared distance goes into cx->scratch (FLOWCAL_REAL_MAX where
 * it has none): the mask at the answer needs no pass of its own. cx restrict: nothing
 * here writes what it points to, so its frame stays in registers across the loop.
 */
static flowcal_real evaluate(const flowcal_ctx *restrict cx, const flowcal_key *k,
                             flowcal_real c2, flowcal_ego_sums *restrict sums,
                             size_t *used, flowcal_ego_ws *restrict ws)
{
    const flowcal_real kap = FLOWCAL_SQRT(cx->ks2);
    flowcal_cw *cw = &ws->ecw;
    flowcal_real cost = 0;
    size_t i, cnt = 0;
    derivative(k, ws);
    motion_cells(sums, 0);
    flowcal_key_to_cw(k, cw);
    for (i = 0; i < cx->n; i++) {
        flowcal_real m[2], md[2], gr[4], r, gg, sq, d, w, Jp[9];
        flowcal_parts p;
        flowcal_normalize_point(&cx->Tc, &cx->flow[i], m, md);
        /* r and its gradient over (x, y, kap u, kap v), as flowcal_residual_grad() */
        flowcal_residual_parts(cw, m, md, &p);
        r = flowcal_residual_of(&p, m);
        gr[0] = FLOWCAL_R(2) * p.cm[0] + p.wd[0];
        gr[1] = FLOWCAL_R(2) * p.cm[1] + p.wd[1];
        gr[2] = -kap * p.wm[0];
        gr[3] = -kap * p.wm[1];
        gg = gr[0] * gr[0] + gr[1] * gr[1] + gr[2] * gr[2] + gr[3] * gr[3];
        if (!(gg > 0)) {
            cx->scratch[i] = FLOWCAL_REAL_MAX;
            continue; /* no distance defined here */
        }
        sq = FLOWCAL_SQRT(gg);
        d = r / sq;
        cx->scratch[i] = d * d;
        if (c2 > 0) {
            const flowcal_real u = d * d / c2, v1 = FLOWCAL_R(1) - u;
            if (!(u < 1)) {
                cost += c2 / FLOWCAL_R(6);
                continue;
            }
            cost += c2 / FLOWCAL_R(6) * (FLOWCAL_R(1) - v1 * v1 * v1);
            w = v1 * v1;
        } else {
            cost += FLOWCAL_R(0.5) * d * d;
            w = 1;
        }
        cnt++;
        flowcal_distance_dpair(m, md, gr, sq, d, kap, Jp);
        sample_sums(m, Jp, w, d, sums, ws);
    }
    motion_cells(sums, 1);
    *used = cnt;
    return cost + motion_prior(k, sums, ws);
}

/* The Cholesky factor L of H + lambda diag(H) (H's upper triangle); 0 when that is not
 * positive definite to working precision (a pivot under 64 eps of its diagonal). */
static int chol5(const flowcal_real H[FLOWCAL_NQ * FLOWCAL_NQ], flowcal_real lambda,
                 flowcal_real L[FLOWCAL_NQ * FLOWCAL_NQ])
{
    int i, j, k;
    for (i = 0; i < FLOWCAL_NQ; i++) {
        for (j = 0; j <= i; j++) {
            flowcal_real s = H[j * FLOWCAL_NQ + i];
            for (k = 0; k < j; k++) {
                s -= L[i * FLOWCAL_NQ + k] * L[j * FLOWCAL_NQ + k];
            }
            if (i == j) {
                const flowcal_real dg = H[i * FLOWCAL_NQ + i];
                s += lambda * dg;
                if (!(s > FLOWCAL_R(64) * FLOWCAL_EPS * dg) || !FLOWCAL_ISFINITE(s)) {
                    return 0;
                }
                L[i * FLOWCAL_NQ + i] = FLOWCAL_SQRT(s);
            } else {
                L[i * FLOWCAL_NQ + j] = s / L[j * FLOWCAL_NQ + j];
            }
        }
    }
    return 1;
}

/* The Gauss-Newton step -(H + lambda diag(H))^-1 g of the sums' totals into ws->x; 0
 * when chol5() finds that matrix not positive definite. */
static int newton_step(const flowcal_ego_sums *at, flowcal_real lambda, flowcal_ego_ws *ws)
{
    int a;
    if (!chol5(at->H, lambda, ws->L)) {
        return 0;
    }
    for (a = 0; a < FLOWCAL_NQ; a++) {
        ws->x[a] = -at->g[a];
    }
    flowcal_chol_solve(ws->L, FLOWCAL_NQ, ws->x);
    return 1;
}

/* k moved by the step x (ws->t1, t2: the tangents at k). */
static void motion_step(const flowcal_key *k, const flowcal_real x[FLOWCAL_NQ],
                 const flowcal_ego_ws *ws, flowcal_key *out)
{
    flowcal_real v[3], nv;
    int i;
    *out = *k;
    for (i = 0; i < 3; i++) {
        out->omega[i] = k->omega[i] + x[i];
        v[i] = k->v[i] + x[3] * ws->t1[i] + x[4] * ws->t2[i];
    }
    nv = FLOWCAL_SQRT(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    for (i = 0; i < 3; i++) {
        out->v[i] = v[i] / nv;
    }
}

/*
 * Levenberg-Marquardt from *key on the cost of evaluate() over all samples (c2), at
 * most max_iterations steps; the answer into *key, its steps into cx->refine_it, its
 * equations cell by cell and their totals into ws->u.sums[*cur], and
 * *fresh 1 when cx->scratch holds its squared distances (the last pass was at it).
 * Stops when a step lowers the cost by less than 1e-2 cost / used (the estimate moved
 * by under a tenth of its standard deviation; refine.c's thirtieth changed no answer
 * on the bench's scenes or realbench's flows here, for 5% more instructions) or
 * opt->tolerance relative; and before a trial's pass when the quadratic model predicts
 * a drop under that bound (-g.x / 2 for the step x): the pass that only confirms a
 * converged answer is a fifth of the refinement's cost.
 */
FLOWCAL_NOINLINE static flowcal_status motion_refine(flowcal_ctx *cx, flowcal_real c2,
                                              flowcal_key *key, int *fresh, int *cur,
                                              flowcal_ego_ws *ws)
{
    const flowcal_options *opt = cx->opt;
    const uint32_t max_it = opt->max_iterations;
    flowcal_real *x = ws->x, cost, c1 = 0, lambda = EGO_LAMBDA0;
    size_t used, u1 = 0;
    uint32_t it;
    *cur = 0;
    cost = evaluate(cx, key, c2, &ws->u.sums[0], &used, ws);
    *fresh = 1; /* cx->scratch holds the distances at *key */
    if (used < FLOWCAL_MIN_POINTS) {
        return FLOWCAL_ERR_TOO_FEW_INLIERS;
    }
    for (it = 0; it < max_it; it++) {
        const flowcal_ego_sums *at = &ws->u.sums[*cur];
        flowcal_key *trial = &ws->trial;
        flowcal_real drop;
        int tries, accepted = 0;
        for (tries = 0; tries < 12 && !accepted; tries++) {
            if (newton_step(at, lambda, ws)) {
                if (!(-(at->g[0] * x[0] + at->g[1] * x[1] + at->g[2] * x[2] +
                        at->g[3] * x[3] + at->g[4] * x[4]) *
                          (flowcal_real)used >
                      FLOWCAL_R(2e-2) * cost)) {
                    break;
                }
                motion_step(key, x, ws, trial);
                c1 = evaluate(cx, trial, c2, &ws->u.sums[1 - *cur], &u1, ws);
                accepted = (c1 <= cost) && (u1 >= FLOWCAL_MIN_POINTS);
                *fresh = accepted;
                if (!accepted) {
                    derivative(key, ws); /* the trial's tangents went into ws */
                }
            }
            if (!accepted) {
                lambda *= FLOWCAL_R(10);
            }
        }
        if (!accepted) {
            break; /* no step lowers the cost: a minimum, to working precision */
        }
        drop = cost - c1;
        *key = *trial;
        *cur = 1 - *cur;
        cost = c1;
        used = u1;
        lambda = lambda > FLOWCAL_R(1e-9) ? lambda * FLOWCAL_R(0.1) : lambda;
        if (!(drop > opt->tolerance * cost) ||
            !(drop * (flowcal_real)used > FLOWCAL_R(1e-2) * cost)) {
            it++;
            break;
        }
    }
    ws->used = (flowcal_real)used;
    cx->refine_it += it;
    return FLOWCAL_OK;
}

/* The squared Sampson distances to k of all samples into cx->scratch (not with
 * box_only), and the box of the samples in cx->mask (the jackknife's grid, ws->lo and
 * ws->span). */
static void motion_distances(const flowcal_ctx *cx, const flowcal_key *k, int box_only,
                             flowcal_ego_ws *ws)
{
    const flowcal_real kappa2 = cx->ks2;
    flowcal_real lo[2] = {0, 0}, hi[2] = {0, 0};
    size_t i;
    int a, first = 1;
    flowcal_key_to_cw(k, &ws->cw);
    for (i = 0; i < cx->n; i++) {
        flowcal_real m[2], md[2];
        flowcal_normalize_point(&cx->Tc, &cx->flow[i], m, md);
        if (!box_only) {
            cx->scratch[i] = flowcal_distance2(&ws->cw, FLOWCAL_W_SAMPSON, kappa2, m, md);
        }
        if (cx->mask[i]) {
            for (a = 0; a < 2; a++) {
                lo[a] = (first || m[a] < lo[a]) ? m[a] : lo[a];
                hi[a] = (first || m[a] > hi[a]) ? m[a] : hi[a];
            }
            first = 0;
        }
    }
    for (a = 0; a < 2; a++) {
        ws->lo[a] = lo[a];
        ws->span[a] = (hi[a] - lo[a] > 0) ? hi[a] - lo[a] : FLOWCAL_R(1);
    }
}

/* The robust sigma of the distances in cx->scratch over cx->mask, floored at
 * rounding (cx->scratch reordered). */
static flowcal_real inlier_sigma(const flowcal_ctx *cx)
{
    const flowcal_real floor = flowcal_sigma_floor(cx->ks2);
    flowcal_real *d = cx->scratch, sg;
    size_t i, ni = 0;
    for (i = 0; i < cx->n; i++) {
        if (cx->mask[i]) {
            d[ni++] = d[i];
        }
    }
    if (ni < FLOWCAL_MIN_POINTS) {
        return floor;
    }
    sg = flowcal_robust_sigma(flowcal_select(d, ni, ni / 2u), ni);
    return sg > floor ? sg : floor;
}

/*
 * The standard deviations of omega and of v's angle into cx->sd[2..5], from the
 * refinement's equations at its answer cell by cell (ws->u.sums[cur]): the block
 * jackknife of the fit (uncertainty.c says why; the IRLS weights of the Tukey fit
 * stand for the mask, whose samples they weigh near 1), s^2 H^-1 when fewer than
 * EGO_MIN_CELLS cells hold samples, FLOWCAL_REAL_MAX where a cell holds a direction alone
 * (the data without it do not fix theta). Returns the jackknife's dispersion: the
 * mean over the coordinates of its variance over s^2 H^-1's (0 without it). The mean,
 * not the largest: on test_egomotion's clean scenes with outliers one coordinate
 * passes FLOWCAL_DOUBT_PHI in 31% of the solves (the jackknife of nine unequal cells is
 * noisy, and the outliers' residue near the band's edge adds to it), the mean in 13%;
 * on test_model_error's scenes with model error the mean passes it in 36 of 60, on
 * their control in 2, on TUM's plain flow in 14 of 15.
 */
FLOWCAL_NOINLINE static flowcal_real motion_deviations(flowcal_ctx *cx, int cur,
                                                       flowcal_ego_ws *ws)
{
    const flowcal_ego_sums *sm = &ws->u.sums[cur];
    const flowcal_real *H = sm->H, *g = sm->g;
    flowcal_real *L = ws->L, *x = ws->x, *mean = ws->mean, *m2 = ws->m2, *Hb = ws->Hb;
    flowcal_real cov[FLOWCAL_NQ], ratio[FLOWCAL_NQ] = {0, 0, 0, 0, 0}, s2;
    int a, b, j, held = 0, bad = 0;
    for (j = 0; j < FLOWCAL_NQ; j++) {
        mean[j] = 0;
        m2[j] = 0;
    }
    for (b = 0; FLOWCAL_WITH_UNCERTAINTY && b < EGO_GRID * EGO_GRID &&
                ws->used >= (flowcal_real)(4 * FLOWCAL_NQ);
         b++) {
        if (!(sm->filled[b] > 0)) {
            continue;
        }
        /* without the cell: H - H_b (the upper triangle), and the step
         * -(H - H_b)^-1 (g - g_b) */
        for (a = 0; a < FLOWCAL_NQ; a++) {
            for (j = a * FLOWCAL_NQ + a; j < (a + 1) * FLOWCAL_NQ; j++) {
                Hb[j] = H[j] - sm->Hb[b][j];
            }
        }
        for (a = 0; a < FLOWCAL_NQ; a++) {
            x[a] = sm->gb[b][a] - g[a];
        }
        if (!chol5(Hb, 0, L)) {
            bad = 1;
            break;
        }
        flowcal_chol_solve(L, FLOWCAL_NQ, x);
        held++;
        /* Welford: m2 += (x - old mean)(x - new mean), the diagonal */
        for (a = 0; a < FLOWCAL_NQ; a++) {
            const flowcal_real dx = x[a] - mean[a];
            mean[a] += dx / (flowcal_real)held;
            m2[a] += dx * (x[a] - mean[a]);
        }
    }
    for (a = 0; a < FLOWCAL_NQ; a++) {
        cov[a] = (held > 1) ? ((flowcal_real)held - FLOWCAL_R(1)) / (flowcal_real)held * m2[a]
                         : FLOWCAL_R(0);
    }
    /* s^2 H^-1, the diagonal of H^-1 column by column: the covariance with too few
     * cells, the jackknife's yardstick with enough */
    s2 = (ws->used > (flowcal_real)FLOWCAL_NQ) ? sm->wd2 / (ws->used - (flowcal_real)FLOWCAL_NQ)
                                              : FLOWCAL_R(0);
    if (!bad && (held < EGO_MIN_CELLS || s2 > 0)) {
        const int own = (held < EGO_MIN_CELLS), fact = chol5(H, 0, L);
        bad = own && !fact;
        for (a = 0; a < FLOWCAL_NQ && fact; a++) {
            for (j = 0; j < FLOWCAL_NQ; j++) {
                x[j] = (j == a) ? FLOWCAL_R(1) : FLOWCAL_R(0);
            }
            flowcal_chol_solve(L, FLOWCAL_NQ, x);
            if (own) {
                cov[a] = s2 * x[a];
            } else if (x[a] > 0) {
                ratio[a] = cov[a] / (s2 * x[a]);
            }
        }
    }
    for (a = 0; a < 3; a++) {
        cx->sd[2 + a] = bad ? FLOWCAL_REAL_MAX : FLOWCAL_SQRT(cov[a]);
    }
    /* v's angle: the two tangent angles' variances add (an isotropic error's RMS) */
    cx->sd[5] = bad ? FLOWCAL_REAL_MAX : FLOWCAL_SQRT(cov[3] + cov[4]);
    if (bad || held < EGO_MIN_CELLS || !(s2 > 0)) {
        return FLOWCAL_R(0);
    }
    return (ratio[0] + ratio[1] + ratio[2] + ratio[3] + ratio[4]) / FLOWCAL_R(FLOWCAL_NQ);
}

/* The start without LMedS: the least-squares pair of every sample (J1 by inverse
 * iteration, then one Sampson-weighted step), into ws->cw. */
FLOWCAL_NOINLINE static flowcal_status plain_fit(const flowcal_ctx *cx, flowcal_cw *out)
{
    flowcal_status st = flowcal_fit_step_warm(cx, NULL, FLOWCAL_R(0), NULL, out);
    if (st == FLOWCAL_OK) {
        flowcal_cw start = *out;
        st = flowcal_fit_step_warm(cx, NULL, FLOWCAL_R(0), &start, out);
    }
    return st;
}

/* The sum of rho over the squared distances in cx->scratch (at k), and k's prior. */
static flowcal_real scratch_cost(const flowcal_ctx *cx, flowcal_real c2, const flowcal_key *k,
                                 const flowcal_ego_ws *ws)
{
    flowcal_real cost = 0;
    size_t i;
    for (i = 0; i < cx->n; i++) {
        const flowcal_real d2 = cx->scratch[i];
        if (c2 > 0) {
            const flowcal_real v1 = FLOWCAL_R(1) - d2 / c2;
            cost += (v1 > 0) ? c2 / FLOWCAL_R(6) * (FLOWCAL_R(1) - v1 * v1 * v1)
                             : c2 / FLOWCAL_R(6);
        } else {
            cost += (d2 < FLOWCAL_REAL_MAX) ? FLOWCAL_R(0.5) * d2 : FLOWCAL_R(0);
        }
    }
    return cost + motion_prior(k, NULL, ws);
}

/*
 * With a gyro: one Gauss-Newton step over (omega, v) from the gyro's omega and LMedS's
 * v, taken when it lowers the cost (checked on the distances at the step, which the
 * mask needs anyway: one pass with the derivative, one without). omega starts where
 * the prior is and v where LMedS's fit with that omega put it, and the cost is all but
 * quadratic there: on the bench's scenes the answers are those of the
 * Levenberg-Marquardt to convergence (3-7 steps, 2.5x the instructions). *fresh, *cur
 * as motion_refine().
 */
FLOWCAL_NOINLINE static flowcal_status gyro_step(flowcal_ctx *cx, flowcal_real c2,
                                                 flowcal_key *key, int *fresh, int *cur,
                                                 flowcal_ego_ws *ws)
{
    const flowcal_ego_sums *at = &ws->u.sums[0];
    flowcal_real cost, *x = ws->x;
    size_t used;
    *cur = 0;
    cost = evaluate(cx, key, c2, &ws->u.sums[0], &used, ws);
    *fresh = 1;
    if (used < FLOWCAL_MIN_POINTS) {
        return FLOWCAL_ERR_TOO_FEW_INLIERS;
    }
    ws->used = (flowcal_real)used;
    if (newton_step(at, FLOWCAL_R(0), ws)) {
        flowcal_real c1;
        motion_step(key, x, ws, &ws->next);
        motion_distances(cx, &ws->next, 0, ws);
        c1 = scratch_cost(cx, c2, &ws->next, ws);
        *fresh = (c1 <= cost);
        if (*fresh) {
            *key = ws->next;
            cx->refine_it = 1;
        }
    }
    return FLOWCAL_OK;
}

/* The start with a gyro: its omega (the calibration frame's time unit tau, the paper's
 * frame) and the v of the pair cal (the calibration frame: W = A^T hat(v) A, eq. 11),
 * which LMedS fitted with that omega (foe.c). */
static flowcal_status gyro_key(const flowcal_ctx *cx, const flowcal_cw *cal, flowcal_key *key,
                               flowcal_ego_ws *ws)
{
    const flowcal_options *opt = cx->opt;
    int i;
    key->f = opt->focal * cx->T.s;
    key->fdot = 0;
    ws->gyro[0] = -opt->gyro[0] * cx->T.tau;
    ws->gyro[1] = -opt->gyro[1] * cx->T.tau;
    ws->gyro[2] = opt->gyro[2] * cx->T.tau;
    for (i = 0; i < 3; i++) {
        key->omega[i] = ws->gyro[i];
    }
    /* v3 >= 0 until the depths decide */
    return flowcal_v_of_pair(cal, key->f, 1, key->v) ? FLOWCAL_OK : FLOWCAL_ERR_NO_TRANSLATION;
}

void flowcal_egomotion(flowcal_ctx *cx, const flowcal_cw *fit, flowcal_real lm_sigma)
{
    const flowcal_options *opt = cx->opt;
    flowcal_ego_ws *ws = cx->ego_ws;
    flowcal_real *Hc = ws->Hc, sigma, c2;
    flowcal_cw *cal = &ws->cal, *start = &ws->start;
    flowcal_key *key = &cx->key;
    int j, fresh = 0, cur = 0, robust = (fit != NULL), gyro = opt->gyro_sigma > 0;
    if (cx->st != FLOWCAL_OK) {
        return;
    }
    if (fit == NULL) {
        cx->st = plain_fit(cx, start);
        if (cx->st != FLOWCAL_OK) {
            return;
        }
        fit = start;
    }
    /* the calibration frame: the normalised one centred on the principal point */
    cx->Tc = cx->T;
    cx->Tc.mx = opt->cx;
    cx->Tc.my = opt->cy;
    cx->ks2 = cx->kappa2;
    for (j = 0; j < 9; j++) {
        Hc[j] = (j % 4 == 0) ? FLOWCAL_R(1) : FLOWCAL_R(0);
    }
    Hc[2] = cx->T.s * (opt->cx - cx->T.mx);
    Hc[5] = cx->T.s * (opt->cy - cx->T.my);
    flowcal_cw_transform(fit, Hc, FLOWCAL_R(1), cal);
    ws->prior = 0;
    cx->st = gyro ? gyro_key(cx, cal, key, ws)
                  : flowcal_essential_motion(cx, cal, cx->mask, opt->focal * cx->T.s, key,
                                             &ws->motion);
    if (cx->st != FLOWCAL_OK) {
        return;
    }
    /* Tukey over all samples with the sigma of the motion's own distances over the
     * inliers: on TUM LMedS's, of the pair with f free, is up to 3x smaller, and the
     * cutoff then kept a wrong basin (v 10 degrees off where this one is 3.6); with a
     * gyro LMedS's pair is the motion's, and its sigma stands. Least squares without
     * LMedS. */
    motion_distances(cx, key, gyro && lm_sigma > 0, ws);
    sigma = (gyro && lm_sigma > 0) ? lm_sigma : inlier_sigma(cx);
    c2 = robust ? EGO_TUKEY_C * EGO_TUKEY_C * sigma * sigma : FLOWCAL_R(0);
    if (gyro) {
        const flowcal_real sg = opt->gyro_sigma * cx->T.tau;
        ws->prior = sigma * sigma / (sg * sg);
    }
    cx->refine_it = 0;
    /* With a gyro past 4 FLOWCAL_FOE_SUB samples, the step goes on to convergence:
     * LMedS's v is from its FLOWCAL_FOE_SUB samples, and with many more the minimum is
     * more of their sd away than a step covers (bench's scenes, v 0.41 against 0.34
     * degrees median error to convergence at n = 1000, 0.54 against 0.33 at 2000; at
     * 300 and 500 one step is as good). Called here, not from gyro_step(), so that
     * the two frames are not on the stack at once. */
    cx->st = gyro ? gyro_step(cx, c2, key, &fresh, &cur, ws) : FLOWCAL_OK;
    if (cx->st == FLOWCAL_OK && (!gyro || (fresh && cx->n > (size_t)4 * FLOWCAL_FOE_SUB))) {
        cx->st = motion_refine(cx, c2, key, &fresh, &cur, ws);
    }
    if (cx->st != FLOWCAL_OK) {
        return;
    }
    if (robust) {
        /* the mask at inlier_k sigma, unless that would leave too few */
        const flowcal_real thr2 = opt->inlier_k * opt->inlier_k * sigma * sigma;
        size_t i, kept = 0;
        if (!fresh) {
            motion_distances(cx, key, 0, ws);
        }
        for (i = 0; i < cx->n; i++) {
            kept += (cx->scratch[i] <= thr2) ? 1u : 0u;
        }
        if (kept >= FLOWCAL_MIN_POINTS) {
            for (i = 0; i < cx->n; i++) {
                cx->mask[i] = (cx->scratch[i] <= thr2) ? 1u : 0u;
            }
        }
    }
    for (j = 0; j < 7; j++) {
        cx->sd[j] = 0;
    }
    /* Model error the image shares: where the jackknife shows model error, the doubt
     * that the flow casts on the given f (focal_doubt.c; not with a gyro, whose prior
     * is the caller's statement of omega's error). Last: it reuses the workspace. */
#if FLOWCAL_WITH_SELF_CALIBRATION
    {
        const flowcal_real phi = motion_deviations(cx, cur, ws);
        if (phi > FLOWCAL_DOUBT_PHI && !gyro) {
            flowcal_focal_doubt(cx, phi, &ws->u.doubt, &ws->next, &ws->ecw);
        }
    }
#else
    (void)motion_deviations(cx, cur, ws);
#endif
}
