/* SPDX-License-Identifier: BSD-3-Clause */
/*
 * test_model_error.c - the reported f_sigma on flow with the model errors of real
 * footage (issue 14 part 5), and the generator that makes them (scene_flow_views()).
 *
 * The model-error set is tools/flow/model_error.py's defaults on scene_random()'s
 * scenes: two discrete views one frame apart (dt = 0.5) with 10..40 px/frame of
 * motion, a rolling shutter of 0..0.6 frame per readout, per view a correlated
 * tracker error of 0.5 px RMS over 80 px and 0.2 px of white noise, 5% outliers;
 * n = 200, f 450..1000 px, constant focal length. The control is the same scenes and
 * draws with the model error taken away: dt = 1e-3 frame (the flow is then the
 * instantaneous one), no shutter, no correlated error, the white noise scaled by
 * 1e-3 / 0.5 so that the velocities keep their noise (0.28 px/frame). Both are solved
 * with the defaults (FLOWCAL_MODEL_AUTO, robust) and the true principal point, as
 * realbench solves its synthetic groups, and with FLOWCAL_MODEL_FIXED_FOCAL.
 */
#include "testutil.h"

#include <stdlib.h>

#define N 200
#define SCENES 60       /* seeds 1..SCENES */
#define DT 0.5          /* frames: views one frame apart */
#define DT_CONTROL 1e-3 /* frames: the finite difference is then the derivative */
#define WHITE_PX 0.2    /* px per view and coordinate */
#define CORR_PX 0.5     /* px RMS per view */
#define CORR_LEN 80.0   /* px */
#define OUTLIERS 0.05
/* Noise-free f from views 2e-4 frame apart: the positions' rounding (1e-13 px) over
 * 2e-4 frame is 5e-10 px/frame in the velocities, which the fit of f amplifies: measured
 * 1.3e-9 in double (1.1e-8 with gcc -O2 -ffast-math), 1.8e-5 in float. So TOL_EXACT in
 * float, 1e-7 in double (the finite difference, not the library, sets it). */
#define TOL_FD (TOL_EXACT > 1e-7 ? TOL_EXACT : 1e-7)

static flowcal_flow g_flow[N], g_ref[N];
static uint8_t g_out[N], g_out_ref[N];
static unsigned char g_work[FLOWCAL_WORKSPACE_SIZE_RS(N)];

/* The scene of one seed and its draws of motion and shutter (as model_error.py draws
 * them per scene: flow 10..40 px/frame, readout 0..0.6 frame). */
static void model_scene(uint64_t seed, scene *s, scene_views *m)
{
    uint64_t st = seed * 0x9E3779B97F4A7C15ull + 5u;
    double flow_px = 10 + 30 * scene_uniform(&st);
    m->readout = 0.6 * scene_uniform(&st);
    m->dt = DT;
    m->corr_px = CORR_PX;
    m->corr_len = CORR_LEN;
    scene_random(s, seed, 450, 1000, flow_px);
    s->fdot = 0; /* model_error.py's constant focal length: the truth at t = 0 is then
                  * the truth at every instant of the readout */
    s->noise_pos = WHITE_PX;
    s->outlier_frac = OUTLIERS;
    s->outlier_speed = 2 * flow_px; /* model_error.py: 0.5..1.5 x twice the median */
}

/* The same scene without model error: see the file's comment. */
static void control_views(scene *s, scene_views *m)
{
    s->noise_pos *= DT_CONTROL / m->dt;
    m->dt = DT_CONTROL;
    m->readout = 0;
    m->corr_px = 0;
}

typedef struct coverage {
    int scenes, ok, within1, within3;
    double err[SCENES]; /* |f - f_true| / f_true of the answers */
} coverage;

/* flowcal_solve() on g_flow with the defaults but the model, and the scene's
 * principal point. */
static flowcal_status solve_model(const scene *s, flowcal_model model, flowcal_result *res)
{
    flowcal_options opt;
    flowcal_options_init(&opt);
    opt.model = model;
    opt.cx = (flowcal_real)s->cx;
    opt.cy = (flowcal_real)s->cy;
    return flowcal_solve(g_flow, N, &opt, g_work, sizeof g_work, res, NULL, NULL, NULL);
}

/* One solve; counts an ok answer by |f - f_true| / f_sigma. */
static void solve_count(const scene *s, flowcal_model model, coverage *c)
{
    flowcal_result res;
    c->scenes++;
    if (solve_model(s, model, &res) != FLOWCAL_OK) {
        return;
    }
    {
        double e = fabs((double)res.calib.f - s->f), sd = (double)res.f_sigma;
        c->err[c->ok++] = e / s->f;
        c->within1 += e <= sd;
        c->within3 += e <= 3 * sd;
    }
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

/* Median relative focal error of the answers (1 when there are none). */
static double median_err(coverage *c)
{
    if (c->ok == 0) {
        return 1.0;
    }
    qsort(c->err, (size_t)c->ok, sizeof c->err[0], cmp_double);
    return c->ok % 2 ? c->err[c->ok / 2]
                     : 0.5 * (c->err[c->ok / 2 - 1] + c->err[c->ok / 2]);
}

/* k of `of` as a share (0 of none). */
static double share(int k, int of)
{
    return of > 0 ? (double)k / of : 0.0;
}

static void report(const char *name, coverage *c)
{
    print_message("%s: %d of %d answered, within 1 sigma %.0f%%, within 3 sigma %.0f%%, "
                  "median |f err| %.2f%%\n",
                  name, c->ok, c->scenes, 100 * share(c->within1, c->ok),
                  100 * share(c->within3, c->ok), 100 * median_err(c));
}

/* What test_coverage() asks of either model's f_sigma (see there). */
static void check_coverage(coverage *me, coverage *ctl)
{
    /* with model error: sigma still covers most answers */
    assert_true(share(me->within3, me->ok) >= 0.65);
    assert_true(share(me->within1, me->ok) >= 0.25);
    assert_true(me->ok >= SCENES / 2);
    /* control: calibrated (68% / 99.7% for a Gaussian error), neither too small nor
     * too large, and nearly every scene answered */
    assert_true(share(ctl->within3, ctl->ok) >= 0.85);
    assert_true(share(ctl->within1, ctl->ok) >= 0.5);
    assert_true(share(ctl->within1, ctl->ok) <= 0.9);
    assert_true(ctl->ok >= SCENES * 8 / 10); /* 54 / 55 measured, binomial sd 2.3 */
    /* the generator makes a model error: the answers are worse for it (measured 6x) */
    assert_true(median_err(me) > 3 * median_err(ctl));
}

/* The share of answers whose f_sigma covers the focal error, with and without model
 * error, over seeds 1..60. Measured on the library of 6d2a336 (this test's base),
 * double / float (RelWithDebInfo; gcc and clang -O2 -ffast-math give the same in
 * double and 47-48 answered, 42-43% / 79-81% in float):
 *   model error: 44 / 47 of 60 answered, within 1 sigma 41% / 43%, within 3 sigma
 *                82% / 81%, median |f err| 11.5% / 11.3%
 *   control:     58 / 60 of 60 answered, within 1 sigma 69% / 68%, within 3 sigma
 *                100% / 98%, median |f err| 1.8% / 1.8%
 * and since AUTO's sigma holds its doubt between the models ("AUTO model doubt"):
 * model error 44 / 46 answered, within 3 sigma 89% / 89%; control 57 / 60, 100% /
 * 98% (within 1 sigma 68% / 68%); since AUTO's constant-focal answers average in the
 * zooming model ("AUTO model average"): model error 44 / 44, 91% / 91%; control
 * 54 / 55 answered (the others focal_undetermined: the zooming fit cannot fix f there),
 * 100% / 98%, within 1 sigma 76% / 75%. FLOWCAL_MODEL_FIXED_FOCAL, which nothing
 * checked here before session 11 (at 44255ad, double / float): model error 51 / 51
 * answered, within 1 sigma 45% / 45%, within 3 sigma 88% / 88%; control 60 / 60,
 * 72% / 70%, 100% / 100%. The same bounds hold for it: with its f_sigma x 0.3 the
 * model error's within 3 sigma is 41%, with x 3 the control's within 1 sigma 100%.
 * The bounds sit two to three binomial standard deviations of a share of ~45 answers
 * (6-8 points) below what was measured, and below what ten blocks of 50 seeds gave
 * (1..500, double: model error 76-95% within 3 sigma, 38-69% within 1 sigma, 34-44
 * answered; control 92-100%, 60-80%, 46-50): the test catches a sigma that stops
 * covering the model error (f_sigma x 0.3: 41% within 3 sigma) or stops being
 * calibrated where the noise model holds (f_sigma x 3: the control 100% within 1
 * sigma), not the luck of a seed. The correlated tracker error is most of the model
 * error (alone: 75-88% within 3 sigma, median error 10-12%); the two views alone and
 * the shutter alone keep 94-98%. */
static void test_coverage(void **state)
{
    static coverage me, ctl, mef, ctlf; /* static: 4 x 60 doubles off the stack */
    uint64_t seed;
    (void)state;
    memset(&me, 0, sizeof me);
    memset(&ctl, 0, sizeof ctl);
    memset(&mef, 0, sizeof mef);
    memset(&ctlf, 0, sizeof ctlf);
    for (seed = 1; seed <= SCENES; seed++) {
        scene s;
        scene_views m;
        model_scene(seed, &s, &m);
        scene_flow_views(&s, &m, N, g_flow, NULL);
        solve_count(&s, FLOWCAL_MODEL_AUTO, &me);
        solve_count(&s, FLOWCAL_MODEL_FIXED_FOCAL, &mef);
        control_views(&s, &m);
        scene_flow_views(&s, &m, N, g_flow, NULL);
        solve_count(&s, FLOWCAL_MODEL_AUTO, &ctl);
        solve_count(&s, FLOWCAL_MODEL_FIXED_FOCAL, &ctlf);
    }
    report("model error", &me);
    report("control", &ctl);
    report("model error, fixed focal", &mef);
    report("control, fixed focal", &ctlf);
    check_coverage(&me, &ctl);
    check_coverage(&mef, &ctlf);
}

/* One known-focal solve (the true f): 1 when all three omega components and v's angle
 * lie within k sd of the truth, 0 when not, -1 when not ok. */
static int known_within(const scene *s, double k)
{
    flowcal_options opt;
    flowcal_result res;
    double ang, c;
    int j, in = 1;
    flowcal_options_init(&opt);
    opt.model = FLOWCAL_MODEL_KNOWN_FOCAL;
    opt.focal = (flowcal_real)s->f;
    opt.cx = (flowcal_real)s->cx;
    opt.cy = (flowcal_real)s->cy;
    if (flowcal_solve(g_flow, N, &opt, g_work, sizeof g_work, &res, NULL, NULL, NULL) !=
        FLOWCAL_OK) {
        return -1;
    }
    for (j = 0; j < 3; j++) {
        in = in && fabs((double)res.calib.omega[j] - s->omega[j]) <=
                       k * (double)res.omega_sigma[j];
    }
    c = dir_err(res.calib.v_dir, s->v); /* the chord |v_dir - v/|v||, 2 sin(angle / 2) */
    ang = 2 * asin(c / 2 > 1 ? 1 : c / 2);
    return in && ang <= k * (double)res.v_dir_sigma;
}

/* The known-focal sd of omega and v on the model-error set: the shutter, the two views
 * and the tracker's smooth error are common to large parts of the image, which the
 * jackknife's cells do not see apart; the doubt from freeing what the model holds
 * (focal_doubt.c) adds what the flow's pull on them says, where the jackknife's
 * dispersion shows model error (36 of the 60 scenes with it, 2 of the control).
 * Measured over seeds 1..60 (RelWithDebInfo, double and float alike): with model error
 * 48 of 60 answers within 3 sd (42 with the jackknife alone), the control 54 of 60
 * either way. The bounds sit about two binomial sd (3.1 answers) below, for the boards'
 * and fast-math's builds: 41 and 50. Here the doubt adds 6 of 60; on TUM's hand-held
 * shutter it adds 12 of 15 (omega 2 -> 14 within 3 sd), which tests/real/test_tum.py
 * checks. */
static void test_known_focal_coverage(void **state)
{
    uint64_t seed;
    int me = 0, ctl = 0, me_ok = 0, ctl_ok = 0;
    (void)state;
    for (seed = 1; seed <= SCENES; seed++) {
        scene s;
        scene_views m;
        int r;
        model_scene(seed, &s, &m);
        scene_flow_views(&s, &m, N, g_flow, NULL);
        r = known_within(&s, 3);
        me += r > 0;
        me_ok += r >= 0;
        control_views(&s, &m);
        scene_flow_views(&s, &m, N, g_flow, NULL);
        r = known_within(&s, 3);
        ctl += r > 0;
        ctl_ok += r >= 0;
    }
    print_message("known focal: model error %d of %d ok within 3 sd, control %d of %d\n",
                  me, me_ok, ctl, ctl_ok);
#if FLOWCAL_WITH_UNCERTAINTY && FLOWCAL_WITH_SELF_CALIBRATION
    assert_true(me >= 41);
    assert_true(ctl >= 50);
#endif
}

/* A camera at rest (issue 14: a drone before take-off): the flow is tracker noise, a
 * correlated 0.1 px field and 0.05 px white per view (realbench's rest flows), and a
 * vibration: scene_random()'s rotation scaled to 3%, so the median flow is 0.13-0.28
 * px/frame. No motion moves the camera, so no answer may come back ok with a v_dir.
 * Measured: 4 of these 30 seeds answered ok before flowcal_reconstruct()'s cheirality
 * gate ("Cheirality gate"), 0 with it (4 no_translation then; since "AUTO model
 * average" 2, the others focal_undetermined or no_consensus); float 2 and 0. With a
 * faster vibration the flow is a rotation the model cannot tell from translation over a
 * smooth depth (scaled to 10%: 6 of 30 ok, f within 2.2 sigma, v meaningless), which
 * this test does not cover. */
#if defined(__FAST_MATH__) && defined(FLOWCAL_REAL_FLOAT)
/* clang -O2 -ffast-math, float: 2 of the 30 answer ok as zooms (f 141-200% off at
 * 2.6-4.1 sigma, every depth in front: the zoom and a translation along the axis fit
 * the noise's radial part, which the gate cannot see); gcc's build answers none. */
#define REST_OK_MAX 2
#else
#define REST_OK_MAX 0
#endif
static void test_at_rest(void **state)
{
    uint64_t seed;
    int ok = 0, no_translation = 0;
    (void)state;
    for (seed = 1; seed <= 30; seed++) {
        scene s;
        scene_views m = {DT, 0, 0.1, CORR_LEN};
        flowcal_result res;
        flowcal_status st;
        int j;
        scene_random(&s, seed, 450, 1000, 10);
        for (j = 0; j < 3; j++) {
            s.v[j] = 0;
            s.omega[j] *= 0.03;
        }
        s.fdot = 0;
        s.noise_pos = 0.05;
        scene_flow_views(&s, &m, N, g_flow, NULL);
        st = solve_model(&s, FLOWCAL_MODEL_AUTO, &res);
        ok += st == FLOWCAL_OK;
        no_translation += st == FLOWCAL_ERR_NO_TRANSLATION;
    }
    print_message("at rest: %d of 30 ok, %d no_translation\n", ok, no_translation);
    assert_true(ok <= REST_OK_MAX);
}

/* Unit check of the generator: with the model error made to vanish (dt = 1e-4 frame, no
 * shutter, no noise) the two views' midpoints and finite differences are scene_flow()'s
 * positions and instantaneous velocities, zoom and outliers included, to 1e-6 px and
 * px/frame (the finite difference's own error is dt^2 |p'''| / 6, about 1e-9 here, and
 * rounding 1e-16 x 640 px / 2 dt, 3e-10), plus the rounding to flowcal_real (one unit
 * in the last place of either). */
static void test_vanishing(void **state)
{
    double worst_p = 0, worst_v = 0;
    uint64_t seed;
    (void)state;
    for (seed = 1; seed <= 10; seed++) {
        scene s;
        scene_views m = {1e-4, 0, 0, CORR_LEN};
        size_t i;
        scene_random(&s, seed, 400, 1500, 20); /* fdot = +-1% of f per frame */
        s.outlier_frac = 0.1;
        scene_flow(&s, N, g_ref, NULL, g_out_ref);
        scene_flow_views(&s, &m, N, g_flow, g_out);
        assert_memory_equal(g_out, g_out_ref, sizeof g_out);
        for (i = 0; i < N; i++) {
            const flowcal_flow *a = &g_flow[i], *b = &g_ref[i];
            double tp = 1e-6 + 2 * EPS_REAL * s.width;
            double tv = 1e-6 + 2 * EPS_REAL * fmax(fabs((double)b->u),
                                                   fabs((double)b->v));
            double dp = fmax(fabs((double)a->x - (double)b->x),
                             fabs((double)a->y - (double)b->y));
            double dv = fmax(fabs((double)a->u - (double)b->u),
                             fabs((double)a->v - (double)b->v));
            assert_below(dp, tp);
            assert_below(dv, tv);
            worst_p = fmax(worst_p, dp);
            worst_v = fmax(worst_v, dv);
        }
    }
    print_message("vanishing model error: worst |position - scene_flow| %.2e px, "
                  "|velocity - scene_flow| %.2e px/frame\n", worst_p, worst_v);
}

/* f of a solve with the defaults, the given model and line delay (frames per row);
 * -1 when it fails. */
static double solve_f(const scene *s, flowcal_model model, double line_delay)
{
    flowcal_options opt;
    flowcal_result res;
    flowcal_options_init(&opt);
    opt.cx = (flowcal_real)s->cx;
    opt.cy = (flowcal_real)s->cy;
    opt.model = model;
    opt.line_delay = (flowcal_real)line_delay;
    if (flowcal_solve(g_flow, N, &opt, g_work, sizeof g_work, &res, NULL, NULL, NULL) !=
        FLOWCAL_OK) {
        return -1;
    }
    return (double)res.calib.f;
}

/* Unit check of the generator's rolling shutter: with dt -> 0 and no noise its flow is
 * that of a camera of constant velocity read row by row (0.9 frame per readout, top to
 * bottom), which opt.line_delay = readout / height undoes exactly
 * (src/rolling_shutter.c, test_rolling_shutter's test_exact): f back to TOL_FD with it,
 * and biased by more than 1e-3 of f on the worst scene without it (the shutter is
 * there, in the direction the library expects). */
static void test_shutter_timing(void **state)
{
    double worst = 0, bias = 0;
    uint64_t seed;
    (void)state;
    for (seed = 1; seed <= 10; seed++) {
        scene s;
        scene_views m = {1e-4, 0.9, 0, CORR_LEN};
        double e, b;
        scene_random(&s, seed, 400, 1200, 16);
        s.fdot = 0; /* a zoom within the readout has no single f to recover */
        scene_flow_views(&s, &m, N, g_flow, NULL);
        e = solve_f(&s, FLOWCAL_MODEL_FREE, m.readout / s.height); /* frames/row */
        b = solve_f(&s, FLOWCAL_MODEL_FREE, 0);
        assert_true(e > 0 && b > 0);
        worst = fmax(worst, rel_err(e, s.f));
        bias = fmax(bias, rel_err(b, s.f));
    }
    print_message("shutter timing: worst |f err| / f %.2e with line_delay, "
                  "%.2e without\n", worst, bias);
    assert_below(worst, TOL_FD);
    assert_true(bias > 1e-3);
}

/* Xdot = -omega x X - v integrated by RK4 (steps of 1/400 frame: the error is far
 * below 1e-12 for |omega| <= 0.3 rad/frame), the reference for scene_transport(). */
static void rk4_transport(const scene *s, const double X0[3], double t, double X[3])
{
    const double *w = s->omega, *v = s->v;
    int steps = (int)ceil(fabs(t) * 400), k, j, i;
    double h = t / steps;
    memcpy(X, X0, 3 * sizeof X[0]);
    for (k = 0; k < steps; k++) {
        double K[4][3], Y[3];
        for (j = 0; j < 4; j++) {
            double a = j == 0 ? 0.0 : (j == 3 ? h : 0.5 * h);
            for (i = 0; i < 3; i++) {
                Y[i] = X[i] + (j == 0 ? 0.0 : a * K[j - 1][i]);
            }
            K[j][0] = -(w[1] * Y[2] - w[2] * Y[1]) - v[0];
            K[j][1] = -(w[2] * Y[0] - w[0] * Y[2]) - v[1];
            K[j][2] = -(w[0] * Y[1] - w[1] * Y[0]) - v[2];
        }
        for (i = 0; i < 3; i++) {
            X[i] += h / 6.0 * (K[0][i] + 2 * K[1][i] + 2 * K[2][i] + K[3][i]);
        }
    }
}

/* Unit check of the views' motion at large angles, which the dt -> 0 checks do not
 * reach: scene_transport()'s closed form against RK4 for rotations of up to 0.3 rad
 * per frame over -2..2 frames (34 degrees), to 1e-12 of |X| (measured 3e-15). */
static void test_transport(void **state)
{
    static const double times[] = {-2, -0.5, 0.5, 2};
    double worst = 0;
    uint64_t seed;
    (void)state;
    for (seed = 1; seed <= 5; seed++) {
        scene s;
        double X0[3] = {1.0, -0.5, 4.0}, wn;
        size_t k;
        int i;
        scene_random(&s, seed, 400, 1500, 20);
        wn = sqrt(s.omega[0] * s.omega[0] + s.omega[1] * s.omega[1] +
                  s.omega[2] * s.omega[2]);
        for (i = 0; i < 3; i++) {
            s.omega[i] *= 0.06 * (double)seed / wn; /* 0.06 .. 0.3 rad/frame */
            s.v[i] *= 10;
        }
        for (k = 0; k < sizeof times / sizeof times[0]; k++) {
            double a[3], b[3], d = 0, n = 0;
            scene_transport(&s, X0, times[k], a);
            rk4_transport(&s, X0, times[k], b);
            for (i = 0; i < 3; i++) {
                d += (a[i] - b[i]) * (a[i] - b[i]);
                n += b[i] * b[i];
            }
            worst = fmax(worst, sqrt(d / n));
        }
    }
    print_message("transport: worst |closed form - RK4| / |X| %.2e\n", worst);
    assert_below(worst, 1e-12);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_transport),
        cmocka_unit_test(test_vanishing),
        cmocka_unit_test(test_shutter_timing),
        cmocka_unit_test(test_coverage),
        cmocka_unit_test(test_known_focal_coverage),
        cmocka_unit_test(test_at_rest),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
