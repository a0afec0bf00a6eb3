/* SPDX-License-Identifier: BSD-3-Clause */
/*
 * irls.c - least-squares estimates of pi(C, W): J1, the eigenvector of U^T U (§7.2),
 * then iteratively reweighted least squares (§7.5): reweight by the current estimate's
 * gradient, take the smallest eigenvector of U^T R U, enforce eq. (13), repeat.
 */
#include "irls.h"
#include "constraint.h"
#include "jacobi.h"
#include "normal_matrix.h"
#include "normalize.h"
#include "pair.h"
#include "stats.h"

#if FLOWCAL_WITH_SELF_CALIBRATION /* J1 and IRLS by eigen-solve (flowcal_config.h) */
/*
 * One step of iterative refinement of the smallest eigenvector e of M = sum w u u^T,
 * with M's other eigenpairs as the preconditioner: g = sum w u (u . e), recomputed from
 * the data, and e <- e - sum_k v_k (v_k . g) / lambda_k. Rounding M costs eps ||M|| in
 * every direction, so the eigenvector of the stored M is off by eps cond(U)^2; the
 * residuals u . e err like noise on the data instead, which the weak directions see
 * only through sqrt(lambda_k): the refined e is good to about eps cond(U). That is the
 * difference between 1e-3 and 1e-4 focal error in single precision.
 */
static void polish_eigenvector(const flowcal_ctx *cx, const uint8_t *use,
                               const flowcal_cw *weights, flowcal_real e[9],
                               flowcal_fit_ws *ws)
{
    const flowcal_flow *flow = cx->flow;
    const size_t n = cx->n;
    const flowcal_norm *T = &cx->T;
    const flowcal_weighting wt = cx->wt;
    const flowcal_real kappa2 = cx->kappa2, c2 = 0;
    const flowcal_real *eval = ws->u.eig.eval, *evec = ws->u.eig.evec;
    /* the sample and its row in the workspace (they go through memory to the calls
     * anyway); the sums g stay local, where they need not be */
    flowcal_real g[9] = {0, 0, 0, 0, 0, 0, 0, 0, 0}, norm2 = 0, k;
    flowcal_real *m = ws->smp.m, *md = ws->smp.md, *u = ws->smp.row;
    size_t i;
    int j, q;
    for (i = 0; i < n; i++) {
        flowcal_real r = 0, wgt;
        if (use != NULL && (use[i] & 1u) == 0) {
            continue;
        }
        flowcal_normalize_point(T, &flow[i], m, md);
        wgt = flowcal_weight(weights, wt, kappa2, c2, m, md);
        if (!(wgt > 0)) {
            continue;
        }
        flowcal_design_row(m, md, u);
        for (j = 0; j < 9; j++) {
            r += u[j] * e[j];
        }
        r *= wgt;
        for (j = 0; j < 9; j++) {
            g[j] += r * u[j];
        }
    }
    for (q = 1; q < 9; q++) {
        const flowcal_real *v = &evec[9u * (size_t)q];
        flowcal_real vg = 0;
        for (j = 0; j < 9; j++) {
            vg += v[j] * g[j];
        }
        vg /= eval[q];
        for (j = 0; j < 9; j++) {
            e[j] -= vg * v[j];
        }
    }
    for (j = 0; j < 9; j++) {
        norm2 += e[j] * e[j];
    }
    k = FLOWCAL_R(1) / FLOWCAL_SQRT(norm2);
    for (j = 0; j < 9; j++) {
        e[j] *= k;
    }
}

/* The pair from the smallest eigenvector in the fit's arrays (the last step's),
 * polished by polish_eigenvector() against the weights that step used (NULL: none)
 * when polish is set, with eq. (13) enforced. */
static flowcal_status irls_finish(const flowcal_ctx *cx, const uint8_t *use,
                                  const flowcal_cw *weights, int polish, flowcal_cw *out)
{
    flowcal_fit_ws *ws = cx->fit_ws;
    flowcal_real *e = ws->e;
    int j;
    for (j = 0; j < 9; j++) {
        e[j] = ws->u.eig.evec[j];
    }
    if (polish) {
        polish_eigenvector(cx, use, weights, e, ws);
    }
    flowcal_cw_from_vec(e, out);
    return flowcal_enforce(out);
}

/* One fit of the weighted normal matrix (weights NULL: J1's, all 1): its smallest
 * eigenvector, eq. (13) enforced. */
static flowcal_status irls_step(const flowcal_ctx *cx, const uint8_t *use,
                                const flowcal_cw *weights, int polish, flowcal_cw *out)
{
    flowcal_fit_ws *ws = cx->fit_ws;
    const flowcal_real tol = cx->opt->degeneracy_tol;
    flowcal_real *M = ws->M, *eval = ws->u.eig.eval, *evec = ws->u.eig.evec;
    flowcal_status st;
    size_t used = flowcal_normal_matrix_ws(cx, use, weights, 0, M, &ws->smp);
    if (used < FLOWCAL_MIN_POINTS) {
        return FLOWCAL_ERR_TOO_FEW_INLIERS;
    }
    st = flowcal_eigen9(M, eval, evec, cx->eig_work);
    if (st != FLOWCAL_OK) {
        return st;
    }
    /* A second eigenvalue as small as the first, relative to the largest, means a
     * null space of dimension two or more: the data fix no unique pi(C, W) (planar
     * scene, pure rotation, collinear points). Eigenvalues are squared singular
     * values, hence tol^2; with tol near sqrt(eps) this is rounding level. */
    if (!(eval[1] > tol * tol * eval[8])) {
        return FLOWCAL_ERR_DEGENERATE_DATA;
    }
    return irls_finish(cx, use, weights, polish, out);
}

#endif /* FLOWCAL_WITH_SELF_CALIBRATION */

/*
 * The smallest eigenvector of M near a known e by inverse iteration: x <- M^-1 x, with
 * M's Cholesky factor (a 9x9 factorisation and two triangular solves, ~40x cheaper
 * than a Jacobi solve). Each step shrinks the error by lambda1 / lambda2; from an
 * estimate of the previous weights that is well under 0.1 on any data that fix the
 * pair, so WARM_STEPS steps reach the eigenvector to the noise. A ridge of 64 eps
 * trace(M) keeps the factorisation positive when lambda1 is zero to rounding (exact
 * data); it is far below lambda2, so it does not move the vector. Returns 0 when M is
 * not positive definite even so (a sample set that fixes nothing).
 */
#define WARM_STEPS 2
/* From no estimate (e all equal), the steps that reach the eigenvector when lambda2 is
 * only three times lambda1 (3^-8 = 1.5e-4): the error of any start shrinks alike. */
#define COLD_STEPS 8
/* not inlined: its registers would sit under flowcal_normal_matrix_ws() in its caller */
FLOWCAL_NOINLINE static int inverse_iteration(const flowcal_real M[81], flowcal_real e[9],
                                              flowcal_real L[81], int steps)
{
    flowcal_real tr = 0, ridge;
    int i, j, k, it;
    for (i = 0; i < 81; i++) {
        L[i] = 0;
    }
    for (i = 0; i < 9; i++) {
        tr += M[i * 9 + i];
    }
    ridge = FLOWCAL_R(64) * FLOWCAL_EPS * tr;
    for (i = 0; i < 9; i++) {
        for (j = 0; j <= i; j++) {
            flowcal_real s = M[i * 9 + j] + ((i == j) ? ridge : FLOWCAL_R(0));
            for (k = 0; k < j; k++) {
                s -= L[i * 9 + k] * L[j * 9 + k];
            }
            if (i == j) {
                if (!(s > 0) || !FLOWCAL_ISFINITE(s)) {
                    return 0;
                }
                L[i * 9 + i] = FLOWCAL_SQRT(s);
            } else {
                L[i * 9 + j] = s / L[j * 9 + j];
            }
        }
    }
    for (it = 0; it < steps; it++) {
        flowcal_real norm2 = 0, inv;
#if defined(__OPTIMIZE_SIZE__)
        flowcal_chol_solve(L, 9, e); /* the same loops, one copy */
#else
        for (i = 0; i < 9; i++) { /* L y = e */
            for (k = 0; k < i; k++) {
                e[i] -= L[i * 9 + k] * e[k];
            }
            e[i] /= L[i * 9 + i];
        }
        for (i = 8; i >= 0; i--) { /* L^T x = y */
            for (k = i + 1; k < 9; k++) {
                e[i] -= L[k * 9 + i] * e[k];
            }
            e[i] /= L[i * 9 + i];
        }
#endif
        for (i = 0; i < 9; i++) {
            norm2 += e[i] * e[i];
        }
        if (!(norm2 > 0) || !FLOWCAL_ISFINITE(norm2)) {
            return 0;
        }
        inv = FLOWCAL_R(1) / FLOWCAL_SQRT(norm2);
        for (i = 0; i < 9; i++) {
            e[i] *= inv;
        }
    }
    return 1;
}

flowcal_status flowcal_fit_step_warm(const flowcal_ctx *cx, const uint8_t *use,
                                     flowcal_real c2, const flowcal_cw *start,
                                     flowcal_cw *cw)
{
    flowcal_fit_ws *ws = cx->fit_ws;
    flowcal_real *M = ws->M, *e = ws->e;
    if (flowcal_normal_matrix_ws(cx, use, start, c2, M, &ws->smp) < FLOWCAL_MIN_POINTS) {
        return FLOWCAL_ERR_TOO_FEW_INLIERS;
    }
    if (start != NULL) {
        flowcal_cw_to_vec(start, e);
    } else {
        int i;
        for (i = 0; i < 9; i++) {
            e[i] = FLOWCAL_R(1) / FLOWCAL_R(3);
        }
    }
    if (!inverse_iteration(M, e, ws->u.L, (start != NULL) ? WARM_STEPS : COLD_STEPS)) {
        return FLOWCAL_ERR_DEGENERATE_DATA;
    }
    flowcal_cw_from_vec(e, cw);
    return flowcal_enforce(cw);
}

#if FLOWCAL_WITH_SELF_CALIBRATION
flowcal_status flowcal_fit(const flowcal_ctx *cx, const uint8_t *use, uint32_t max_steps,
                           flowcal_cw *cw, uint32_t *iterations)
{
    const flowcal_options *opt = cx->opt;
    flowcal_fit_ws *ws = cx->fit_ws;
    flowcal_status st;
    uint32_t it = 0;

    /* The eigenvector's polish (a pass over the data) matters for the estimate that is
     * kept, not for the steps between: each reweights from the last, so the steps go
     * unpolished and the last one is polished after the loop (at n = 2000, 2
     * polishing passes of 8 where every step had one). */
    const int irls = opt->estimator != FLOWCAL_EST_J1;
    flowcal_cw *prev = &ws->prev; /* the weights of the last step: J1's (none) until IRLS */
    flowcal_cw *next = &ws->next;
    flowcal_real *e0 = ws->e0, *e1 = ws->e1;
    const flowcal_cw *pw = NULL;
    st = irls_step(cx, use, NULL, !irls, cw);
    if (st == FLOWCAL_OK && irls) {
        for (it = 1; it <= max_steps; it++) {
            flowcal_real dot = 0;
            int i;
            st = irls_step(cx, use, cw, 0, next);
            if (st != FLOWCAL_OK) {
                break;
            }
            *prev = *cw;
            pw = prev;
            flowcal_cw_to_vec(cw, e0);
            flowcal_cw_to_vec(next, e1);
            for (i = 0; i < 9; i++) {
                dot += e0[i] * e1[i];
            }
            *cw = *next;
            /* Both unit vectors; the eigenvector's sign is arbitrary. */
            if (FLOWCAL_R(1) - FLOWCAL_FABS(dot) <= opt->tolerance) {
                break;
            }
        }
        if (it > max_steps) {
            it = max_steps;
        }
        if (st == FLOWCAL_OK) {
            /* the last step's eigenvector, with the weights it was computed with */
            st = irls_finish(cx, use, pw, 1, cw);
        }
    }
    if (iterations != NULL) {
        *iterations = it;
    }
    return st;
}
#endif /* FLOWCAL_WITH_SELF_CALIBRATION */
