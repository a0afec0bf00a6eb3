/* SPDX-License-Identifier: BSD-3-Clause */
/*
 * solve.c - the pipeline: checks, workspace, and the stages in order, over one context
 * (flowcal_ctx, in the workspace). Each stage's cost in passes over the n samples (one
 * pass = one Sampson distance per sample; a normal-matrix or Levenberg-Marquardt pass
 * costs about 2.5 and 4 of them; BENCHMARKS.md has the instructions, bench/run.sh):
 *
 *   0. rolling shutter (opt->line_delay != 0 only; the     1 pass (a division per
 *      velocities into the workspace; rolling_shutter.c)      sample)
 *   1. normalise (all samples; normalize.c)                  2 passes + a select
 *   2. LMedS over seven-point samples (lmeds.c), on at most 256 samples of a scattered
 *      walk: each candidate scored with a preemptive and an exact early exit (a bad
 *      one costs 32 distances); local optimisation, 2 rounds per new best and to
 *      convergence on the final best; then the band's sigma and the inlier mask over
 *      all n (2 passes)
 *   3. consensus test; normalise again on the inliers       1 pass
 *   4. J1 + 3 IRLS steps on the inliers (irls.c), and the   4 normal-matrix passes
 *      seed of the refinement (seed.c: the closed form of     + a polish; the grid
 *      §5, or a grid of focal lengths)                        25 passes
 *   5. Tukey Levenberg-Marquardt over all samples from the  one LM pass a step (of
 *      robust start and, without gross outliers, the plain    at most 1024 samples
 *      one (starts.c, refine.c), in epipole coordinates,      far from the minimum
 *      Newton's Hessian near the minimum; the mask at         from 2048); the mask
 *      inlier_k sigma                                         1 pass
 *   6. the finish on the mask and its 3 x 3 block jackknife   2 passes (uncertainty.c)
 *      for the standard deviations; FLOWCAL_MODEL_AUTO's      1-2 passes; when fdot =
 *      choice of model and its doubt; whether the flow        0 is chosen, one more
 *      fixes f (model.c)                                      refinement and finish
 *   7. reconstruct: depths and the sign of v (§6)           1 pass
 *
 * With f known (FLOWCAL_MODEL_KNOWN_FOCAL), stage 2 draws eight-point samples and stages
 * 4-6 are egomotion.c's, whose header lists their cost.
 * flowcal_solve() at the end is the driver; no stage is inlined into it, so that only
 * one stage's frame is on the stack at a time. */
#include <string.h>

#include "calibrate.h"
#include "egomotion.h"
#include "irls.h"
#include "lmeds.h"
#include "model.h"
#include "normalize.h"
#include "options.h"
#include "pair.h"
#include "refine.h"
#include "seed.h"
#include "starts.h"

/* What the driver keeps besides the context, in the workspace: the options the stages
 * work with (a copy, whose model AUTO changes), the LMedS answer, the fitted pair and
 * the answer's pair in pixels, the calibration, a normalisation matrix, the IRLS count
 * and the driver's flags. */
typedef struct solve_ws {
    flowcal_options opt;
    flowcal_ctx cx;
    flowcal_lmeds_out lm;
    flowcal_cw cw, pix, cal;
    flowcal_calibration calib;
    flowcal_real H[9];
    uint32_t iterations;
    int mask_set, refined, robust_ok;
} solve_ws;

/* The stages' arrays (flowcal_internal.h): LMedS calls the fits, so they have slices
 * of their own; the seeds and the refinement run after them and share the region. */
typedef union solve_scratch {
    struct {
        flowcal_fit_ws fit;
        flowcal_lmeds_ws lmeds;
    } est;
    flowcal_seed_ws seed;
    flowcal_refine_ws refine;
    flowcal_ego_ws ego;
} solve_scratch;

/* The public size counts this and the stages' arrays: FLOWCAL_WORKSPACE_SCRATCH_REALS
 * is every real of both exactly, the options are sizeof(flowcal_options), and
 * FLOWCAL_WORKSPACE_STATE_WORDS words of pointer size hold the pointers, counts,
 * status and flags and the padding the compiler puts around them on the ABIs built
 * here (the Cortex-M7 double build pads most: a real is aligned to 8, a pointer is 4).
 * So the check is a bound, not an equality: an ABI that pads more fails it, at compile
 * time. The lower bound (the non-real members without padding) keeps the count of
 * reals exact where nothing pads (Cortex-M4F float: it is an equality there). */
#define SOLVE_NONREAL_BYTES \
    (15u * sizeof(void *) + 6u * sizeof(size_t) + sizeof(flowcal_weighting) + \
     sizeof(flowcal_model) + 5u * sizeof(int) + 5u * sizeof(uint32_t) + \
     sizeof(flowcal_status))
#define SOLVE_REAL_BYTES \
    (FLOWCAL_WORKSPACE_SCRATCH_REALS * sizeof(flowcal_real) + sizeof(flowcal_options))
typedef char flowcal_scratch_size_check
    [(sizeof(solve_ws) + sizeof(solve_scratch) <=
          SOLVE_REAL_BYTES + FLOWCAL_WORKSPACE_STATE_WORDS * sizeof(void *) &&
      sizeof(solve_ws) + sizeof(solve_scratch) >= SOLVE_REAL_BYTES + SOLVE_NONREAL_BYTES)
         ? 1
         : -1];

/* What the workspace is aligned to: the largest size among the types in solve_ws (a
 * real, a pointer, size_t; the enums, ints and uint32_t of the options and the counts
 * are 4 bytes). These sizes are powers of two and each type's alignment divides its
 * size, so the largest is a multiple of every alignment. */
#define SOLVE_MAX(a, b) ((a) > (b) ? (a) : (b))
#define SOLVE_ALIGN \
    SOLVE_MAX(SOLVE_MAX(sizeof(flowcal_real), sizeof(void *)), \
              SOLVE_MAX(sizeof(size_t), sizeof(uint32_t)))

static size_t count_marked(const uint8_t *mask, size_t n)
{
    size_t i, c = 0;
    for (i = 0; i < n; i++) {
        c += mask[i] ? 1u : 0u;
    }
    return c;
}

/* A standard deviation in the calibration frame divided by its unit, keeping the
 * "not determined" marker. Not inlined: report() would hold six copies. */
FLOWCAL_NOINLINE static flowcal_real scale_sd(flowcal_real sd, flowcal_real unit)
{
    return (sd >= FLOWCAL_REAL_MAX) ? FLOWCAL_REAL_MAX : sd / unit;
}

/* The workspace carved, aligned for the real type and pointers (SOLVE_ALIGN): what the
 * stages keep (solve_ws) and their arrays (solve_scratch), then n reals, with a
 * rolling shutter n flow samples, then the n-byte mask, then the eigen-solver's
 * FLOWCAL_EIGEN_WORKSPACE bytes (none for Jacobi; it aligns them itself). The size
 * already holds the padding (256 >= alignment in FLOWCAL_WORKSPACE_FIXED). The options
 * copied: the stages' copy, whose model AUTO changes. */
static solve_ws *carve(const flowcal_flow *flow, size_t n, const flowcal_options *opt_in,
                       void *work)
{
    solve_ws *w = (solve_ws *)(void *)((unsigned char *)work +
                                       (SOLVE_ALIGN - (uintptr_t)work % SOLVE_ALIGN) %
                                           SOLVE_ALIGN);
    flowcal_ctx *cx = &w->cx;
    solve_scratch *ws = (solve_scratch *)(void *)(w + 1);
    static const flowcal_norm identity = {0, 0, 1, 1};
    /* every count, flag and real 0 (0.0 is all bits zero in IEEE 754) */
    memset(w, 0, sizeof *w);
    if (opt_in != NULL) {
        w->opt = *opt_in;
    } else {
        flowcal_options_init(&w->opt);
    }
    /* without self-calibration the checks let only a known f in: auto_model 0 */
#if FLOWCAL_WITH_SELF_CALIBRATION
    cx->auto_model = flowcal_model_plan(&w->opt);
#endif
    cx->T = identity;
    cx->fit_ws = &ws->est.fit;
    cx->lmeds_ws = &ws->est.lmeds;
    cx->seed_ws = &ws->seed;
    cx->refine_ws = &ws->refine;
    cx->ego_ws = &ws->ego;
    cx->scratch = (flowcal_real *)(void *)(ws + 1);
    cx->mask = (uint8_t *)(void *)(cx->scratch + n);
    cx->flow = flow;
    cx->n = n;
    cx->opt = &w->opt;
    cx->st = FLOWCAL_OK;
    return w;
}

/* The result's defaults (what a failed check leaves), the checks, the workspace carved:
 * NULL with result->status set when a check fails. */
FLOWCAL_NOINLINE static solve_ws *begin(const flowcal_flow *flow, size_t n,
                                        const flowcal_options *opt_in, void *work,
                                        size_t work_size, flowcal_result *result)
{
    flowcal_result_reset(result, n, (opt_in != NULL) ? opt_in->model : FLOWCAL_MODEL_AUTO);
    if (flow == NULL) {
        return NULL;
    }
    result->status = flowcal_check_inputs(flow, n, opt_in, work, work_size);
    return (result->status == FLOWCAL_OK) ? carve(flow, n, opt_in, work) : NULL;
}

/* Stages 0-1: the rolling shutter's correction and the normalisation. 0 when the
 * correction fails: the solve ends there, with the caller's model in the result. */
FLOWCAL_NOINLINE static int prepare(solve_ws *w)
{
    flowcal_ctx *cx = &w->cx;
    const flowcal_options *opt = &w->opt;
    const size_t n = cx->n;
#if FLOWCAL_WITH_ROLLING_SHUTTER
    if (opt->line_delay != 0) {
        /* A rolling shutter's velocities made a global shutter's (rolling_shutter.c),
         * into the workspace: every stage from here reads the corrected copy. */
        flowcal_flow *rs = (flowcal_flow *)(void *)(cx->scratch + n);
        flowcal_status st;
        cx->mask = (uint8_t *)(void *)(rs + n);
        st = flowcal_rolling_shutter(cx->flow, NULL, n, opt->line_delay, 0, rs);
        if (st != FLOWCAL_OK) {
            cx->st = st;
            return 0;
        }
        cx->flow = rs;
    }
#endif
    cx->eig_work = cx->mask + n;
    cx->st = flowcal_normalize_fit(cx->flow, n, NULL, cx->scratch, &cx->T);
    /* In normalised units the velocity noise scales by tau relative to the position
     * noise (mdot' = s tau mdot, m' = s m). */
    cx->kappa2 = opt->noise_ratio * cx->T.tau * opt->noise_ratio * cx->T.tau;
    cx->wt = (opt->estimator == FLOWCAL_EST_IRLS_PAPER) ? FLOWCAL_W_PAPER : FLOWCAL_W_SAMPSON;
    if (cx->wt == FLOWCAL_W_PAPER) {
        cx->kappa2 = 1; /* the paper's delta weighs velocity and position alike here */
    }
    return 1;
}

/* Stages 2-3: LMedS and its consensus test, the normalisation on the inliers. */
FLOWCAL_NOINLINE static void search(solve_ws *w)
{
    flowcal_ctx *cx = &w->cx;
    const flowcal_options *opt = &w->opt;
    const size_t n = cx->n;
    uint8_t *mask = cx->mask;
    flowcal_status st = cx->st;
    if (st == FLOWCAL_OK) {
        if (opt->robust) {
            st = flowcal_lmeds(cx, cx->scratch, mask, &w->lm);
            w->cw = w->lm.cw;
        } else {
            size_t i;
            for (i = 0; i < n; i++) {
                mask[i] = 1u;
            }
        }
    }
    w->mask_set = (st == FLOWCAL_OK);
    if (st == FLOWCAL_OK && count_marked(mask, n) < FLOWCAL_MIN_POINTS) {
        st = FLOWCAL_ERR_TOO_FEW_INLIERS;
    }
    if (st == FLOWCAL_OK && opt->robust &&
        w->lm.sigma * FLOWCAL_SQRT(cx->kappa2) >= FLOWCAL_R(0.5) * FLOWCAL_SQRT2) {
        /* The LMedS fit misses by half the median speed (sqrt 2 in these units; the
         * Sampson distance counts velocity error as velocity / kappa): it explains
         * nothing, as for a field of random vectors. Saying so beats any number. */
        st = FLOWCAL_ERR_NO_CONSENSUS;
    }
    if (st == FLOWCAL_OK && opt->robust && opt->model != FLOWCAL_MODEL_KNOWN_FOCAL) {
        /* Normalise again on the inliers alone: the outliers' flow (often the fastest)
         * should not set the unit of time for the fit. */
        st = flowcal_normalize_fit(cx->flow, n, mask, cx->scratch, &cx->T);
        cx->kappa2 = (cx->wt == FLOWCAL_W_PAPER)
                         ? FLOWCAL_R(1)
                         : opt->noise_ratio * cx->T.tau * opt->noise_ratio * cx->T.tau;
    }
    cx->st = st;
}

#if FLOWCAL_WITH_SELF_CALIBRATION
/* Stages 4-6: the calibration frame and the refinements' problem, the fit on the
 * inliers (IRLS to convergence without the refinement) and its seed; the refinement's
 * two starts and the model. */
FLOWCAL_NOINLINE static void self_calibrate(solve_ws *w)
{
    flowcal_ctx *cx = &w->cx;
    const flowcal_options *opt = &w->opt;
    const uint32_t steps = (opt->refine && opt->max_iterations > FLOWCAL_FIT_STEPS)
                               ? FLOWCAL_FIT_STEPS
                               : opt->max_iterations;
    flowcal_calib_frame(cx);
    cx->ra.flow = cx->flow;
    cx->ra.n = cx->n;
    cx->ra.Tc = &cx->Tc;
    cx->ra.kappa = FLOWCAL_SQRT(cx->ks2);
    cx->ra.tol = opt->tolerance;
    w->robust_ok = (cx->st == FLOWCAL_OK); /* what follows may fail and be rescued */
    if (cx->st == FLOWCAL_OK) {
        cx->st = flowcal_fit(cx, cx->mask, steps, &w->cw, &w->iterations);
    }
    if (cx->st == FLOWCAL_OK) {
        cx->st = flowcal_seed(cx, &w->cw, cx->mask, &cx->key);
    }
    if (w->robust_ok && opt->refine && opt->robust) {
        flowcal_refine_starts(cx); /* stage 5 */
    }
    if (opt->refine) {
        flowcal_choose_model(cx); /* stage 6 */
    }
}
#else /* not in this build: flowcal_check_inputs() refused every model but a known f */
#define self_calibrate(w) ((w)->cx.st = FLOWCAL_ERR_UNSUPPORTED)
#endif

/* The answer's pair (the refined parameters' or the fit's) in pixels: m' = H m and
 * mdot' = tau H mdot. */
FLOWCAL_NOINLINE static void pixel_pair(solve_ws *w)
{
    const flowcal_ctx *cx = &w->cx;
    if (w->refined) {
        flowcal_key_to_cw(&cx->key, &w->cal);
        flowcal_normalize_matrix(&cx->Tc, w->H);
        flowcal_cw_transform(&w->cal, w->H, cx->T.tau, &w->pix);
    } else {
        flowcal_normalize_matrix(&cx->T, w->H);
        flowcal_cw_transform(&w->cw, w->H, cx->T.tau, &w->pix);
    }
    (void)flowcal_cw_normalize(&w->pix);
}

/* Stage 7 and the result: the key parameters in pixels, depths and the sign of v,
 * the pair, the standard deviations, the mask. */
FLOWCAL_NOINLINE static flowcal_status report(solve_ws *w, flowcal_result *result,
                                              uint8_t *inliers, flowcal_real *depth,
                                              flowcal_real *points)
{
    flowcal_ctx *cx = &w->cx;
    const flowcal_options *opt = &w->opt;
    const size_t n = cx->n;
    flowcal_status st = cx->st;
    if (st == FLOWCAL_OK) {
        /* f'' = s f, fdot'' = s tau fdot, omega'' = tau omega (time unit tau). */
        cx->key.f /= cx->T.s;
        cx->key.fdot /= cx->T.s * cx->T.tau;
        cx->key.omega[0] /= cx->T.tau;
        cx->key.omega[1] /= cx->T.tau;
        cx->key.omega[2] /= cx->T.tau;
        if (opt->model == FLOWCAL_MODEL_KNOWN_FOCAL) {
            cx->key.f = opt->focal; /* exactly as given, not through s and back */
        }
        flowcal_key_to_calibration(&cx->key, &w->calib);
        st = flowcal_reconstruct(cx->flow, n, opt->cx, opt->cy, cx->mask, &w->calib, depth,
                                 points);
    }
    result->samples = w->lm.samples;
    result->iterations = w->iterations;
    result->refine_iterations = cx->refine_it;
    result->model = opt->model;
    result->status = st;
    if (w->mask_set) {
        /* what the robust step found, even when a later stage failed */
        result->n_inliers = count_marked(cx->mask, n);
        result->sigma = w->lm.sigma / cx->T.s;
    }
    if (st != FLOWCAL_OK) {
        return st;
    }
    flowcal_cw_to_mat(&w->pix, result->C, result->W);
    result->calib = w->calib;
    if (w->refined) {
        /* back from the calibration frame as the estimates themselves */
        int j;
        result->f_sigma = scale_sd(cx->sd[0], cx->T.s);
        result->fdot_sigma = scale_sd(cx->sd[1], cx->T.s * cx->T.tau);
        for (j = 0; j < 3; j++) {
            result->omega_sigma[j] = scale_sd(cx->sd[2 + j], cx->T.tau);
        }
        result->v_dir_sigma = cx->sd[5];
        result->f_sigma_noise = scale_sd(cx->sd[6], cx->T.s);
    }
    if (inliers != NULL) {
        size_t i;
        for (i = 0; i < n; i++) {
            inliers[i] = cx->mask[i];
        }
    }
    return FLOWCAL_OK;
}

flowcal_status flowcal_solve(const flowcal_flow *flow, size_t n,
                             const flowcal_options *opt_in, void *work, size_t work_size,
                             flowcal_result *result, uint8_t *inliers,
                             flowcal_real *depth, flowcal_real *points)
{
    solve_ws *w;
    if (result == NULL) {
        return FLOWCAL_ERR_BAD_ARG;
    }
    w = begin(flow, n, opt_in, work, work_size, result);
    if (w == NULL) {
        return result->status;
    }
    if (!prepare(w)) {
        result->status = w->cx.st;
        return w->cx.st;
    }
    search(w);
    if (w->opt.model == FLOWCAL_MODEL_KNOWN_FOCAL) {
        flowcal_egomotion(&w->cx, w->opt.robust ? &w->lm.cw : NULL, w->lm.sigma);
    } else {
        self_calibrate(w);
    }
    w->refined = w->opt.refine && w->cx.st == FLOWCAL_OK;
    if (w->cx.st == FLOWCAL_OK) {
        pixel_pair(w);
    }
    return report(w, result, inliers, depth, points);
}
