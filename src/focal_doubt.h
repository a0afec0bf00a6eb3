/* SPDX-License-Identifier: BSD-3-Clause */
/*
 * focal_doubt.h - model error in a known focal length's ego-motion (focal_doubt.c): where
 * the flow pulls f away from the given value, the shift of omega and v that comes with
 * it joins their standard deviations.
 */
#ifndef FLOWCAL_FOCAL_DOUBT_H
#define FLOWCAL_FOCAL_DOUBT_H

#include "flowcal_internal.h"

/* The jackknife's variance over the noise's, beyond which egomotion.c asks for the doubt:
 * chi^2_8 / 8 passes 3.3 with probability 0.001 (9 cells, 8 degrees of freedom), as
 * AUTO's model-error test (model.c). */
#define FLOWCAL_DOUBT_PHI FLOWCAL_R(3.3)

/*
 * At cx->key (calibration frame, f given, fdot 0) with cx->mask and cx->sd from
 * egomotion.c: one Gauss-Newton step of the model with f and fdot free (the least-squares
 * fit on the mask), its jackknife sd of f, z = (f' - f) / sd, and for z^2 > 1
 *     var(omega_a) += (1 - 1/z^2) (omega'_a - omega_a)^2,  var(v) += (1 - 1/z^2) angle^2.
 * Uses cx->ra and cx->refine_ws (egomotion.c's arrays are dead by then). Leaves cx->sd as
 * it is where the step or the jackknife is not defined. Absent without
 * FLOWCAL_WITH_SELF_CALIBRATION (its machinery is the free model's).
 */
void flowcal_focal_doubt(flowcal_ctx *cx, flowcal_real phi);

#endif /* FLOWCAL_FOCAL_DOUBT_H */
