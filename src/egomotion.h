/* SPDX-License-Identifier: BSD-3-Clause */
/*
 * egomotion.h - the motion of a camera of known focal length (egomotion.c): from the
 * LMedS pair (eight-point samples), the motion of the calibrated constraint
 * (essential.h), its Tukey refinement over (omega, v) on all samples, the inlier mask
 * and the standard deviations (a spatial block jackknife).
 */
#ifndef FLOWCAL_EGOMOTION_H
#define FLOWCAL_EGOMOTION_H

#include "flowcal_internal.h"
#include "essential.h"
#include "focal_doubt.h"

/* The refinement's coordinates: omega (3) and two tangent angles of v. */
#define FLOWCAL_NQ 5

/* One pass's normal equations cell by cell (3 x 3 cells over the inliers' box): H's
 * upper triangle and g per cell, the cells' weights, the sum of w d^2; and the totals
 * H, g over the cells. */
typedef struct flowcal_ego_sums {
    flowcal_real Hb[9][FLOWCAL_NQ * FLOWCAL_NQ], gb[9][FLOWCAL_NQ], filled[9];
    flowcal_real wd2;
    flowcal_real H[FLOWCAL_NQ * FLOWCAL_NQ], g[FLOWCAL_NQ];
} flowcal_ego_sums;

/* Its arrays (in the workspace, not on the stack): the motion's; the sums at the key
 * and at the trial point (either may be the key's), H less a cell's sums, a Cholesky
 * factor, a step (the sums' place then holds the doubt's arrays, focal_doubt.h); the
 * pair and its derivative along the coordinates (5 pairs as nine
 * numbers each), v's tangents; the pairs of a pass, of omega = 0, of the fit in the
 * calibration frame and of the start without LMedS; two keys; the shift to the
 * calibration frame; the samples' box; the answer's weight (as a real: no padding);
 * Welford's sums; the gyro's prior weight (0: none) and omega. */
struct flowcal_ego_ws {
    flowcal_motion_ws motion;
    union { /* the refinement's, then (its equations read) the doubt's */
        flowcal_ego_sums sums[2];
#if FLOWCAL_WITH_SELF_CALIBRATION
        flowcal_doubt_ws doubt;
#endif
    } u;
    flowcal_real Hb[FLOWCAL_NQ * FLOWCAL_NQ];
    flowcal_real L[FLOWCAL_NQ * FLOWCAL_NQ], x[FLOWCAL_NQ];
    flowcal_real D[9 * FLOWCAL_NQ], t1[3], t2[3];
    flowcal_cw cw, ecw, base, cal, start;
    flowcal_key next, trial;
    flowcal_real Hc[9];
    flowcal_real lo[2], span[2], used, mean[FLOWCAL_NQ], m2[FLOWCAL_NQ];
    flowcal_real prior, gyro[3];
};

/*
 * Stages 4-6 of solve.c under FLOWCAL_MODEL_KNOWN_FOCAL, from the LMedS pair `fit`
 * (normalised coordinates cx->T) and its sigma (normalised units), or NULL and 0
 * without LMedS (a least-squares start on every sample): the calibration frame (cx->Tc,
 * cx->ks2); the motion of the fit on cx->mask (essential.c), or with a gyro
 * (opt->gyro_sigma > 0; LMedS over the focus of expansion, foe.c) the gyro's omega and
 * the fit's v; the refinement over (omega, v) over all samples (Tukey's loss at 5.5
 * robust sigmas of the motion's distances over the mask, LMedS's with a gyro; least
 * squares without LMedS), with the gyro's omega as a prior; cx->mask at opt->inlier_k of
 * those sigmas, and the standard deviations. Into cx->key (calibration frame, f =
 * opt->focal there), cx->sd (f and fdot 0), cx->refine_it and cx->st.
 */
void flowcal_egomotion(flowcal_ctx *cx, const flowcal_cw *fit, flowcal_real lm_sigma);

#endif /* FLOWCAL_EGOMOTION_H */
