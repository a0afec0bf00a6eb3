/* SPDX-License-Identifier: BSD-3-Clause */
/*
 * test_refine.c - the refinement of the key parameters (issue 9): the pair built from
 * theta, exactness, the reduced models, the standard deviations against Monte-Carlo
 * errors and the Cramer-Rao bound, and the multi-frame fusion of f.
 */
#include "testutil.h"
#include "crb.h"
#include "truth.h"

#include "kernels.h"

#define N 150
static flowcal_flow g_flow[N];
static unsigned char g_work[FLOWCAL_WORKSPACE_SIZE(N)];

static flowcal_status solve(const scene *s, flowcal_model model, double focal,
                            flowcal_result *r)
{
    flowcal_options opt;
    flowcal_options_init(&opt);
    opt.cx = (flowcal_real)s->cx;
    opt.cy = (flowcal_real)s->cy;
    opt.model = model;
    opt.focal = (flowcal_real)focal;
    return flowcal_solve(g_flow, N, &opt, g_work, sizeof g_work, r, NULL, NULL, NULL);
}

/* The next scene after *seed whose CRB on f is at most crb_max relative. */
static void next_scene(uint64_t *seed, double crb_max, double fdot_scale, scene *s,
                       double sd[6])
{
    for (;;) {
        scene_random(s, ++*seed, 400, 1500, 4);
        s->fdot *= fdot_scale;
        s->noise_pos = 0.1;
        s->noise_vel = 0.1;
        if (crb_key(s, N, sd) && sd[0] / s->f <= crb_max) {
            return;
        }
    }
}

/* eqs. (10)-(11) as param.c builds them agree with the test's own construction
 * (truth.c) up to scale and sign, for random key parameters. */
static void test_pair_from_key(void **state)
{
    uint64_t seed;
    double worst = 0;
    (void)state;
    for (seed = 1; seed <= 200; seed++) {
        scene s;
        flowcal_key k;
        flowcal_cw cw;
        double C[9], W[9], a[9], b[9], na = 0, nb = 0, dot = 0;
        flowcal_real Cm[9], Wm[9];
        int i;
        scene_random(&s, seed, 300, 1500, 4);
        s.cx = 0;
        s.cy = 0;
        truth_pair(&s, C, W);
        /* paper frame: diag(-1, -1, 1) of the OpenCV one */
        k.f = (flowcal_real)s.f;
        k.fdot = (flowcal_real)s.fdot;
        k.omega[0] = (flowcal_real)-s.omega[0];
        k.omega[1] = (flowcal_real)-s.omega[1];
        k.omega[2] = (flowcal_real)s.omega[2];
        k.v[0] = (flowcal_real)-s.v[0];
        k.v[1] = (flowcal_real)-s.v[1];
        k.v[2] = (flowcal_real)s.v[2];
        flowcal_key_to_cw(&k, &cw);
        flowcal_cw_to_mat(&cw, Cm, Wm);
        for (i = 0; i < 9; i++) {
            a[i] = (double)Cm[i];
            b[i] = C[i];
            na += a[i] * a[i] + (double)Wm[i] * (double)Wm[i];
            nb += C[i] * C[i] + W[i] * W[i];
            dot += a[i] * b[i] + (double)Wm[i] * W[i];
        }
        worst = fmax(worst, 1 - fabs(dot) / sqrt(na * nb));
    }
    print_message("1 - |cos| between the pairs, worst of 200: %.2e\n", worst);
    assert_below(worst, 100 * EPS_REAL);
}

/* Noise-free flow: every model returns the truth (fdot = 0 scenes for the reduced
 * ones), f exactly the given one in the known-focal model. */
static void test_exact_models(void **state)
{
    uint64_t seed;
    double worst[3] = {0, 0, 0};
    int m;
    (void)state;
    for (seed = 1; seed <= 40; seed++) {
        scene s;
        scene_random(&s, seed, 300, 1500, 4);
        for (m = 0; m < 3; m++) {
            flowcal_result r;
            double e;
            if (m > 0) {
                s.fdot = 0;
            }
            scene_flow(&s, N, g_flow, NULL, NULL);
            assert_int_equal(solve(&s, (flowcal_model)m, s.f, &r), FLOWCAL_OK);
            e = fmax(rel_err(r.calib.f, s.f), fmax(vec_err(r.calib.omega, s.omega),
                                                   dir_err(r.calib.v_dir, s.v)));
            if (m == 0) {
                e = fmax(e, fabs((double)r.calib.fdot - s.fdot) / s.f);
            } else {
                assert_true(r.calib.fdot == 0);
                assert_true(r.fdot_sigma == 0);
            }
            if (m == 2) {
                assert_true(r.calib.f == (flowcal_real)s.f);
                assert_true(r.f_sigma == 0);
            }
            worst[m] = fmax(worst[m], e);
        }
    }
    print_message("noise-free worst error: free %.2e, fixed focal %.2e, known focal %.2e\n",
                  worst[0], worst[1], worst[2]);
    for (m = 0; m < 3; m++) {
        assert_below(worst[m], TOL_EXACT);
    }
}

/*
 * The standard deviations are calibrated: over well-conditioned scenes (CRB on f at
 * most 5%, 0.1 px noise) the share of solves whose focal error is within f_sigma is
 * that of a normal within 1 sd (68%; issue 9 asks 60-75%), likewise for the angle of v
 * (a 2-D error: within 1 sd RMS radius 63%), and f_sigma follows the Cramer-Rao bound.
 * 300 solves: the share is known to +-2.7% (1 sd of a binomial).
 */
static void test_sigma_calibrated(void **state)
{
    uint64_t seed = 0;
    int count = 0, in_f = 0, in_v = 0, bad = 0;
    double ratio[300];
    (void)state;
    while (count < 300) {
        scene s;
        double sd[6], ev;
        flowcal_result r;
        next_scene(&seed, 0.05, 1, &s, sd);
        scene_flow(&s, N, g_flow, NULL, NULL);
        if (solve(&s, FLOWCAL_MODEL_FREE, 0, &r) != FLOWCAL_OK) {
            bad++;
            continue;
        }
        in_f += fabs((double)r.calib.f - s.f) <= (double)r.f_sigma;
        ev = dir_err(r.calib.v_dir, s.v); /* chord, = angle for small angles */
        in_v += ev <= (double)r.v_dir_sigma;
        ratio[count] = (double)r.f_sigma / (sd[0]);
        count++;
    }
    {
        int i, j;
        for (i = 1; i < count; i++) { /* insertion sort: 300 values */
            double x = ratio[i];
            for (j = i; j > 0 && ratio[j - 1] > x; j--) {
                ratio[j] = ratio[j - 1];
            }
            ratio[j] = x;
        }
    }
    print_message("within 1 sigma: f %.1f%%, v angle %.1f%% of %d (failed %d); median "
                  "f_sigma / CRB %.3f\n", 100.0 * in_f / count, 100.0 * in_v / count, count,
                  bad, ratio[count / 2]);
    assert_true(in_f >= 0.60 * count && in_f <= 0.75 * count);
    assert_true(in_v >= 0.55 * count && in_v <= 0.72 * count);
    assert_true(ratio[count / 2] > 0.8 && ratio[count / 2] < 1.25);
    assert_true(bad <= 3);
}

/*
 * Correlated tracker error (issue 14): the same scenes with, on top of the white
 * 0.1 px noise, a smooth error field on the velocities (12 Gaussian bumps of 80 px,
 * RMS 0.1 and 0.2 px/frame, scene_add_correlated()). The error is then no longer
 * independent from sample to sample. Measured on these 200 scenes per level, within
 * 1 and 3 sigma: s^2 H^-1 (810ed07) 35% / 80% and 23% / 65%; the block jackknife
 * 55% / 93% and 54% / 90%. Bounds: within 1 sigma 47-85% (the issue asks 50-80%; 47%
 * is 2 sd of the binomial below what is measured), within 3 sigma at least 87% (the
 * same margin below the 90% asked).
 */
static void test_sigma_correlated(void **state)
{
    const double level[2] = {0.1, 0.2};
    int k;
    (void)state;
    for (k = 0; k < 2; k++) {
        uint64_t seed = 1000;
        int count = 0, in1 = 0, in3 = 0, refused = 0;
        while (count + refused < 200) {
            scene s;
            double sd[6], e;
            flowcal_result r;
            next_scene(&seed, 0.05, 1, &s, sd);
            scene_flow(&s, N, g_flow, NULL, NULL);
            scene_add_correlated(&s, N, g_flow, level[k], 80, s.seed);
            if (solve(&s, FLOWCAL_MODEL_FREE, 0, &r) != FLOWCAL_OK) {
                refused++;
                continue;
            }
            e = fabs((double)r.calib.f - s.f);
            in1 += e <= (double)r.f_sigma;
            in3 += e <= 3 * (double)r.f_sigma;
            count++;
        }
        print_message("correlated error %.1f px/frame: within 1 sigma %.1f%%, 3 sigma %.1f%% "
                      "of %d answers (%d refused)\n", level[k], 100.0 * in1 / count,
                      100.0 * in3 / count, count, refused);
        assert_true(in1 >= 0.47 * count && in1 <= 0.85 * count);
        assert_true(in3 >= 0.87 * count);
        assert_true(refused <= 20);
    }
}

/* f_sigma grows as the scene approaches the §5 degeneracies: lateral translation
 * shrinking to zero (translation along the optical axis). The Cramer-Rao bound grows
 * about 3x per step here (lateral 1, 0.3, 0.1); f_sigma is the block jackknife's
 * (uncertainty.c), itself an estimate from 9 cells (8 degrees of freedom, a spread of
 * about 25% per scene): the median growth must be at least 2x per step, and no scene
 * may fall by more than that 25% at a step. focal_undetermined (f_sigma >= f/4) counts
 * as growth past what is answered. Measured: median 2.56x from lateral 1 to 0.3 (two
 * of the 20 scenes stayed flat, 1.00x), and at 0.1 most scenes are undetermined. */
static void test_sigma_grows(void **state)
{
    uint64_t seed = 0;
    int count = 0, i, j;
    double g1[20], g2[20];
    (void)state;
    while (count < 20) {
        scene s;
        double sd[6], rel[3];
        const double shrink[3] = {1, 0.3, 0.1};
        int k, ok = 1;
        next_scene(&seed, 0.05, 1, &s, sd);
        for (k = 0; k < 3 && ok; k++) {
            flowcal_result r;
            flowcal_status st;
            scene t = s;
            t.v[0] *= shrink[k];
            t.v[1] *= shrink[k];
            scene_flow(&t, N, g_flow, NULL, NULL);
            st = solve(&t, FLOWCAL_MODEL_FREE, 0, &r);
            /* focal_undetermined says f_sigma >= f/4: it grew past what is answered
             * (counting only the answered scenes would keep the ones whose estimate
             * of sigma came out small) */
            ok = st == FLOWCAL_OK || (k > 0 && st == FLOWCAL_ERR_FOCAL_UNDETERMINED);
            rel[k] = (st == FLOWCAL_OK) ? (double)r.f_sigma / t.f : HUGE_VAL;
        }
        if (!ok) {
            continue; /* another refusal: no growth to measure */
        }
        assert_true(isinf(rel[1]) || rel[1] > 0.75 * rel[0]);
        assert_true(isinf(rel[2]) || rel[2] > 0.75 * rel[1]);
        g1[count] = rel[1] / rel[0];
        g2[count] = isinf(rel[1]) ? HUGE_VAL : rel[2] / rel[1];
        count++;
    }
    for (i = 1; i < count; i++) { /* insertion sort of both: 20 values */
        double x = g1[i], y = g2[i];
        for (j = i; j > 0 && g1[j - 1] > x; j--) {
            g1[j] = g1[j - 1];
        }
        g1[j] = x;
        for (j = i; j > 0 && g2[j - 1] > y; j--) {
            g2[j] = g2[j - 1];
        }
        g2[j] = y;
    }
    print_message("median growth of f_sigma per step: %.2f, %.2f (smallest %.2f, %.2f; "
                  "inf: focal_undetermined)\n", g1[count / 2], g2[count / 2], g1[0], g2[0]);
    assert_true(g1[count / 2] > 2 && g2[count / 2] > 2);
}

/* On constant-focal scenes, fixing fdot = 0 makes f no worse (RMS over 150 noisy
 * scenes), and knowing f makes omega and v better. */
/* Flow too noisy for its motion: the library says f is undetermined rather than
 * answering (and every f it does give has a finite f_sigma: the refinement's sd under
 * f / 2, taken through q = 1/f^2, model.c's q_halfwidth()); the calibrated case
 * mostly still answers the motion. Its model has fdot = 0 while these scenes zoom by
 * 1% of f a frame, a flow of 2-3 px at the image's edge against 1.5 px of motion:
 * where the fit's residual reaches half the flow it says no_consensus, or where the
 * depths show no parallax above the noise no_translation, as flowcal.h promises,
 * rather than an answer the zoom bends. */
static void test_focal_undetermined(void **state)
{
    uint64_t seed;
    int undetermined = 0, answered = 0, calibrated = 0;
    (void)state;
    for (seed = 1; seed <= 30; seed++) {
        scene s;
        flowcal_result r;
        flowcal_status st;
        scene_random(&s, seed, 400, 1500, 1.5);
        s.noise_pos = 1.0;
        s.noise_vel = 1.0;
        scene_flow(&s, N, g_flow, NULL, NULL);
        st = solve(&s, FLOWCAL_MODEL_FREE, 0, &r);
        if (st == FLOWCAL_OK) {
            answered++;
            assert_true(r.f_sigma > 0 && r.f_sigma < FLOWCAL_REAL_MAX);
        } else if (st == FLOWCAL_ERR_FOCAL_UNDETERMINED) {
            undetermined++;
            st = solve(&s, FLOWCAL_MODEL_KNOWN_FOCAL, s.f, &r);
            assert_true(st == FLOWCAL_OK || st == FLOWCAL_ERR_NO_CONSENSUS ||
                        st == FLOWCAL_ERR_NO_TRANSLATION);
            calibrated += (st == FLOWCAL_OK);
        }
    }
    print_message("1 px noise on 1.5 px flow: %d of 30 focal_undetermined (%d of them "
                  "answered with f known), %d answered\n", undetermined, calibrated,
                  answered);
    assert_true(undetermined >= 5);
    assert_true(4 * calibrated >= 3 * undetermined);
}

static void test_reduced_models(void **state)
{
    uint64_t seed = 0;
    double ef[3] = {0, 0, 0}, eo[3] = {0, 0, 0}, ev[3] = {0, 0, 0};
    int count = 0, m;
    (void)state;
    while (count < 150) {
        scene s;
        double sd[6];
        flowcal_result r[3];
        int ok = 1;
        next_scene(&seed, 0.1, 0, &s, sd); /* fdot = 0 */
        scene_flow(&s, N, g_flow, NULL, NULL);
        for (m = 0; m < 3; m++) {
            ok = ok && solve(&s, (flowcal_model)m, s.f, &r[m]) == FLOWCAL_OK;
        }
        if (!ok) {
            continue;
        }
        for (m = 0; m < 3; m++) {
            double a = rel_err(r[m].calib.f, s.f), b = vec_err(r[m].calib.omega, s.omega),
                   c = dir_err(r[m].calib.v_dir, s.v);
            ef[m] += a * a;
            eo[m] += b * b;
            ev[m] += c * c;
        }
        count++;
    }
    print_message("RMS f error: free %.4f, fixed %.4f; omega: free %.4f, fixed %.4f, known "
                  "%.4f; v: free %.4f, fixed %.4f, known %.4f\n", sqrt(ef[0] / count),
                  sqrt(ef[1] / count), sqrt(eo[0] / count), sqrt(eo[1] / count),
                  sqrt(eo[2] / count), sqrt(ev[0] / count), sqrt(ev[1] / count),
                  sqrt(ev[2] / count));
    assert_true(ef[1] <= ef[0]);
    assert_true(eo[2] <= eo[1] && eo[1] <= eo[0]);
    assert_true(ev[2] <= ev[1] && ev[1] <= ev[0]);
}

/* FLOWCAL_MODEL_AUTO against the model that holds, over 150 scenes each: fdot = 0
 * (a prime lens), a 1%-per-frame zoom (scene_random's) and a 5% one. Printed: how
 * often it keeps fdot, and its RMS f error against the true model's. */
static void auto_case(double fdot_scale, double *free_share, double *ratio)
{
    uint64_t seed = 0;
    double e_auto = 0, e_true = 0;
    int count = 0, kept = 0;
    while (count < 150) {
        scene s;
        double sd[6], a, t;
        flowcal_result ra, rt;
        next_scene(&seed, 0.1, fdot_scale, &s, sd);
        scene_flow(&s, N, g_flow, NULL, NULL);
        if (solve(&s, FLOWCAL_MODEL_AUTO, 0, &ra) != FLOWCAL_OK ||
            solve(&s, fdot_scale == 0 ? FLOWCAL_MODEL_FIXED_FOCAL : FLOWCAL_MODEL_FREE, 0,
                  &rt) != FLOWCAL_OK) {
            continue;
        }
        assert_true(ra.model == FLOWCAL_MODEL_FREE || ra.model == FLOWCAL_MODEL_FIXED_FOCAL);
        assert_true(ra.model == FLOWCAL_MODEL_FREE || (ra.calib.fdot == 0 && ra.fdot_sigma == 0));
        kept += ra.model == FLOWCAL_MODEL_FREE;
        a = rel_err(ra.calib.f, s.f);
        t = rel_err(rt.calib.f, s.f);
        e_auto += a * a;
        e_true += t * t;
        count++;
    }
    *free_share = (double)kept / count;
    *ratio = sqrt(e_auto / e_true);
    print_message("auto, fdot %.0f%% of f per frame: fdot kept in %.0f%% of %d scenes; RMS f "
                  "error %.3f x the true model's\n", 100 * 0.01 * fdot_scale,
                  100 * *free_share, count, *ratio);
}

static void test_auto_model(void **state)
{
    double share, ratio;
    (void)state;
    /* A prime lens gets the constant-focal answer (measured: fdot kept in 3% of the
     * scenes, 1.05x the fixed model's error), a zoom keeps fdot (5% and 1% per frame:
     * 100%, 1.00x; the 1% case is printed only). With fewer inliers the test has less
     * power: on test_accuracy's scenes with 20% outliers (n = 150) AUTO gave 1.15x the
     * zooming model's RMS error, 25% and 45% 1.28x and 1.30x (the price of the choice
     * for a slowly zooming camera; those tests hold the model at FREE). */
    auto_case(0, &share, &ratio);
    assert_true(share <= 0.15);
    assert_below(ratio, 1.10);
    auto_case(5, &share, &ratio);
    assert_true(share >= 0.9);
    assert_below(ratio, 1.10);
    auto_case(1, &share, &ratio);
}

static void test_model_options(void **state)
{
    flowcal_options opt;
    flowcal_result r;
    scene s;
    (void)state;
    scene_random(&s, 3, 400, 1500, 4);
    s.noise_pos = 0.1;
    s.noise_vel = 0.1;
    scene_flow(&s, N, g_flow, NULL, NULL);
    flowcal_options_init(&opt);
    assert_int_equal(opt.model, FLOWCAL_MODEL_AUTO);
    assert_int_equal(opt.refine, 1);
    opt.model = FLOWCAL_MODEL_FIXED_FOCAL;
    opt.refine = 0; /* the closed form cannot hold fdot = 0 */
    assert_int_equal(flowcal_solve(g_flow, N, &opt, g_work, sizeof g_work, &r, NULL, NULL,
                                   NULL), FLOWCAL_ERR_BAD_ARG);
    opt.refine = 1;
    opt.model = FLOWCAL_MODEL_KNOWN_FOCAL;
    opt.focal = 0;
    assert_int_equal(flowcal_solve(g_flow, N, &opt, g_work, sizeof g_work, &r, NULL, NULL,
                                   NULL), FLOWCAL_ERR_BAD_ARG);
    opt.focal = (flowcal_real)NAN;
    assert_int_equal(flowcal_solve(g_flow, N, &opt, g_work, sizeof g_work, &r, NULL, NULL,
                                   NULL), FLOWCAL_ERR_NONFINITE);
    opt.model = (flowcal_model)4;
    opt.focal = 500;
    assert_int_equal(flowcal_solve(g_flow, N, &opt, g_work, sizeof g_work, &r, NULL, NULL,
                                   NULL), FLOWCAL_ERR_BAD_ARG);
    opt.model = FLOWCAL_MODEL_FREE;
    opt.refine = 2;
    assert_int_equal(flowcal_solve(g_flow, N, &opt, g_work, sizeof g_work, &r, NULL, NULL,
                                   NULL), FLOWCAL_ERR_BAD_ARG);
    opt.refine = 0; /* the paper's closed form: no deviations */
    {
        uint64_t seed = 0;
        double sd[6];
        next_scene(&seed, 0.05, 1, &s, sd);
    }
    scene_flow(&s, N, g_flow, NULL, NULL);
    opt.cx = (flowcal_real)s.cx;
    opt.cy = (flowcal_real)s.cy;
    assert_int_equal(flowcal_solve(g_flow, N, &opt, g_work, sizeof g_work, &r, NULL, NULL,
                                   NULL), FLOWCAL_OK);
    assert_true(r.f_sigma == 0 && r.v_dir_sigma == 0 && r.refine_iterations == 0);
}

/* Fusion of noisy frames of one camera: the fused f improves like 1/sqrt(frames), its
 * sigma says so, and a wild frame is rejected. */
static void test_fusion(void **state)
{
    uint64_t rng = 99;
    int trial, within = 0;
    double e1 = 0, e16 = 0;
    (void)state;
    for (trial = 0; trial < 200; trial++) {
        flowcal_fusion fu;
        int k;
        double f0 = 600, sd = 30;
        flowcal_fusion_init(&fu, 0);
        fu.gate = 5; /* at 3 sigma, 0.3% of 3200 good frames would be rejected */
        for (k = 0; k < 16; k++) {
            double f = f0 + sd * scene_normal(&rng);
            assert_int_equal(flowcal_fusion_add(&fu, (flowcal_real)f, (flowcal_real)sd),
                             FLOWCAL_OK);
            if (k == 0) {
                e1 += (f - f0) * (f - f0);
            }
            if (k == 7) { /* a wild frame with a confident sigma is not fused */
                assert_int_equal(flowcal_fusion_add(&fu, (flowcal_real)(3 * f0),
                                                    (flowcal_real)sd),
                                 FLOWCAL_ERR_INCONSISTENT);
            }
        }
        assert_int_equal(fu.frames, 16);
        assert_int_equal(fu.rejected, 1);
        e16 += ((double)fu.f - f0) * ((double)fu.f - f0);
        within += fabs((double)fu.f - f0) <= (double)fu.f_sigma;
        assert_true(fabs((double)fu.f_sigma - sd / 4) < 1e-3 * sd);
    }
    print_message("fusion: RMS error 1 frame %.2f px, 16 frames %.2f px; within sigma %d%%\n",
                  sqrt(e1 / 200), sqrt(e16 / 200), within / 2);
    assert_true(sqrt(e16 / e1) < 0.25 * 1.25 && sqrt(e16 / e1) > 0.25 / 1.25);
    assert_true(within >= 0.60 * 200 && within <= 0.76 * 200);
}

/* A wrong first frame is replaced once `restart` later frames agree among themselves;
 * bad input leaves the state alone. */
static void test_fusion_restart_and_input(void **state)
{
    flowcal_fusion fu, copy;
    (void)state;
    flowcal_fusion_init(&fu, 0);
    assert_int_equal(flowcal_fusion_add(&fu, 1500, 5), FLOWCAL_OK); /* wild, confident */
    assert_int_equal(flowcal_fusion_add(&fu, 600, 10), FLOWCAL_ERR_INCONSISTENT);
    assert_int_equal(flowcal_fusion_add(&fu, 605, 10), FLOWCAL_ERR_INCONSISTENT);
    assert_int_equal(flowcal_fusion_add(&fu, 598, 10), FLOWCAL_OK); /* third: takes over */
    assert_true(fabs((double)fu.f - 601) < 0.01);
    assert_int_equal(fu.frames, 3);
    assert_int_equal(fu.rejected, 1); /* the wild first frame */
    copy = fu;
    assert_int_equal(flowcal_fusion_add(&fu, (flowcal_real)NAN, 1), FLOWCAL_ERR_NONFINITE);
    assert_int_equal(flowcal_fusion_add(&fu, -1, 1), FLOWCAL_ERR_BAD_ARG);
    assert_int_equal(flowcal_fusion_add(&fu, 600, 0), FLOWCAL_ERR_BAD_ARG);
    assert_int_equal(flowcal_fusion_add(&fu, 600, FLOWCAL_REAL_MAX),
                     FLOWCAL_ERR_DEGENERATE_DATA);
    assert_int_equal(flowcal_fusion_add(NULL, 600, 1), FLOWCAL_ERR_BAD_ARG);
    assert_int_equal(flowcal_fusion_add(&fu, 600, (flowcal_real)INFINITY),
                     FLOWCAL_ERR_NONFINITE);
    /* the caller's settings are checked as the frame is: each one alone */
    fu.drift = (flowcal_real)NAN;
    assert_int_equal(flowcal_fusion_add(&fu, 600, 10), FLOWCAL_ERR_NONFINITE);
    fu.drift = -1;
    assert_int_equal(flowcal_fusion_add(&fu, 600, 10), FLOWCAL_ERR_BAD_ARG);
    fu.drift = copy.drift;
    fu.gate = (flowcal_real)INFINITY;
    assert_int_equal(flowcal_fusion_add(&fu, 600, 10), FLOWCAL_ERR_NONFINITE);
    fu.gate = 0;
    assert_int_equal(flowcal_fusion_add(&fu, 600, 10), FLOWCAL_ERR_BAD_ARG);
    fu.gate = copy.gate;
    fu.restart = 0;
    assert_int_equal(flowcal_fusion_add(&fu, 600, 10), FLOWCAL_ERR_BAD_ARG);
    fu.restart = copy.restart;
    flowcal_fusion_init(NULL, 0); /* nothing to do, and no crash */
    /* field by field: the struct has padding, which nothing defines */
    assert_true(fu.f == copy.f && fu.f_sigma == copy.f_sigma && fu.drift == copy.drift &&
                fu.gate == copy.gate && fu.restart == copy.restart &&
                fu.frames == copy.frames && fu.rejected == copy.rejected &&
                fu.challenger_f == copy.challenger_f &&
                fu.challenger_var == copy.challenger_var &&
                fu.challenger_frames == copy.challenger_frames);
    /* drift lets a slowly changing f through: 1% per frame for 30 frames */
    {
        int k;
        flowcal_fusion_init(&fu, (flowcal_real)0.01);
        for (k = 0; k < 30; k++) {
            double f = 600 * pow(1.01, k);
            assert_int_equal(flowcal_fusion_add(&fu, (flowcal_real)f, (flowcal_real)(0.02 * f)),
                             FLOWCAL_OK);
        }
        assert_true(fabs((double)fu.f - 600 * pow(1.01, 29)) < 0.03 * 600 * pow(1.01, 29));
    }
}

/*
 * Many samples (n = 6000, 25% outliers, the defaults): the refinement's steps far from
 * the minimum run on a subset of 1024 samples, and Newton's steps over all of them
 * finish (refine.c, "LM subset for large n"). Without that finish the answer would sit
 * about sqrt(6000 / 1024) = 2.4 of its sd from the minimum over all samples, and
 * within 1 sigma of the truth would fall from about 68% to under 30%. Measured
 * (40 constant-focal scenes whose CRB on f is at most 2%): see the message; bounds as
 * test_sigma_calibrated's, and every scene answered.
 */
#define NL 6000
static flowcal_flow g_flow_l[NL];
static unsigned char g_work_l[FLOWCAL_WORKSPACE_SIZE(NL)];

static void test_many_samples(void **state)
{
    uint64_t seed = 0;
    int count = 0, in_f = 0, in3 = 0, bad = 0;
    (void)state;
    while (count < 40) {
        scene s;
        double sd[6];
        flowcal_options opt;
        flowcal_result r;
        scene_random(&s, ++seed, 400, 1500, 4);
        s.fdot = 0;
        s.noise_pos = 0.1;
        s.noise_vel = 0.1;
        if (!crb_key(&s, NL, sd) || sd[0] / s.f > 0.02) {
            continue;
        }
        s.outlier_frac = 0.25;
        scene_flow(&s, NL, g_flow_l, NULL, NULL);
        flowcal_options_init(&opt);
        opt.cx = (flowcal_real)s.cx;
        opt.cy = (flowcal_real)s.cy;
        count++;
        if (flowcal_solve(g_flow_l, NL, &opt, g_work_l, sizeof g_work_l, &r, NULL, NULL,
                          NULL) != FLOWCAL_OK) {
            bad++;
            continue;
        }
        in_f += fabs((double)r.calib.f - s.f) <= (double)r.f_sigma;
        in3 += fabs((double)r.calib.f - s.f) <= 3 * (double)r.f_sigma;
    }
    print_message("n = %d, 25%% outliers: within 1 sigma %d, within 3 sigma %d of %d "
                  "(refused %d)\n", NL, in_f, in3, count, bad);
    assert_true(bad == 0);
    assert_true(in_f >= 0.5 * count && in3 >= 0.9 * count);
}

/*
 * AUTO on zooming scenes with many samples and outliers (n = 1000, 25% outliers, the
 * bench's scenes: tests/scene.c scene_random(), fdot 1% of f per frame): a constant
 * focal length that its Tukey refinement fits to under half the samples the zoom fits
 * is no answer, and the zoom's undetermined fdot none either (model.c choose_fixed(),
 * "AUTO half-support rule": focal_undetermined). Measured over
 * these 200 scenes, ok answers more than 10 f_sigma from the truth: double 7 without
 * that check, 3 with it; float 3 and 2. Bound 4: the double build fails without it.
 * The answers: 176 of 200 before AUTO's f_sigma held its doubt between the models
 * (model.c model_weight(), "AUTO model doubt"); with it 124 (double) / 128
 * (float), the others focal_undetermined: on these scenes fdot = 0 moves f by 30-150%
 * (forward motion absorbs the zoom), and the jackknife's own noise reads as model
 * error on about half of them. FREE answers 167 here. Bound 110: a doubt that
 * refuses every such zoom (weight 1, not 1 - 1/phi) answers 90 and fails. Where AUTO
 * takes fdot = 0 its f_sigma now averages in the zooming model (model.c
 * model_average(), "AUTO model average"): ok answers over 10 f_sigma off, double /
 * float, 2 / 1 -> 0 / 0, over 50% off 7 / 11 -> 3 / 8, answers 124 / 129 -> 120 / 126
 * (float with gcc or clang -O2 -ffast-math: 0-1 and 9); bounds 1 and 10, so that each
 * build fails one of them without it. Since the doubt also takes the shift from the
 * fit's normal equations ("AUTO model doubt"), 120 / 126 -> 107 / 114 answers, none over
 * 10 f_sigma: bound 100 (the doubt at weight 1 still fails it). With AUTO's second
 * test where the jackknife shows model error ("AUTO quasi-likelihood ratio"): 106 / 112,
 * over 50% off 3 / 8; without its whole-difference term in f's variance 6 / 12 (float
 * fails).
 */
#define NA 1000
static flowcal_flow g_flow_a[NA];
static unsigned char g_work_a[FLOWCAL_WORKSPACE_SIZE(NA)];

static void test_auto_zoom_outliers(void **state)
{
    int seed, far = 0, ok = 0, half = 0;
    (void)state;
    for (seed = 1; seed <= 200; seed++) {
        scene s;
        flowcal_options opt;
        flowcal_result r;
        scene_bench(&s, (uint64_t)seed, 0.1, 0.25);
        scene_flow(&s, NA, g_flow_a, NULL, NULL);
        flowcal_options_init(&opt);
        opt.cx = (flowcal_real)s.cx;
        opt.cy = (flowcal_real)s.cy;
        if (flowcal_solve(g_flow_a, NA, &opt, g_work_a, sizeof g_work_a, &r, NULL, NULL,
                          NULL) != FLOWCAL_OK) {
            continue;
        }
        ok++;
        far += fabs((double)r.calib.f - s.f) > 10 * (double)r.f_sigma;
        half += fabs((double)r.calib.f - s.f) > 0.5 * s.f;
    }
    print_message("n = %d, 25%% outliers, zooming: %d ok of 200, %d of them over 10 "
                  "f_sigma from the truth, %d over 50%%\n", NA, ok, far, half);
    assert_true(far <= 1);
    assert_true(half <= 10);
    assert_true(ok >= 100);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_pair_from_key),
        cmocka_unit_test(test_exact_models),
        cmocka_unit_test(test_sigma_calibrated),
        cmocka_unit_test(test_sigma_correlated),
        cmocka_unit_test(test_sigma_grows),
        cmocka_unit_test(test_focal_undetermined),
        cmocka_unit_test(test_reduced_models),
        cmocka_unit_test(test_auto_model),
        cmocka_unit_test(test_model_options),
        cmocka_unit_test(test_fusion),
        cmocka_unit_test(test_fusion_restart_and_input),
        cmocka_unit_test(test_many_samples),
        cmocka_unit_test(test_auto_zoom_outliers),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
