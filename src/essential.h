/* SPDX-License-Identifier: BSD-3-Clause */
/*
 * essential.h - the calibrated differential epipolar constraint (essential.c): the linear
 * eight-point solve of the pair on normalised coordinates (the continuous eight-point
 * algorithm of Ma, Kosecka and Sastry), and the motion (omega, v) of a fitted pair when
 * f is known, by least squares on the samples.
 */
#ifndef FLOWCAL_ESSENTIAL_H
#define FLOWCAL_ESSENTIAL_H

#include "flowcal_internal.h"

/* The eight-point solve's arrays: the rows, eliminated in place, and the null vector. */
typedef struct flowcal_eight_ws {
    flowcal_real a[72];
    flowcal_real e[9];
} flowcal_eight_ws;

/*
 * The pair whose 9-vector (pair.h) is the null vector of the eight design rows
 * (flowcal_design_row(); row k at rows[9k]), normalised, into *out. Returns 0 when the
 * rows fix less than eight constraints (a pivot zero to rounding).
 */
int flowcal_eight_point(const flowcal_real rows[72], flowcal_cw *out, flowcal_eight_ws *ws);

/* The motion's arrays: the key being built, the pairs of a basis, the normalised pair,
 * the 3 x 3 normal equations and their right-hand side. */
typedef struct flowcal_motion_ws {
    flowcal_key k;
    flowcal_cw base, basis[3], pn;
    flowcal_real N[9], b[3];
} flowcal_motion_ws;

/*
 * omega and the unit v (paper frame, cx's calibration frame Tc; fdot = 0) of the pair cw
 * (also in Tc) when f (in Tc) is known, over the samples use marks (bit 0; all when
 * NULL): v from W (eq. 11: w = lambda (-f v1, -f v2, v3)); then omega by the least
 * squares of the residuals of eq. (12), which are linear in omega for a given v (eq. 10),
 * each weighted by the Sampson weight cw gives it. The data rather than cw's entries
 * (the least squares over C's entries of the model with f unknown): an entry of C that
 * the image fixes badly (a quadratic term, under a narrow field of view) counts as
 * little as the samples let it. Measured in a prototype on the bench's scenes, the
 * motion from the entries is a poor start (v 3-8 degrees off in the median, omega
 * 25-55%) where this one is within the refinement's noise. v3 >= 0 (the depths decide
 * its sign, §6). NO_TRANSLATION when W is below tol relative to the pair or the normal
 * equations are singular.
 */
flowcal_status flowcal_essential_motion(const flowcal_ctx *cx, const flowcal_cw *cw,
                                        const uint8_t *use, flowcal_real f,
                                        flowcal_key *key, flowcal_motion_ws *ws);

/* The unit v of a pair's w for the focal length f (W = A^T hat(v) A, eq. 11: w = (-f v1,
 * -f v2, v3)) into v, with v3 >= 0 when `up` is set; 0 when w gives no direction. */
int flowcal_v_of_pair(const flowcal_cw *cw, flowcal_real f, int up, flowcal_real v[3]);

/* x = N^-1 y for a symmetric 3 x 3 N, by Cramer's rule; 0 when N is singular to
 * rounding (its determinant under 64 eps of its largest entry cubed). */
int flowcal_solve3(const flowcal_real N[9], const flowcal_real y[3], flowcal_real x[3]);

#endif /* FLOWCAL_ESSENTIAL_H */
