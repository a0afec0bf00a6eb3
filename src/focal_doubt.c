/* SPDX-License-Identifier: BSD-3-Clause */
/*
 * focal_doubt.c - model error in a known focal length's ego-motion.
 *
 * Why. The block jackknife (uncertainty.c) sees errors that vary over the image; it
 * cannot see one that the whole image shares, and an uncorrected rolling shutter, a
 * tracker's bias or a finite difference over a large motion are of that kind. On TUM
 * fr1/desk's plain flow with the true f, 2 of 15 answers held the truth's omega and 2 its
 * v within 3 sd. A known f is a check the data can be put to, though: the model with f
 * free, fitted to the same flow, moves f, omega and v together where such an error acts
 * on them. So, as AUTO doubts a constant focal length by the shift a zoom would make
 * (model.c), the known-focal answer is doubted by the shift that freeing f would make,
 * weighted by the evidence for it, 1 - 1/z^2 with z the shift of f in its jackknife sd.
 *
 * What. One Gauss-Newton step from the answer of the model with f and fdot free: the
 * least-squares normal equations on the mask (uncertainty.c's block sums, which also give
 * the jackknife sd of f), x = -H^-1 g. One step and not a refinement: the quadratic model
 * at the answer is what the jackknife reads too, and a refinement can leave for another
 * basin (TUM's free fits end with v 140-170 degrees off on 5 of 15 flows).
 *
 * Cost: the box pass and one pass of 7-coordinate sums over the mask, nine 7 x 7
 * Cholesky solves; egomotion.c calls it only where the jackknife's dispersion shows
 * model error (FLOWCAL_DOUBT_PHI), so flow that meets the noise model does not pay it.
 */
#include "focal_doubt.h"
#include "refine.h"
#include "param.h"

#if FLOWCAL_WITH_SELF_CALIBRATION /* the whole file (flowcal_config.h) */

void flowcal_focal_doubt(flowcal_ctx *cx, flowcal_real phi)
{
    flowcal_problem *p = &cx->ra;
    flowcal_refine_ws *rw = cx->refine_ws;
    flowcal_normal_ws *eq = &rw->fin.eq;
    const flowcal_key *k = &cx->key;
    flowcal_key *k2 = &rw->next;
    flowcal_real *x = eq->x, w, d, c2 = 0;
    size_t used = 0;
    int j;
    p->flow = cx->flow;
    p->n = cx->n;
    p->count = cx->n;
    p->step = 1;
    p->Tc = &cx->Tc;
    p->kappa = FLOWCAL_SQRT(cx->ks2);
    p->use = cx->mask;
    p->c2 = 0;
    p->newton = 0;
    p->model = FLOWCAL_MODEL_FREE;
    p->D = eq->D;
    p->cw = &rw->cw;
    flowcal_param_derivative(k, FLOWCAL_MODEL_FREE, p->D, &eq->dir);
    (void)flowcal_evaluate(p, k, eq->H, eq->Hd, eq->g, &used);
    if (used < FLOWCAL_MIN_POINTS || !flowcal_chol7(eq->H, eq->Hd, FLOWCAL_MODEL_FREE, 0, eq->L)) {
        return;
    }
    for (j = 0; j < FLOWCAL_NP; j++) {
        x[j] = -eq->g[j];
    }
    flowcal_chol7_solve(eq->L, x);
    if (!flowcal_param_step(k, x, FLOWCAL_MODEL_FREE, k2, &eq->dir)) {
        return; /* the step leaves f's range: the flow does not fix f */
    }
    w = FLOWCAL_R(1) - FLOWCAL_R(1) / phi;
    for (j = 0; j < 3; j++) {
        d = k2->omega[j] - k->omega[j];
        if (cx->sd[2 + j] < FLOWCAL_REAL_MAX) {
            cx->sd[2 + j] = FLOWCAL_SQRT(cx->sd[2 + j] * cx->sd[2 + j] + w * d * d);
        }
    }
    /* v's angle as the chord between the unit directions: the angle to first order,
     * the order the jackknife's tangent angles are taken to */
    for (j = 0; j < 3; j++) {
        d = k2->v[j] - k->v[j];
        c2 += d * d;
    }
    if (cx->sd[5] < FLOWCAL_REAL_MAX) {
        cx->sd[5] = FLOWCAL_SQRT(cx->sd[5] * cx->sd[5] + w * c2);
    }
}

#endif /* FLOWCAL_WITH_SELF_CALIBRATION */
