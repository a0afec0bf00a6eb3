/* SPDX-License-Identifier: BSD-3-Clause */
/*
 * lmeds.c - least median of squares over minimal samples (§7.6, after Rousseeuw and
 * Leroy): seven-point samples (seven_point.c) for an unknown focal length, eight-point
 * ones (essential.c) for a known one, with a portable seeded PRNG so that a seed gives
 * the same samples on every platform and in both real types.
 */
#include "lmeds.h"
#include "distance.h"
#include "essential.h"
#include "foe.h"
#include "irls.h"
#include "normal_matrix.h"
#include "normalize.h"
#include "seven_point.h"
#include "stats.h"

uint32_t flowcal_rand(uint32_t *state)
{
    /* xorshift32 (Marsaglia 2003): 32-bit integer operations only. */
    uint32_t x = *state;
    x ^= x << 13;
    x ^= x >> 17;
    x ^= x << 5;
    *state = x;
    return x;
}

/* Uniform-enough integer in [0, m) by multiply-shift (Lemire), no division. */
static uint32_t below(uint32_t *state, uint32_t m)
{
    return (uint32_t)(((uint64_t)flowcal_rand(state) * (uint64_t)m) >> 32);
}

/* p distinct indices in [0, n) (p <= 8). */
static void sample_p(uint32_t *state, size_t n, int p, uint32_t *idx)
{
    /* Floyd's algorithm: for j = n-p .. n-1 draw t in [0, j]; take t unless already
     * taken, then j. Exactly p draws, every p-subset equally likely. Callers pass
     * n >= FLOWCAL_MIN_POINTS; for fewer than p, idx is zeroed, never undefined. */
    uint32_t nn = (uint32_t)n;
    int k, i;
    if (n < (size_t)p) {
        for (k = 0; k < p; k++) {
            idx[k] = 0;
        }
        return;
    }
    for (k = 0; k < p; k++) {
        uint32_t j = nn - (uint32_t)p + (uint32_t)k;
        uint32_t t = below(state, j + 1u);
        for (i = 0; i < k; i++) {
            if (idx[i] == t) {
                t = j;
                break;
            }
        }
        idx[k] = t;
    }
}

void flowcal_sample7(uint32_t *state, size_t n, uint32_t idx[7])
{
    sample_p(state, n, 7, idx);
}

/* m = ceil(log(1 - P) / log(1 - (1 - eps)^p)) for samples of p, capped to [1, cap]. */
static uint32_t sample_count_p(flowcal_real eps, flowcal_real P, uint32_t cap, int p)
{
    flowcal_real q = FLOWCAL_R(1), m;
    int i;
    for (i = 0; i < p; i++) {
        q *= FLOWCAL_R(1) - eps; /* chance that a sample is clean */
    }
    if (cap < 1u) {
        cap = 1u;
    }
    if (!(q < 1)) {
        return 1u;
    }
    if (!(q > 0) || !(P < 1)) {
        return cap;
    }
    /* ceil, not the integral part (docs/method.md): eps = 0.2, P = 0.95 give 13. */
    m = FLOWCAL_CEIL(FLOWCAL_LOG(FLOWCAL_R(1) - P) / FLOWCAL_LOG(FLOWCAL_R(1) - q));
    if (!(m >= 1)) {
        return 1u;
    }
    return m >= (flowcal_real)cap ? cap : (uint32_t)m;
}

uint32_t flowcal_sample_count(flowcal_real eps, flowcal_real P, uint32_t cap)
{
    return sample_count_p(eps, P, cap, 7);
}

/*
 * The search sees `count` samples: all n, or when n is larger the first LMEDS_SUB of
 * the walk i_k = k step mod n with a step coprime with n (flowcal_scatter_stride()), so that a
 * tracker's scan order does not bias which ones (k -> i_k is one add and compare).
 * Measured at n = 1000, 25% outliers: the search costs a quarter, and the ratios to a
 * fit on the true inliers do not move beyond their noise (BENCHMARKS.md).
 */

/* Distances to cw of the first count samples of the walk by step, d[k] for sample i_k.
 * restrict: the stores into d touch neither *cx nor *cw, so the pair and the frame stay
 * in registers instead of being loaded again for every sample (here and in score()). */
static void distances(const flowcal_ctx *restrict cx, const flowcal_cw *restrict cw,
                      size_t count, size_t stride, flowcal_real *restrict d)
{
    size_t k, i = 0;
    for (k = 0; k < count; k++) {
        flowcal_real m[2], md[2];
        flowcal_normalize_point(&cx->T, &cx->flow[i], m, md);
        d[k] = flowcal_distance2(cw, cx->wt, cx->kappa2, m, md);
        i = flowcal_walk_next(i, stride, cx->n);
    }
}

static size_t count_within(const flowcal_real *d, size_t n, flowcal_real thr2)
{
    size_t i, c = 0;
    for (i = 0; i < n; i++) {
        c += (d[i] <= thr2) ? 1u : 0u;
    }
    return c;
}

/* The search's state, which flowcal_lmeds() hands to local_opt() as one pointer rather
 * than as a dozen arguments (as arguments they sat in both frames, under the deepest
 * call chain): the walk (count samples, step, score()'s stride, the order statistic
 * half), the PRNG state, the distances and the mask, the best criterion and whether
 * the best is a raw minimal fit; the minimal sample's size p and the local
 * optimisation's plan (plan_for()). */
typedef struct lmeds_search {
    size_t count, step, stride, half;
    flowcal_real *scratch;
    uint8_t *mask;
    flowcal_real best;
    uint32_t state;
    int raw;
    /* the plan, small: this struct is in flowcal_lmeds()'s frame, on the deepest chain */
    unsigned char p, lo_each, lo_first, lo_last, lo_final, seq, lo_size, m_floor;
} lmeds_search;

/*
 * The LMedS criterion of a candidate over the search's count samples, or
 * FLOWCAL_REAL_MAX as soon as it cannot beat `best` (sr->best; distances into
 * d = sr->scratch, all count of them when it can). Two exits, so that a bad
 * candidate costs a few dozen distances instead of n (in the spirit of Matas and
 * Chum's preemptive / SPRT tests for RANSAC):
 *  - preemptive: a candidate at least as good as the best has at least h of n
 *    samples below `best` (h > n/2), so among the first PRE samples visited at least
 *    half are below it but for chance. More than 25 of PRE above is a binomial tail
 *    of 2.7e-4 at p = 1/2: rejected. Samples are visited in the walk's order.
 *  - exact: once more than n - h samples are at or above `best`, its h-th smallest
 *    distance cannot be below it.
 */
#define PRE ((size_t)32)
#define PRE_ABOVE ((size_t)25)
/* With sr->seq, the preemptive test from 16 samples on and again every 16 up to the
 * search's LMEDS_SUB: at 16 above 12 (2 binomial sds above half at p = 1/2), later at
 * 1 sd, k/2 + sqrt(k)/2. The eight-point search's candidates are noisier than the
 * seven-point search's, and many sit near the best's median: as good or nearly, with
 * the test at PRE alone they ran to the exact exit at 180-200 samples (prototype: a
 * third of the search's distances), and a marginally better one that is lost costs
 * nothing the local optimisation does not make up (the bench's 400 scenes: omega's and
 * v's median errors within 0.02% and 0.011 degrees of those with the checks at 2 sds,
 * for 4% fewer instructions a solve). */
static const uint8_t seq_above[16] = {12u, 18u, 27u, 36u, 44u,  52u,  61u,  69u,
                                      78u, 86u, 94u, 102u, 111u, 119u, 127u, 136u};
static flowcal_real score(const flowcal_ctx *restrict cx, const flowcal_cw *restrict cw,
                          const lmeds_search *sr)
{
    const size_t count = sr->count, stride = sr->stride, half = sr->half;
    const flowcal_real best = sr->best;
    flowcal_real *d = sr->scratch;
    size_t k, i = 0, above = 0, next = sr->seq ? PRE / 2u : PRE, c = 0;
    const size_t limit = count - half - 1u; /* most samples >= best a better one can have */
    for (k = 0; k < count; k++) {
        flowcal_real m[2], md[2], dk;
        flowcal_normalize_point(&cx->T, &cx->flow[i], m, md);
        dk = flowcal_distance2(cw, cx->wt, cx->kappa2, m, md);
        d[k] = dk;
        above += (dk >= best) ? 1u : 0u;
        if (above > limit) {
            return FLOWCAL_REAL_MAX;
        }
        if (k + 1u == next) {
            if (count >= next + PRE &&
                above > (sr->seq ? (size_t)seq_above[c] : PRE_ABOVE)) {
                return FLOWCAL_REAL_MAX;
            }
            c++;
            next = (sr->seq && c < 16u) ? next + PRE / 2u : 0u;
        }
        i = flowcal_walk_next(i, stride, cx->n);
    }
    return flowcal_select(d, count, half);
}

/* flowcal_band_sigma() of count distances at the search's best, with the sample's own
 * zero distances left out while the best is a raw minimal fit; from a copy in
 * ws->band when d is not NULL (the band's sigma reorders what it reads). */
static flowcal_real search_sigma(const lmeds_search *sr, const flowcal_real *d,
                                 flowcal_real *band, size_t count, flowcal_real k2,
                                 flowcal_real floor)
{
    size_t k;
    for (k = 0; d != NULL && k < count; k++) {
        band[k] = d[k];
    }
    return flowcal_band_sigma(band, count, sr->best, k2, floor, sr->raw ? (size_t)sr->p : 0u);
}

/*
 * Local optimisation of a new best fit (LO-RANSAC, Chum, Matas and Kittler 2003): a
 * seven-point fit to noisy flow is rough (its median distance can be ten times the
 * noise), and a least-squares refit of its whole inlier band is wrecked by the few
 * outliers such a wide band lets in. So draw random subsets of about LO_SIZE samples
 * from the band (bit 1 of mask marks the band, bit 0 the subset), fit each (J1 and
 * two IRLS steps), and keep whichever lowers the LMedS criterion. Subsets are drawn
 * with integer arithmetic only, so they are the same in both real types.
 *
 * Three things keep LO from stalling half-way when many samples are outliers (at 45%
 * without them it stops at a band of ~80 inliers and ~20 outliers, whose inflated band
 * then tells the adaptive count to stop after ~50 samples; the seven-point search's plan):
 *  - the band's sigma comes from flowcal_band_sigma(), not from the h-th distance: at 45%
 *    outliers that order statistic sits near the 96th percentile of the inliers, so
 *    sigma from it is ~3x too large and lets in every outlier within ~7 true sigma;
 *  - subset r = 1 is the inner half of the band (within 0.6745 sigma, bit 2 of mask):
 *    the points nearest a rough fit are far cleaner than the band as a whole (a
 *    concentration step, cf. the C-step of FAST-LTS, Rousseeuw and Van Driessen 2006);
 *  - up to LO_ROUNDS rounds, stopping at the first that does not improve, so extra
 *    rounds are spent only while LO is still moving (a rough start needs 4 to 7).
 */
#define LO_ROUNDS 8
#define LMEDS_SUB ((size_t)FLOWCAL_LMEDS_SUB)
#define LO_ROUNDS_EACH 2 /* for each new best, before the adaptive count */
#define LO_SUBSETS 6
#define LO_SIZE 14 /* two minimal samples: clean more often than larger ones */
/* Two-point samples at least: a clean pair of samples fixes v badly when the two are
 * near each other or their derotated flow lines nearly parallel, so the count for
 * clean samples alone (3 at the default outlier share, 4 at 25%) is too few: on the
 * bench's scenes with 25% outliers v was 0.55 degrees off in the median (2.7 in 1 of
 * 10) with 8 samples, 0.42 (1.0) with 12, 0.39 (0.94) with 20. */
#define FOE_MIN_SAMPLES 12


/*
 * The plan: the minimal sample and the local optimisation's subsets (r = 0 the band,
 * 1 its inner half, 2.. random ones of lo_size) and rounds per new best. With f known
 * (eight-point samples, essential.c) four random subsets of 24 and no rounds before the
 * final best: their fits on a few dozen samples cost a fifth of the band's, and they
 * are what finds the basin (the calibrated motion's valley, essential.c). Measured in a
 * prototype over 200 of the bench's scenes (25% outliers), the motion after the
 * refinement: omega 5.9% and v 0.87 degrees median error with 12 fits a solve, against
 * 5.8% and 0.87 with the band, its inner half and four subsets in every round (27
 * fits), and 8.3% and 1.5 without the random subsets.
 */
static int plan_for(const flowcal_ctx *cx, flowcal_real *scratch, uint8_t *mask,
                    lmeds_search *sr)
{
    const flowcal_options *opt = cx->opt;
    const int known = opt->model == FLOWCAL_MODEL_KNOWN_FOCAL;
    const size_t n = cx->n;
    size_t i, sub_max = LMEDS_SUB;
    int sub;
    sr->p = known ? 8 : 7;
    sr->lo_each = known ? 0 : LO_ROUNDS_EACH;
    sr->lo_first = known ? 2 : 0;
    sr->lo_last = known ? 4 : LO_SUBSETS;
    sr->lo_size = known ? 24 : LO_SIZE;
    sr->lo_final = known ? 2 : LO_ROUNDS;
    sr->seq = (unsigned char)known;
    sr->m_floor = 1u;
    if (known && opt->gyro_sigma > 0) {
        /* with a gyro's omega (foe.c): two-point samples of the focus of expansion and
         * no local optimisation (the refinement's one step from the best sample does
         * its work: a round of refits of v on the band measured 0.32 against 0.42
         * degrees of v error in the median on the bench's scenes, for 25% more
         * instructions a solve than the 300 k the frame rate allows on an M4F) */
        sr->p = 2;
        sr->lo_each = 0;
        sr->lo_final = 0;
        sr->m_floor = FOE_MIN_SAMPLES;
        sub_max = FLOWCAL_FOE_SUB;
        flowcal_foe_setup(cx, &cx->lmeds_ws->foe);
    }
    /* The search (samples, scores, local optimisation) runs on the first `count`
     * samples of the walk, so that its cost does not grow with n; the inlier mask and
     * sigma at the end are over all n. */
    sub = n > sub_max;
    sr->count = sub ? sub_max : n;
    sr->stride = flowcal_scatter_stride(n);
    /* the walk over the samples the search sees: in index order when that is all of
     * them (score() still visits them scattered), else the scattered one */
    sr->step = sub ? sr->stride : 1u;
    /* The h-th smallest squared distance, h = floor(n/2) + floor((p+1)/2) for samples
     * of p (Rousseeuw and Leroy 1987): the plain median would, for n < 14, fall among
     * the sample's own zero distances and tell no candidate apart. */
    sr->half = sr->count / 2u + (size_t)((sr->p + 1) / 2) - 1u;
    sr->scratch = scratch;
    sr->mask = mask;
    sr->best = FLOWCAL_REAL_MAX;
    sr->state = opt->seed ? opt->seed : 0x9E3779B9u; /* xorshift needs x != 0 */
    sr->raw = 1;
    for (i = 0; i < n; i++) {
        mask[i] = 0; /* local_opt() uses bits 0..2 of the samples it sees */
    }
    return sub;
}
static void local_opt(const flowcal_ctx *cx, lmeds_search *sr, int rounds, flowcal_cw *best)
{
    const flowcal_options *opt = cx->opt;
    const flowcal_real sigma_floor = flowcal_sigma_floor(cx->kappa2);
    int round, r;
    size_t i, k;
    for (round = 0; round < rounds; round++) {
        flowcal_real sg, thr2, k2 = opt->inlier_k * opt->inlier_k;
        uint32_t nb = 0;
        int improved = 0;
        distances(cx, best, sr->count, sr->step, sr->scratch);
        /* from a copy, so that the scratch keeps the walk's order for the band below */
        sg = search_sigma(sr, sr->scratch, cx->lmeds_ws->band, sr->count, k2, sigma_floor);
        thr2 = k2 * sg * sg;
        {
            /* the walk in locals within each loop (the byte stores into mask could
             * alias *sr), not across the calls, whose registers they would hold */
            const flowcal_real *d = sr->scratch;
            uint8_t *mask = sr->mask;
            const size_t count = sr->count, step = sr->step, n = cx->n;
            const flowcal_real inner2 = FLOWCAL_R(0.455) * sg * sg;
            for (k = 0, i = 0; k < count; k++, i = flowcal_walk_next(i, step, n)) {
                /* bit 1: the band; bit 2: its inner half, distance <= 0.6745 sigma (the
                 * median of |N(0, sigma^2)|; d holds squares, 0.6745^2 = 0.455) */
                mask[i] = (uint8_t)(((d[k] <= thr2) ? 2u : 0u) | ((d[k] <= inner2) ? 4u : 0u));
                nb += (d[k] <= thr2) ? 1u : 0u;
            }
        }
        if (nb < 2u * FLOWCAL_MIN_POINTS) {
            break;
        }
        for (r = sr->lo_first; r <= sr->lo_last; r++) {
            flowcal_cw *cand = &cx->lmeds_ws->lo; /* in the workspace: a small stack */
            flowcal_real med;
            {
                /* the PRNG's state and the walk in locals: the byte stores into mask
                 * may alias *sr, which would be loaded again after each */
                uint8_t *mask = sr->mask;
                const size_t count = sr->count, step = sr->step, n = cx->n;
                const uint32_t keep = sr->lo_size;
                uint32_t state = sr->state;
                for (k = 0, i = 0; k < count; k++, i = flowcal_walk_next(i, step, n)) {
                    /* subset r = 0 is the whole band, r = 1 its inner half; the others
                     * keep lo_size/nb of it */
                    uint8_t in = (uint8_t)((r == 1) ? ((mask[i] & 4u) != 0u)
                                                    : ((mask[i] & 2u) &&
                                                       (r == 0 || below(&state, nb) < keep)));
                    mask[i] = (uint8_t)((mask[i] & 6u) | in);
                }
                sr->state = state;
            }
            if (flowcal_fit_step_warm(cx, sr->mask, FLOWCAL_R(0), best, cand) != FLOWCAL_OK) {
                continue;
            }
            med = score(cx, cand, sr);
            if (med < sr->best) {
                sr->best = med;
                *best = *cand;
                sr->raw = 0;
                improved = 1;
            }
        }
        if (!improved) {
            break;
        }
    }
    {
        uint8_t *mask = sr->mask;
        const size_t count = sr->count, step = sr->step, n = cx->n;
        for (k = 0, i = 0; k < count; k++, i = flowcal_walk_next(i, step, n)) {
            mask[i] = 0;
        }
    }
}

typedef char flowcal_walk_product_fits
    [(FLOWCAL_FOE_SUB <= FLOWCAL_LMEDS_SUB && FLOWCAL_LMEDS_SUB * 7920u < 0xFFFFFFFFu) ? 1 : -1];

/* One minimal sample of the walk's first count samples and its 0 to 3 candidates
 * (ws->cand), the indices in ws->idx (on the stack they made this the deepest frame of
 * the chain). Not inlined: the solve's registers would otherwise sit in
 * flowcal_lmeds()'s frame under local_opt() and score() too. */
FLOWCAL_NOINLINE static int draw(const flowcal_ctx *cx, lmeds_search *sr, int sub,
                                 flowcal_lmeds_ws *ws)
{
    uint32_t *idx = ws->idx;
    flowcal_real *rows = ws->rows;
    int c;
    sample_p(&sr->state, sr->count, sr->p, idx);
    for (c = 0; c < sr->p && sub; c++) {
        /* sample idx of the walk: (idx step) mod n, in 32 bits (no 64-bit division from
         * the runtime library): idx < LMEDS_SUB and the step is a prime below 7920 mod
         * n (flowcal_scatter_stride()), so the product is below 2^21; n < 2^32 (the
         * checks) */
        idx[c] = idx[c] * (uint32_t)sr->step % (uint32_t)cx->n;
    }
    if (sr->p == 2) {
        return flowcal_foe_two(cx, idx[0], idx[1], ws->cand, &ws->foe);
    }
    for (c = 0; c < sr->p; c++) {
        flowcal_real *pm = ws->pm, *pd = ws->pd;
        flowcal_normalize_point(&cx->T, &cx->flow[idx[c]], pm, pd);
        flowcal_design_row(pm, pd, &rows[9u * (size_t)c]);
    }
#if FLOWCAL_WITH_SELF_CALIBRATION
    if (sr->p == 7) {
        return flowcal_seven_point_ws(rows, ws->cand, &ws->seven);
    }
#endif
    return flowcal_eight_point(rows, ws->cand, &ws->eight);
}

flowcal_status flowcal_lmeds(const flowcal_ctx *cx, flowcal_real *scratch, uint8_t *mask,
                             flowcal_lmeds_out *out)
{
    const size_t n = cx->n;
    const flowcal_options *opt = cx->opt;
    flowcal_lmeds_ws *ws = cx->lmeds_ws;
    /* Rounding floor for sigma in normalised units (data are O(1) there): exact data
     * would otherwise put the threshold at zero and call every point an outlier. */
    const flowcal_real sigma_floor = flowcal_sigma_floor(cx->kappa2);
    uint32_t m_min, m, s;
    flowcal_real k2 = opt->inlier_k * opt->inlier_k, thr2;
    lmeds_search sr;
    size_t i;
    int found = 0, pending = 0, sub = plan_for(cx, scratch, mask, &sr);
    m_min = sample_count_p(opt->outlier_fraction, opt->confidence, opt->max_samples, sr.p);
    if (m_min < sr.m_floor) {
        m_min = sr.m_floor;
    }
    m = m_min;
    for (s = 0; s < m; s++) {
        flowcal_cw *cand = ws->cand;
        int nc = draw(cx, &sr, sub, ws), c;
        for (c = 0; c < nc; c++) {
            flowcal_real med = score(cx, &cand[c], &sr);
            if (med < sr.best) {
                sr.best = med;
                out->cw = cand[c];
                found = 1;
                sr.raw = 1;
                if (opt->reclassify && sr.lo_each > 0) {
                    local_opt(cx, &sr, sr.lo_each, &out->cw);
                    distances(cx, &out->cw, sr.count, sr.step, scratch);
                }
                if (opt->adaptive) {
                    /* the count is wanted only from sample m_min on (m >= m_min
                     * before): a best superseded earlier never sets it, so its
                     * distances wait in a copy, not in a band's sigma each */
                    for (i = 0; i < sr.count; i++) {
                        ws->band[i] = scratch[i];
                    }
                    pending = 1;
                }
            }
        }
        if (pending && s + 1u >= m_min) {
            /* Sample count for the outlier share the best fit implies. */
            flowcal_real sg = search_sigma(&sr, NULL, ws->band, sr.count, k2, sigma_floor),
                         eps;
            uint32_t ma;
            eps = FLOWCAL_R(1) -
                  (flowcal_real)count_within(ws->band, sr.count, k2 * sg * sg) /
                      (flowcal_real)sr.count;
            ma = sample_count_p(eps, opt->confidence, opt->max_samples, sr.p);
            m = ma > m_min ? ma : m_min;
            pending = 0;
        }
    }
    out->samples = s;
    if (!found) {
        return FLOWCAL_ERR_DEGENERATE_DATA; /* no sample fixed a pair */
    }
    if (opt->reclassify) {
        /* the final best to convergence (the seven-point plan; two rounds with f known):
         * every stage after this starts from its band */
        local_opt(cx, &sr, sr.lo_final, &out->cw);
    }
    /* Over all n: the band's sigma from the search's median (an estimate of the same
     * order statistic), then the mask. */
    out->median = sr.best;
    distances(cx, &out->cw, n, 1u, scratch);
    if (n <= LMEDS_SUB) {
        /* from a copy, as in local_opt(): the scratch keeps the order for the mask */
        out->sigma = search_sigma(&sr, scratch, ws->band, n, k2, sigma_floor);
    } else {
        out->sigma = search_sigma(&sr, NULL, scratch, n, k2, sigma_floor);
        distances(cx, &out->cw, n, 1u, scratch);
    }
    thr2 = k2 * out->sigma * out->sigma;
    for (i = 0; i < n; i++) {
        mask[i] = (scratch[i] <= thr2) ? 1u : 0u;
    }
    return FLOWCAL_OK;
}
