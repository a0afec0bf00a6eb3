/* SPDX-License-Identifier: BSD-3-Clause */
/*
 * focal_doubt.h - model error in a known focal length's ego-motion (focal_doubt.c): where
 * the flow pulls on what the model holds fixed (f, fdot, and a rotation that changes
 * while a rolling shutter reads the rows), the shift of omega and v that comes with it
 * joins their standard deviations.
 */
#ifndef FLOWCAL_FOCAL_DOUBT_H
#define FLOWCAL_FOCAL_DOUBT_H

#include "flowcal_internal.h"
#include "param.h"

/* The jackknife's dispersion beyond which egomotion.c asks for the doubt: chi^2_8 / 8
 * passes 3.3 with probability 0.001 (9 cells, 8 degrees of freedom), as AUTO's
 * model-error test (model.c). */
#define FLOWCAL_DOUBT_PHI FLOWCAL_R(3.3)

/* The step's coordinates: the free model's (f, fdot, omega, v; param.h) and the
 * shutter's four: its changing rotation's three and its line delay. */
#define FLOWCAL_DOUBT_NP (FLOWCAL_NP + 4)

/* Its arrays (where egomotion.c's refinement kept its sums, read by then): the normal
 * equations (upper triangle) and a factor (lower), the gradient, the scaling, a step;
 * the pair's derivative along the free model's coordinates; one sample's derivative
 * over the pair and over the coordinates, the shutter's velocity fields there; the
 * largest squared shifts (omega, v). Not on the stack: flowcal_solve()'s bound is
 * 512 B. */
typedef struct flowcal_doubt_ws {
    flowcal_real H[FLOWCAL_DOUBT_NP * FLOWCAL_DOUBT_NP], g[FLOWCAL_DOUBT_NP];
    flowcal_real sc[FLOWCAL_DOUBT_NP], x[FLOWCAL_DOUBT_NP];
    flowcal_real D[9 * FLOWCAL_NP];
    flowcal_real Jp[9], J[FLOWCAL_DOUBT_NP], B[4][2], s2[4];
    flowcal_dir_ws dir;
} flowcal_doubt_ws;

/*
 * At cx->key (calibration frame, f given, fdot 0) with cx->mask and cx->sd from
 * egomotion.c, and the jackknife's dispersion phi: Gauss-Newton steps of the
 * least-squares fit on the mask from the answer, one for each combination of f and
 * fdot, the shutter's changing rotation and its line delay freed, and var(omega_a) +=
 * (1 - 1/phi) times the largest of the steps' (omega'_a - omega_a)^2, var(v) +=
 * (1 - 1/phi) times the largest |v' - v|^2. ws: its arrays; key2, cw: a key and a pair
 * of scratch. Leaves cx->sd as it is where no step is defined. Absent without
 * FLOWCAL_WITH_SELF_CALIBRATION (the free model's derivative is that stage's).
 */
void flowcal_focal_doubt(flowcal_ctx *cx, flowcal_real phi, flowcal_doubt_ws *ws,
                         flowcal_key *key2, flowcal_cw *cw);

#endif /* FLOWCAL_FOCAL_DOUBT_H */
