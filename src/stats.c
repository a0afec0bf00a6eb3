/* SPDX-License-Identifier: BSD-3-Clause */
/*
 * stats.c - the statistics of the robust steps: the k-th smallest of an array, sigma
 * from a median (§7.6), sigma of the band of inliers, and the stride of the scattered
 * walk over the samples. Base: calls nothing but itself.
 */
#include "stats.h"

flowcal_real flowcal_select(flowcal_real *a, size_t n, size_t k)
{
    size_t lo = 0, hi = n - 1;
    /* Quickselect with a median-of-three pivot; each pass shrinks [lo, hi] by at
     * least one, so at most n passes. */
    while (lo < hi) {
        size_t mid = lo + (hi - lo) / 2u, i = lo, j = hi;
        flowcal_real x = a[lo], y = a[mid], z = a[hi], pivot;
        pivot = (x < y) ? ((y < z) ? y : ((x < z) ? z : x))
                        : ((x < z) ? x : ((y < z) ? z : y));
        while (i <= j) {
            /* The bounds are only a guard: the pivot is in [lo, hi]. */
            while (i < hi && a[i] < pivot) {
                i++;
            }
            while (j > lo && pivot < a[j]) {
                j--;
            }
            if (i <= j) {
                flowcal_real t = a[i];
                a[i] = a[j];
                a[j] = t;
                i++;
                if (j == 0) {
                    break;
                }
                j--;
            }
        }
        if (k <= j) {
            hi = j;
        } else if (k >= i) {
            lo = i;
        } else {
            break; /* j < k < i: a[k] equals the pivot and sits in place */
        }
    }
    return a[k];
}

flowcal_real flowcal_sigma_floor(flowcal_real kappa2)
{
    /* Data are O(1) in normalised units, so rounding puts sqrt(eps) on positions and,
     * through the Sampson distance (velocity error counts as error / kappa), sqrt(eps)
     * / kappa on velocities: the floor is the smaller. Without a floor, exact data put
     * the inlier threshold at zero. */
    flowcal_real k = FLOWCAL_SQRT(kappa2);
    return FLOWCAL_SQRT(FLOWCAL_EPS) / (k > 1 ? k : FLOWCAL_R(1));
}

flowcal_real flowcal_robust_sigma(flowcal_real median, size_t n)
{
    /* §7.6; 1.4826 makes the median of |N(0,1)| one, (1 + 5/(n - 7)) corrects for
     * small samples. */
    return FLOWCAL_R(1.4826) * (FLOWCAL_R(1) + FLOWCAL_R(5) / (flowcal_real)(n - 7u)) *
           FLOWCAL_SQRT(median);
}

/*
 * Sigma of the inliers alone: the median over all n samples sits high in the inlier
 * distribution when many samples are outliers (at 45% outliers, near its 90th
 * percentile), so sigma from it is too large and its band too wide. Take the samples
 * within inlier_k of that sigma, and sigma again from their median. d is reordered,
 * keeping its values.
 */
flowcal_real flowcal_band_sigma(flowcal_real *d, size_t n, flowcal_real median,
                               flowcal_real k2, flowcal_real sigma_floor, size_t skip)
{
    flowcal_real sg = flowcal_robust_sigma(median, n), thr2;
    size_t i, j = 0;
    sg = sg > sigma_floor ? sg : sigma_floor;
    thr2 = k2 * sg * sg;
    for (i = 0; i < n; i++) {
        if (d[i] <= thr2) {
            flowcal_real t = d[j];
            d[j++] = d[i];
            d[i] = t;
        }
    }
    if (j >= FLOWCAL_MIN_POINTS) {
        /* the median of the band less the skip zero distances a seven-point fit
         * has on its own sample (skip = 7 for such a fit, else 0): for a small band
         * they would be the median, and the band would shrink to the sample */
        size_t k = skip < j ? skip + (j - skip) / 2u : j - 1u;
        flowcal_real s2 = flowcal_robust_sigma(flowcal_select(d, j, k), j);
        /* the band cuts the inlier distribution at inlier_k sigma: the median of the
         * kept part is a little low; for k = 2.5 the loss is under 1% */
        sg = s2 > sigma_floor ? s2 : sigma_floor;
    }
    return sg;
}

/* A stride coprime with n (a prime that does not divide it), for the walk. */
size_t flowcal_scatter_stride(size_t n)
{
    static const uint32_t primes[6] = {7919u, 7907u, 7901u, 7883u, 7879u, 7877u};
    int k;
    for (k = 0; k < 6; k++) {
        if (n % primes[k] != 0u) {
            return (size_t)primes[k] % n;
        }
    }
    return 1u; /* n a multiple of all six primes: impossible below 2^64, a guard */
}

void flowcal_chol_solve(const flowcal_real *L, int n, flowcal_real *x)
{
    int i, k;
    for (i = 0; i < n; i++) {
        for (k = 0; k < i; k++) {
            x[i] -= L[i * n + k] * x[k];
        }
        x[i] /= L[i * n + i];
    }
    for (i = n - 1; i >= 0; i--) {
        for (k = i + 1; k < n; k++) {
            x[i] -= L[k * n + i] * x[k];
        }
        x[i] /= L[i * n + i];
    }
}
