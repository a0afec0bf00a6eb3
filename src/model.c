/* SPDX-License-Identifier: BSD-3-Clause */
/*
 * model.c - which model the answer is in, and its sigma (stage 6 of solve.c): the
 * least-squares finish of the refined answer on the inliers (its standard deviations,
 * uncertainty.c), FLOWCAL_MODEL_AUTO's choice between a zooming camera and a constant
 * focal length (a Wald test of fdot = 0, the scene's side of the camera, and where the
 * jackknife shows model error a quasi-likelihood ratio too), the doubt between the two
 * models as part of f's and v's spread, and whether the flow fixes f at all.
 * Cost: 1-2 passes; when fdot = 0 is chosen, one more refinement (1-30 LM iterations)
 * and its finish.
 */
#include "model.h"
#include "calibrate.h"
#include "reconstruct.h"
#include "refine.h"
#include "uncertainty.h"

#if FLOWCAL_WITH_SELF_CALIBRATION /* the whole file (flowcal_config.h) */

/* chi^2_8 / 8 passes 3.3 with probability 0.001: the jackknife's 9 cells give its
 * variance 8 degrees of freedom, so a dispersion beyond this is model error. */
#define PHI_MODEL_ERROR FLOWCAL_R(3.3)
/* The second test's probe: the steps of the constant-focal refinement before its ratio
 * must be under log n for the refinement to go on. */
#define FIXED_PROBE 5u

/* The least-squares finish on the mask at key, with the standard deviations (no steps
 * with LMedS: the Tukey fit stands, 1.01x a fit on the true inliers without outliers
 * against 1.05x for least squares on the mask); without LMedS the whole fit, least
 * squares on all samples, then the finish at its answer. */
static flowcal_status finish_key(flowcal_ctx *cx, flowcal_key *key)
{
    flowcal_problem *ra = &cx->ra;
    const flowcal_options *opt = cx->opt;
    flowcal_status st;
    if (opt->model != FLOWCAL_MODEL_FREE) {
        key->fdot = 0;
    }
    ra->use = cx->mask;
    ra->c2 = 0;
    ra->model = opt->model;
    ra->max_iterations = opt->robust ? 0u : opt->max_iterations;
    if (ra->max_iterations > 0) {
        st = flowcal_refine(ra, key, cx->refine_ws);
        if (st != FLOWCAL_OK) {
            return st;
        }
    }
    st = flowcal_uncertainty(ra, key, cx->sd, &cx->refine_ws->fin);
    if (st == FLOWCAL_OK && ra->max_iterations == 0) {
        ra->iterations = 0;
    }
    return st;
}

#if FLOWCAL_WITH_ZOOM /* AUTO's choice between the two models (flowcal_config.h) */
/* The samples in the mask. */
static size_t mask_count(const flowcal_ctx *cx)
{
    size_t i, c = 0;
    for (i = 0; i < cx->n; i++) {
        c += cx->mask[i] ? 1u : 0u;
    }
    return c;
}

/* Inliers the key (calibration frame) puts behind the camera, with the sign of v that
 * puts the most in front (as flowcal_reconstruct() chooses it). */
static size_t behind(const flowcal_ctx *cx, const flowcal_key *key)
{
    const flowcal_norm *Tc = &cx->Tc;
    flowcal_key k = *key;
    flowcal_calibration c;
    size_t pos = 0, neg;
    int i;
    k.f /= Tc->s;
    k.fdot /= Tc->s * Tc->tau;
    for (i = 0; i < 3; i++) {
        k.omega[i] /= Tc->tau;
    }
    flowcal_key_to_calibration(&k, &c);
    neg = flowcal_depth_signs(cx->flow, cx->n, Tc->mx, Tc->my, cx->mask, &c, &pos);
    return neg < pos ? neg : pos;
}

/*
 * f's variance under fdot = 0 taken by the Wald test, which holds the zoom it set
 * aside. The test takes fdot = 0 where a zoom explains no more than one more parameter
 * explains by chance; the zoom is still possible, and where forward motion absorbs it
 * the two models' f can differ by more than f (the bench's zooming scenes: the
 * constant-focal answer 140-190% off at 3-5 sd, while the zooming fit leaves f
 * undetermined, sd up to 80 f). So f's variance is the models' average, each weighted
 * by its posterior probability (Schwarz's approximation, equal prior odds: the zoom's
 * is p = 1 / (1 + sqrt(n) exp(-z^2 / 2)), z^2 the Wald statistic the test used): the
 * constant-focal variance, plus p sd_free^2 + p (1 - p) Delta^2 for the zooming
 * answer's spread and the models' difference in f. p is 1/sqrt(n) at z = 0 (0.07 for
 * 200 inliers): a zooming fit whose sd is f/2 adds 0.13 f; one that cannot fix f at all
 * (sd = FLOWCAL_REAL_MAX) leaves f undetermined. It turns the bench's confounded zooms
 * from answers 140-190% off into focal_undetermined, and leaves the answers within
 * 3 sd as they are.
 */
static flowcal_real model_average(flowcal_real z2, size_t used, flowcal_real sd_free,
                                  flowcal_real delta)
{
    flowcal_real p;
    if (!(sd_free < FLOWCAL_REAL_MAX)) {
        return FLOWCAL_REAL_MAX;
    }
    p = FLOWCAL_R(1) / (FLOWCAL_R(1) + FLOWCAL_SQRT((flowcal_real)used) *
                                          FLOWCAL_EXP(-FLOWCAL_R(0.5) * z2));
    return p * sd_free * sd_free + p * (FLOWCAL_R(1) - p) * delta * delta;
}

#endif /* FLOWCAL_WITH_ZOOM */

/*
 * Whether the refined answer (key, sd: the finish's) leaves f undetermined. The flow
 * measures f through 1/f^2 (with the epipole and f omega1, f omega2 held, only C's
 * quadratic terms move with f, as 1/f^2: param.c), so the interval to trust is
 * q +- 2 sd_q for q = 1/f^2, sd_q = 2 sd / f^3; when it holds 0, f = infinity fits as
 * well and an answer would be a number the data do not hold. That is 4 sd >= f, with
 * sd[6], f's spread under the noise model (s^2 H^-1). (f - 2 sd <= 0, the same test
 * on f itself, lets a refinement that ran off to f = 2e9 px on forward motion answer.)
 * And f - 2 sd <= 0 with the reported sd, the block jackknife's, which also holds the
 * model error: its 4 sd would refuse well-determined flow, since it errs on the large
 * side and has 8 degrees of freedom of its own (test_accuracy: 3 of 200 scenes with a
 * bound under 10% of f), while this test refuses 2 more of the 20 degenerate realbench
 * flows with --fixed-focal (forward motion, a camera at rest) than 4 sd[6] alone. And
 * 4 sd >= f for the doubt between the models alone (doubt: the variance auto_choice()
 * added, 0 without it): it is not an estimate with degrees of freedom of its own but
 * the distance between two answers the flow cannot choose between, and where that is
 * a quarter of f or more the flow does not say which f it shows. realbench at seed 1:
 * the four TUM plain answers it refuses had f_sigma 0.69-1.18 f (one +105% off, at
 * 0.5 sd); RS-corrected TUM and Oxford unchanged; the synthetic model error lost 2
 * of 33 answers (defaults; 4-15% off), its control 1 of 26; the bench's weak zooms
 * (flowcal_bench --accuracy) 2-7 more of 100 per row. And f beyond FLOWCAL_F_AFFINE:
 * a refinement that ran towards an affine camera, where both spreads can look small
 * along a flat valley.
 */
static int undetermined(const flowcal_key *key, const flowcal_real sd[7], flowcal_real doubt)
{
    return !(FLOWCAL_R(4) * sd[6] < key->f) || !(FLOWCAL_R(2) * sd[0] < key->f) ||
           !(FLOWCAL_R(16) * doubt < key->f * key->f) ||
           !(key->f < FLOWCAL_F_AFFINE);
}

/*
 * f's standard deviation as the flow measures f, through q = 1/f^2 (undetermined()):
 * q +- sd_q (sd_q = 2 sd / f^3) is f in [f / sqrt(1 + r), f / sqrt(1 - r)], r = 2 sd / f,
 * longer on the side of the larger f; the reported sd is that interval's half-width,
 * 2 sd / ((sqrt(1 + r) + sqrt(1 - r)) sqrt(1 - r^2)) (the difference of the bounds
 * written without cancellation). It is sd to first order where f is well determined
 * and larger where it is not (sd / f 0.15: +6%, 0.3: +32%); finite wherever
 * undetermined() lets an answer through (r < 1). On realbench (LMedS seed 1) it puts
 * Oxford's views 2-3 (f half the truth) at 2.4 sd, where sd itself says 3.1, and
 * changes no other answer's side of 3 sd; within 1 sd it gives TUM 64% (sd: 57%), the
 * synthetic model error 64% (58%), its control 81% (77%).
 */
static flowcal_real q_halfwidth(flowcal_real f, flowcal_real sd)
{
    const flowcal_real r = FLOWCAL_R(2) * sd / f;
    if (!(sd < FLOWCAL_REAL_MAX) || !(r < 1)) {
        return FLOWCAL_REAL_MAX;
    }
    return FLOWCAL_R(2) * sd /
           ((FLOWCAL_SQRT(FLOWCAL_R(1) + r) + FLOWCAL_SQRT(FLOWCAL_R(1) - r)) *
            FLOWCAL_SQRT(FLOWCAL_R(1) - r * r));
}

#if FLOWCAL_WITH_ZOOM
/* phi, the jackknife's variance of fdot (sd[1]^2) over the noise model's (s^2 H^-1,
 * ra->var_fdot_h): 1 where independent noise is all there is; 0 where either is not
 * defined. AUTO's second test (choose_fixed()) and its doubt (model_weight()) read it. */
static flowcal_real dispersion(const flowcal_real sd[7], const flowcal_problem *ra)
{
    const flowcal_real vh = ra->var_fdot_h;
    return (sd[1] > 0 && sd[1] < FLOWCAL_REAL_MAX && vh > 0 && vh < FLOWCAL_REAL_MAX)
               ? sd[1] * sd[1] / vh
               : FLOWCAL_R(0);
}

/* The quasi-likelihood ratio of fdot = 0 against the zoom: the Tukey costs' difference
 * (both at c2_lm, over all samples) in units of the zoom's residual variance, over the
 * dispersion phi. */
static flowcal_real qlr(const flowcal_ctx *cx, flowcal_real cost_fixed, flowcal_real phi)
{
    const size_t dof = cx->used_lm > 7u ? cx->used_lm - 7u : 1u;
    const flowcal_real s2 = FLOWCAL_R(2) * cx->cost_lm / (flowcal_real)dof;
    return (s2 > 0) ? FLOWCAL_R(2) * (cost_fixed - cx->cost_lm) / (s2 * phi)
                    : FLOWCAL_REAL_MAX;
}

/*
 * FLOWCAL_MODEL_AUTO: fdot = 0 unless the flow asks for it. Given the zooming model's
 * answer cx->key with its standard deviations cx->sd (the normal equations on the
 * inliers), the Wald statistic (fdot / sd_fdot)^2 of fdot = 0, chi^2 with one degree
 * of freedom when the focal length is constant, is weighed against log n (Schwarz's
 * BIC): a zoom must explain more than one more parameter explains by chance, and more
 * so as n grows. Forward motion and zoom explain the same radial flow, so there sd_fdot
 * is large and fdot = 0 stands. The confound also makes a wrong basin: the camera
 * moving back while zooming in explains expanding flow too, with a zoom that model
 * error makes "significant". A rigid scene lies in front of the camera, so a zoom
 * whose answer puts more inliers behind it than the constant focal length does (beyond
 * 2% + 2, for distant points whose depth sign is noise) is not taken either (TUM
 * fr1/desk: 38 of 191 inliers behind for such an answer, v 171 degrees off; 0 with
 * fdot = 0). Returns 1 (by the test), 3 (by the second test below) or 2 (by the side
 * of the camera) with the constant-focal answer in cx->kz (refined as the zooming one was: c2 > 0 Tukey over
 * all samples, c2 = 0 least squares on the mask), 0 when the zoom stands (with the
 * statistic that decided it in *q_zoom: the Wald z^2, or the second test's ratio, and
 * *refined set when cx->kz is the constant-focal refinement), -1 when neither model
 * answers.
 * The refinement starts where the zooming fit's normal equations put its minimum under
 * fdot = 0 (flowcal_fixed_focal_start(), pred), when that fit fixes f: from the zooming
 * answer with fdot set to 0 it has the whole shift to make, and on TUM's prime lens it
 * stopped at other minima than --fixed-focal's, or kept under half the samples and
 * refused. Where the zooming fit does not fix f, its normal equations do not say where
 * f goes (a start 130% off, answered there), so the start is its answer with fdot = 0.
 * The Wald test reads the cost as a quadratic around the zoom's answer. Model error (a
 * rolling shutter, a tracker's correlated error) bends it: on TUM's prime lens the
 * constant-focal refinement's cost is 15x closer to the zoom's than the quadratic
 * says, and the zoom taken there had v 132-148 degrees off. Where the jackknife shows
 * that error (phi beyond PHI_MODEL_ERROR), a significant zoom gets a second test: the
 * quasi-likelihood ratio qlr(), the refined costs' difference over the zoom's residual
 * variance and phi, against the same log n. On white noise phi is mostly near 1 and
 * the Wald test alone decides, as it should where forward motion lets a constant focal
 * length fit nearly as well at an f 30-150% off (the bench's true zooms; their phi
 * reaches 8 on 1 scene in 100, so the second test runs there too). Where the two
 * tests disagree both models are answers the flow holds, and f's variance takes the
 * whole difference of their f squared besides the average: the bench's zooms that the
 * second test turns to fdot = 0 are then focal_undetermined rather than ok and 50% off.
 */
static int choose_fixed(flowcal_ctx *cx, int pred, flowcal_real *q_zoom, int *refined)
{
    flowcal_problem *ra = &cx->ra;
    const flowcal_key *key = &cx->key;
    const flowcal_real *sd = cx->sd, c2 = cx->c2_lm;
    const uint32_t max_it = cx->opt->max_iterations;
    flowcal_key *kz = &cx->kz;
    const size_t used = mask_count(cx), slack = used / 50u + 2u;
    /* sd 0 with fdot != 0: exact flow, which fixes fdot; FLOWCAL_REAL_MAX: it does not */
    flowcal_real z2 = (sd[1] >= FLOWCAL_REAL_MAX) ? FLOWCAL_R(0)
                      : (sd[1] > 0)               ? (key->fdot / sd[1]) * (key->fdot / sd[1])
                      : (key->fdot != 0)          ? FLOWCAL_REAL_MAX
                                                  : FLOWCAL_R(0);
    const flowcal_real logn = FLOWCAL_LOG((flowcal_real)used), phi = dispersion(sd, ra);
    size_t back = 0;
    *q_zoom = z2; /* the evidence for the zoom, for its doubt (auto_choice()) */
    *refined = 0;
    const int forced = cx->auto_model == 2; /* fdot = 0 whatever the flow says */
    int test = z2 < logn, second = 0, only = 0;
    if (!test) {
        back = behind(cx, key);
        second = c2 > 0 && phi > PHI_MODEL_ERROR;
        only = second && back <= slack && !forced;
        if (back <= slack && !second && !forced) {
            return 0; /* a significant zoom with the scene in front: no second refinement */
        }
    }
    if (!pred) {
        *kz = *key;
        kz->fdot = 0;
    }
    ra->use = (c2 > 0) ? NULL : cx->mask;
    ra->c2 = c2;
    ra->model = FLOWCAL_MODEL_FIXED_FOCAL;
    /* for the second test alone, a probe first: the LM's cost only falls, so a probe
     * whose ratio is not under log n leaves the zoom standing (on the bench's zooms at
     * n = 1000 the full refinement there cost 13% more instructions, the probe 7%, with
     * the same answers) */
    ra->max_iterations = (only && max_it > FIXED_PROBE) ? FIXED_PROBE : max_it;
    ra->iterations = 0;
    if (used <= 7u || flowcal_refine(ra, kz, cx->refine_ws) != FLOWCAL_OK) {
        return forced ? -1 : 0; /* the zooming answer stands */
    }
    cx->refine_it += ra->iterations;
    *refined = 1;
    if (second) {
        flowcal_real q = qlr(cx, ra->cost, phi);
        if (q < logn && ra->iterations == ra->max_iterations && ra->max_iterations < max_it) {
            /* decided: the rest of the refinement for the answer itself */
            ra->max_iterations = max_it - ra->max_iterations;
            ra->iterations = 0;
            if (flowcal_refine(ra, kz, cx->refine_ws) != FLOWCAL_OK) {
                return forced ? -1 : 0;
            }
            cx->refine_it += ra->iterations;
            q = qlr(cx, ra->cost, phi);
        }
        *q_zoom = q;
        if (q < logn) {
            test = 3; /* by the second test, against the Wald test */
            z2 = (q > 0) ? q : FLOWCAL_R(0);
        } else if (back <= slack && !forced) {
            return 0; /* the zoom stands by both tests, the scene in front */
        }
    }
    if (c2 > 0 && 2u * ra->used < cx->used_lm) {
        /* A constant focal length that keeps under half the samples the zoom keeps
         * within the same Tukey cutoff does not describe this flow, and the zoom
         * either does not fix fdot (the test passed: a weak fdot, as forward motion
         * makes it) or puts the scene behind the camera: neither model answers, f is
         * undetermined. On the bench's zooming scenes the fixed refinement can run
         * into a corner that keeps a few dozen samples, and came back ok up to 95 sd
         * off. */
        return -1;
    }
    if (test) {
        cx->averaged = model_average(z2, used, sd[0], key->f - kz->f);
        if (test == 3) {
            cx->averaged += (key->f - kz->f) * (key->f - kz->f);
        }
    }
    /* forced against a zoom the flow shows: as when its answer put the scene behind */
    return test ? test : (forced || back > behind(cx, kz) + slack) ? 2 : 0;
}

/*
 * AUTO's doubt about its own model, as part of f's spread. Model error on real flow
 * makes a zoom look significant where the lens is fixed (realbench: fdot 3-17
 * jackknife sd from 0 on TUM's prime lens, with answers 47-70% off and v in the wrong
 * basin), and forward motion can absorb a real zoom at another f: one flow field does
 * not say which model holds, and the two models' f differ. In the zooming fit (key,
 * sd: its finish; c01 = cov(f, fdot)) the answer with fdot = 0 is, to first order,
 * f - (c01 / sd_fdot^2) fdot: the models' f differ by Delta = c01 fdot / sd_fdot^2.
 * Where fdot = 0 holds, Delta is noise of variance c01^2 / sd_fdot^2 (Hausman: the
 * difference of an efficient and a consistent estimator), and what Delta^2 has beyond
 * that, c01^2 / sd_fdot^2 (z^2 - 1), z = fdot / sd_fdot, is the doubt. It counts in
 * the share the noise model does not explain: phi = sd_fdot^2 / (fdot's s^2 H^-1
 * variance) is 1 where independent noise is all there is (the synthetic zooms: a zoom
 * the data show is taken as shown) and 2-45 on real flow, so the weight is 1 - 1/phi;
 * but 1 where AUTO answers fdot = 0 only because the zoom's answer put the scene
 * behind the camera (choose_fixed() returns 2): there the flow asks for a zoom and the
 * constant-focal f is taken against it (the bench's zooms at n = 10^4 gave such
 * answers 104-167% off at 3-31 sd with the discount).
 * The shift Delta is f's response to fdot = 0 twice over: in the jackknife's spread
 * (c01 / sd_fdot^2, as above) and in the fit's normal equations (the first-order
 * constrained minimum, kz when the zooming fit fixes f: flowcal_fixed_focal_start()),
 * which is where the constant-focal refinement goes. Under the noise model they agree;
 * model error can make the jackknife's regression near 0 while f moves 9% (an
 * RS-corrected TUM flow answered 6.8% off at 3.1 sd). The doubt takes the larger: the
 * jackknife's alone would cover the bench's zooms, the normal equations' alone left
 * RS-corrected and synthetic flows 52-68% off at 4-8 sd. Not when the zoom lowers the
 * cost a hundredfold (fdot^2 over its s^2 H^-1 variance, per degree of freedom,
 * >= 100: noise-free flow, where both spreads are rounding and phi is noise).
 * model_weight() returns the weight times (z^2 - 1) / z^2, so that the doubt is that
 * times Delta^2 (shift2()), 0 on average where a model holds; flowcal_choose_model()
 * adds it to f's variance whichever model AUTO answers in. The same weight times the
 * squared angle between the two models' v (the constant-focal refinement's, or its
 * first-order start's) goes into v's variance: v moves between the models too.
 */
static flowcal_real model_weight(const flowcal_key *key, const flowcal_real sd[7],
                                 const flowcal_problem *ra, int full)
{
    const flowcal_real phi = dispersion(sd, ra);
    flowcal_real z2, r;
    size_t dof = ra->used > 7u ? ra->used - 7u : 1u;
    if (!(phi > 0) || !(sd[0] < FLOWCAL_REAL_MAX)) {
        return FLOWCAL_R(0);
    }
    z2 = (key->fdot / sd[1]) * (key->fdot / sd[1]);
    r = key->fdot * key->fdot / ra->var_fdot_h / (flowcal_real)dof; /* the zoom's effect */
    if (!(r < FLOWCAL_R(100)) || !(z2 > FLOWCAL_R(1)) || !(phi > FLOWCAL_R(1) || full)) {
        return FLOWCAL_R(0);
    }
    return (full ? FLOWCAL_R(1) : FLOWCAL_R(1) - FLOWCAL_R(1) / phi) *
           (FLOWCAL_R(1) - FLOWCAL_R(1) / z2);
}

/* f's shift under fdot = 0, squared: the jackknife's c01 fdot / sd_fdot^2, or the
 * normal equations' (kz: flowcal_fixed_focal_start(), NULL without), the larger. */
static flowcal_real shift2(const flowcal_key *key, const flowcal_real sd[7],
                           const flowcal_problem *ra, const flowcal_key *kz)
{
    flowcal_real d = ra->cov_f_fdot / sd[1] * (key->fdot / sd[1]), d2 = d * d;
    if (kz != NULL && (kz->f - key->f) * (kz->f - key->f) > d2) {
        d2 = (kz->f - key->f) * (kz->f - key->f);
    }
    return d2;
}

/* The angle between two answers' directions of translation, squared (radians). */
static flowcal_real angle2(const flowcal_real a[3], const flowcal_real b[3])
{
    flowcal_real c = FLOWCAL_FABS(a[0] * b[0] + a[1] * b[1] + a[2] * b[2]), t;
    t = FLOWCAL_ACOS(c < FLOWCAL_R(1) ? c : FLOWCAL_R(1));
    return t * t;
}

/* A zoom whose evidence (Wald statistic or quasi-likelihood ratio) is beyond this many
 * times log n is doubted by model averaging (zoom_doubt()); a weaker one keeps the doubt
 * of model_weight(), which the spurious zooms of a prime lens under model error need
 * (TUM: one at 3.5 log n answered 26% off at 8 sd without it). */
#define ZOOM_STRONG FLOWCAL_R(5)

/*
 * The doubt in a strongly zooming answer, as part of f's variance (d2: the models' difference in
 * f, squared; q_zoom: the evidence that took the zoom). Two reasons to doubt it:
 *   - the flow may hold fdot = 0 nearly as well: Bayesian model averaging with the
 *     constant focal length's posterior p = 1 / (1 + exp(q / 2) / sqrt(n)) (Schwarz's
 *     approximation, equal prior odds, q the Wald statistic or, where the second test
 *     ran, its quasi-likelihood ratio) adds p sd^2 + p (1 - p) d2;
 *   - the jackknife shows model error (phi beyond PHI_MODEL_ERROR, beyond its own
 *     sampling noise), which makes a zoom look significant on a prime lens: the share
 *     of fdot's spread the noise does not explain, 1 - PHI_MODEL_ERROR / phi, of d2
 *     (on TUM's rolling-shutter-corrected flow a zoom 52% off with v 140 degrees off
 *     passed both tests at phi = 7; this makes it focal_undetermined).
 * The larger counts; v's doubt takes the larger weight times the models' angle. On
 * synthetic zooms, where phi spreads over 0.2-10 with no model error at all, a weight
 * of 1 - 1/phi made two in five answers focal_undetermined that the zooming model
 * itself answered within 10%.
 */
static flowcal_real zoom_doubt(const flowcal_ctx *cx, flowcal_real q_zoom, flowcal_real d2,
                               flowcal_real *v_weight)
{
    const flowcal_real sd0 = cx->sd[0], phi = dispersion(cx->sd, &cx->ra);
    const flowcal_real e = (q_zoom < FLOWCAL_R(80)) ? FLOWCAL_EXP(FLOWCAL_R(0.5) * q_zoom)
                                                    : FLOWCAL_EXP(FLOWCAL_R(40));
    const flowcal_real p =
        FLOWCAL_R(1) / (FLOWCAL_R(1) + e / FLOWCAL_SQRT((flowcal_real)mask_count(cx)));
    const flowcal_real w = (phi > PHI_MODEL_ERROR) ? FLOWCAL_R(1) - PHI_MODEL_ERROR / phi
                                                   : FLOWCAL_R(0);
    const flowcal_real bma = p * sd0 * sd0 + p * (FLOWCAL_R(1) - p) * d2;
    *v_weight = (w > p) ? w : p;
    return (w * d2 > bma) ? w * d2 : bma;
}

/* AUTO after the zooming model's finish (cx->st FLOWCAL_OK; it the finish's steps):
 * the choice, and the doubt in f's and v's sd. Returns 1 when fdot = 0 was taken by
 * the second test against the Wald test's zoom (a refusal is then the zoom's). */
static int auto_choice(flowcal_ctx *cx, uint32_t it)
{
    flowcal_real *sd = cx->sd;
    flowcal_real spread = 0, full = 0, weight, weight_full, vspread = 0, q = 0;
    int fixed, pred, refined;
    /* the first-order fdot = 0 answer, where the zooming fit fixes f: the doubt's
     * second estimate of the shift and choose_fixed()'s start */
    pred = !undetermined(&cx->key, sd, 0) &&
           flowcal_fixed_focal_start(&cx->key, &cx->kz, &cx->refine_ws->fin);
    weight = model_weight(&cx->key, sd, &cx->ra, 0);
    weight_full = model_weight(&cx->key, sd, &cx->ra, 1);
    if (weight_full > 0) {
        const flowcal_real d2 = shift2(&cx->key, sd, &cx->ra, pred ? &cx->kz : NULL);
        spread = weight * d2;
        full = weight_full * d2;
    }
    fixed = choose_fixed(cx, pred, &q, &refined);
    if (fixed == 2 && refined && weight_full > 0) {
        /* fdot = 0 taken against the zoom: the doubt is the two refinements' difference,
         * which the first-order shift can understate many times over where the
         * constant focal length's valley is long (an RS-corrected TUM flow: zoom
         * 247 px, constant 1030 px, first-order shift 1.0 of their 5.7 units) */
        const flowcal_real dr = cx->kz.f - cx->key.f;
        if (weight_full * dr * dr > full) {
            full = weight_full * dr * dr;
        }
    }
    if (fixed == 0 && weight_full > 0 &&
        q >= ZOOM_STRONG * FLOWCAL_LOG((flowcal_real)mask_count(cx))) {
        /* the models' difference as far as the constant focal length was refined */
        flowcal_real d2 = shift2(&cx->key, sd, &cx->ra, (pred || refined) ? &cx->kz : NULL);
        spread = zoom_doubt(cx, q, d2, &weight);
    }
    if (fixed > 0 || (fixed == 0 && (pred || refined))) {
        /* v's share of the doubt: the angle between the two models' answers (kz: the
         * constant-focal refinement, or its first-order start) */
        vspread = (fixed == 2 ? weight_full : weight) * angle2(cx->key.v, cx->kz.v);
    }
    if (fixed < 0) {
        cx->st = FLOWCAL_ERR_FOCAL_UNDETERMINED;
    } else if (fixed) {
        cx->opt->model = FLOWCAL_MODEL_FIXED_FOCAL;
        cx->key = cx->kz;
        /* as the counter it was: a refinement that stops at once leaves it */
        cx->ra.iterations = it;
        cx->st = finish_key(cx, &cx->key);
        cx->refine_it += cx->ra.iterations;
        if (fixed == 2) {
            spread = full; /* fdot = 0 against a zoom the flow shows: no discount */
        }
    }
    spread += cx->averaged; /* 0 unless AUTO took fdot = 0 by its test */
    if (cx->st == FLOWCAL_OK && spread > 0 && sd[0] < FLOWCAL_REAL_MAX) {
        cx->doubt = spread;
        sd[0] = (spread < FLOWCAL_REAL_MAX) ? FLOWCAL_SQRT(sd[0] * sd[0] + spread)
                                            : FLOWCAL_REAL_MAX;
    }
    if (cx->st == FLOWCAL_OK && vspread > 0 && sd[5] < FLOWCAL_REAL_MAX) {
        sd[5] = FLOWCAL_SQRT(sd[5] * sd[5] + vspread);
    }
    return fixed == 3;
}

#endif /* FLOWCAL_WITH_ZOOM */

int flowcal_model_plan(flowcal_options *opt)
{
    /* FLOWCAL_MODEL_FIXED_FOCAL is AUTO's choice with fdot = 0 imposed, so that its
     * f_sigma holds the same doubt between the models: on TUM's prime lens 64% of its
     * answers were within 3 sd without it, 100% with it. Without the zoom in the
     * build, AUTO is FIXED_FOCAL and that its own fit (no zooming one to doubt). */
    const int plan = !FLOWCAL_WITH_ZOOM                                      ? 0
                     : (opt->model == FLOWCAL_MODEL_AUTO)                      ? 1
                     : (opt->model == FLOWCAL_MODEL_FIXED_FOCAL && opt->refine) ? 2
                                                                          : 0;
    if (plan) {
        opt->model = FLOWCAL_MODEL_FREE; /* until flowcal_choose_model() has looked */
    } else if (opt->model == FLOWCAL_MODEL_AUTO) {
        opt->model = FLOWCAL_MODEL_FIXED_FOCAL;
    }
    return plan;
}

void flowcal_choose_model(flowcal_ctx *cx)
{
    int against = 0;
    cx->averaged = 0;
    cx->doubt = 0;
    if (cx->st == FLOWCAL_OK) {
        uint32_t it;
        cx->ra.iterations = 0;
        cx->st = finish_key(cx, &cx->key);
        it = cx->ra.iterations;
        cx->refine_it += it;
#if FLOWCAL_WITH_ZOOM
        if (cx->st == FLOWCAL_OK && cx->auto_model) {
            against = auto_choice(cx, it) && cx->auto_model == 1;
        }
#endif
    }
    if (cx->st == FLOWCAL_OK && undetermined(&cx->key, cx->sd, cx->doubt)) {
        cx->st = FLOWCAL_ERR_FOCAL_UNDETERMINED;
    }
    if (cx->st == FLOWCAL_OK) {
        cx->sd[0] = q_halfwidth(cx->key.f, cx->sd[0]);
        cx->sd[6] = q_halfwidth(cx->key.f, cx->sd[6]);
    }
    if (against && cx->st == FLOWCAL_ERR_FOCAL_UNDETERMINED) {
        /* fdot = 0 held the flow as well as the zoom the Wald test saw, and neither fixes
         * f: the flow shows a zoom, so the refusal is the zoom's */
        cx->opt->model = FLOWCAL_MODEL_FREE;
    }
}

#endif /* FLOWCAL_WITH_SELF_CALIBRATION */
