/* SPDX-License-Identifier: BSD-3-Clause */
/* stats.h - order statistics and robust scale (stats.c), the scattered walk over the
 * samples that the subsets of LMedS and of the refinement's far steps take, and the
 * solve with a small Cholesky factor. */
#ifndef FLOWCAL_STATS_H
#define FLOWCAL_STATS_H

#include "flowcal_internal.h"

/* k-th smallest of a[0..n-1] (k < n), reordering a; iterative, no recursion. */
flowcal_real flowcal_select(flowcal_real *a, size_t n, size_t k);

/* A walk over n samples that scatters them whatever order a tracker gave them in:
 * i_k = k step mod n with a step coprime with n (flowcal_scatter_stride()), so that its
 * first m samples are a spread subset; step 1 is index order. */
size_t flowcal_scatter_stride(size_t n);
static inline size_t flowcal_walk_next(size_t i, size_t step, size_t n)
{
    i += step;
    return (i >= n) ? i - n : i;
}

/* Smallest sigma the robust steps use, in normalised units, for the noise ratio^2 in
 * those units. */
flowcal_real flowcal_sigma_floor(flowcal_real kappa2);
/* Robust sigma = 1.4826 (1 + 5 / (n - 7)) sqrt(median), §7.6. */
flowcal_real flowcal_robust_sigma(flowcal_real median, size_t n);
/* Sigma of the inliers alone: the samples within k2 (inlier_k^2) of the sigma from
 * the h-th squared distance `median`, then sigma from their median, less `skip` zero
 * distances a seven-point fit has on its own sample. d is reordered, its values kept. */
flowcal_real flowcal_band_sigma(flowcal_real *d, size_t n, flowcal_real median,
                                flowcal_real k2, flowcal_real sigma_floor, size_t skip);

/* Solves L L^T x = b in place, x = b on entry: L the n x n lower Cholesky factor,
 * row-major (egomotion.c's 5 x 5, focal_doubt.c's 11 x 11). */
void flowcal_chol_solve(const flowcal_real *L, int n, flowcal_real *x);

#endif /* FLOWCAL_STATS_H */
