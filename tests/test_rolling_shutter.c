/*
 * test_rolling_shutter.c - opt.line_delay (src/rolling_shutter.c) on flow seen by a
 * rolling shutter, with ground truth.
 *
 * The scene: scene_random's camera (f, omega, v constant; fdot set to 0, because a
 * zoom changes f within the readout and the truth would then depend on the instant)
 * seen by a shutter that reads row y at t = g (y - height/2), g in frames per row. A
 * point is seen at the instant its own row is read (a fixed point, solved by
 * iteration), and the velocity a tracker measures from frame to frame is then the true
 * one times 1 + g m_y: m = pdot / (1 - g pdot_y). The same points, depths and noise
 * draws with g = 0 give the global-shutter twin of each scene, so "as accurate as the
 * global-shutter case" is measured on the same samples.
 */
#include "testutil.h"
#include "flowcal_port.h"
#include "crb.h"

#define N 200
#define SCENES 40
/* Flow of about 16 px/frame and 0.05 px (px/frame) of noise: the rolling shutter's bias
 * is then 3x the noise's spread in f, so "biased without the option" is a clear test. */
#define FLOW_PX 16
#define NOISE 0.05
/* A readout of 0.9 frame over 480 rows (30 ms at 30 Hz: a slow CMOS sensor), in frames
 * per row. */
#define LINE_DELAY (0.9 / 480.0)

static flowcal_flow g_flow[N], g_gs[N], g_copy[N];
static unsigned char g_work[FLOWCAL_WORKSPACE_SIZE_RS(N) + 64];

/* X at time t for Xdot = -omega x X - v (RK4, 32 steps: |omega t| < 0.01 here, so the
 * error is far below rounding). */
static void transport(const scene *s, const double X0[3], double t, double X[3])
{
    const double *w = s->omega, *v = s->v;
    double h = t / 32.0;
    int k, i;
    for (i = 0; i < 3; i++) {
        X[i] = X0[i];
    }
    for (k = 0; k < 32; k++) {
        double K[4][3], Y[3];
        int j;
        for (j = 0; j < 4; j++) {
            double a = (j == 0) ? 0.0 : (j == 3 ? h : 0.5 * h);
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

/* n samples of s seen with line delay g (frames per row; 0: global shutter), noise of
 * sd `noise` px on positions and px/frame on velocities. */
static void rs_flow(const scene *s, double g, double noise, size_t n, flowcal_flow *flow)
{
    uint64_t st = s->seed ^ 0x5A17ED5EEDull;
    size_t i;
    for (i = 0; i < n; i++) {
        double x = s->width * scene_uniform(&st), y = s->height * scene_uniform(&st);
        double Z = s->zmin + (s->zmax - s->zmin) * scene_uniform(&st);
        double X0[3], X[3], Xd[3], t = 0, px = x, py = y, u, vv;
        const double *w = s->omega, *v = s->v;
        int it;
        X0[0] = Z * (x - s->cx) / s->f;
        X0[1] = Z * (y - s->cy) / s->f;
        X0[2] = Z;
        X[0] = X0[0];
        X[1] = X0[1];
        X[2] = X0[2];
        for (it = 0; it < 30 && g != 0; it++) {
            /* the instant row py is read, then where the point is then */
            t = g * (py - 0.5 * s->height);
            transport(s, X0, t, X);
            px = s->f * X[0] / X[2] + s->cx;
            py = s->f * X[1] / X[2] + s->cy;
        }
        Xd[0] = -(w[1] * X[2] - w[2] * X[1]) - v[0];
        Xd[1] = -(w[2] * X[0] - w[0] * X[2]) - v[1];
        Xd[2] = -(w[0] * X[1] - w[1] * X[0]) - v[2];
        u = s->f * (Xd[0] * X[2] - X[0] * Xd[2]) / (X[2] * X[2]);
        vv = s->f * (Xd[1] * X[2] - X[1] * Xd[2]) / (X[2] * X[2]);
        /* measured from frame to frame: the row of a point moving down is read later
         * in each frame, by g per row moved */
        u /= 1 - g * vv;
        vv /= 1 - g * vv;
        flow[i].x = (flowcal_real)(px + noise * scene_normal(&st));
        flow[i].y = (flowcal_real)(py + noise * scene_normal(&st));
        flow[i].u = (flowcal_real)(u + noise * scene_normal(&st));
        flow[i].v = (flowcal_real)(vv + noise * scene_normal(&st));
    }
}

static void make_scene(scene *s, uint64_t seed)
{
    scene_random(s, seed, 400, 1200, FLOW_PX);
    s->fdot = 0;
}

typedef struct errs {
    double f, omega, vdir;
    int ok;
} errs;

static errs solve_err(const flowcal_flow *fl, const scene *s, double line_delay,
                      flowcal_model model)
{
    flowcal_options opt;
    flowcal_result res;
    errs e = {1.0, 1.0, 2.0, 0};
    flowcal_options_init(&opt);
    opt.cx = (flowcal_real)s->cx;
    opt.cy = (flowcal_real)s->cy;
    opt.model = model;
    opt.line_delay = (flowcal_real)line_delay;
    if (flowcal_solve(fl, N, &opt, g_work, sizeof g_work, &res, NULL, NULL, NULL) ==
        FLOWCAL_OK) {
        e.f = rel_err(res.calib.f, s->f);
        e.omega = vec_err(res.calib.omega, s->omega);
        e.vdir = dir_err(res.calib.v_dir, s->v);
        e.ok = 1;
    }
    return e;
}

/* Noise-free flow: the correction is exact for a camera of constant velocity, so f,
 * omega and v_dir come back to the noise-free tolerance of every other test
 * (TOL_EXACT); without it the answer is biased, by at least 1e-3 of f on the worst
 * scene (measured: the median bias is printed). */
static void test_exact(void **state)
{
    double worst = 0, worst_w = 0, worst_v = 0, bias_max = 0;
    uint64_t seed;
    (void)state;
    for (seed = 1; seed <= 20; seed++) {
        scene s;
        errs e, b;
        make_scene(&s, seed);
        rs_flow(&s, LINE_DELAY, 0, N, g_flow);
        e = solve_err(g_flow, &s, LINE_DELAY, FLOWCAL_MODEL_FREE);
        b = solve_err(g_flow, &s, 0, FLOWCAL_MODEL_FREE);
        assert_true(e.ok);
        worst = fmax(worst, e.f);
        worst_w = fmax(worst_w, e.omega);
        worst_v = fmax(worst_v, e.vdir);
        bias_max = fmax(bias_max, b.f);
    }
    printf("exact: with line_delay worst f %.2e, omega %.2e, v_dir %.2e; without: "
           "worst f %.2e\n", worst, worst_w, worst_v, bias_max);
    assert_below(worst, TOL_EXACT);
    assert_below(worst_w, TOL_EXACT);
    assert_below(worst_v, TOL_EXACT);
    assert_true(bias_max > 1e-3);
}

/* NOISE px and px/frame of noise, SCENES well-conditioned scenes: the RMS errors of f,
 * omega and v_dir with the option against those of each scene's global-shutter twin
 * (same points, same noise draws), free and fixed-focal models. With the option: within
 * 5% of the twin (measured 0-2%: the only difference left is the noise, which the
 * factor scales by 1 +- 3%). Without: f's RMS error at least twice the twin's (measured
 * 3.3x free, 3.4x fixed focal). */
static void test_noisy(void **state)
{
    double rs[3] = {0, 0, 0}, gs[3] = {0, 0, 0}, no[3] = {0, 0, 0};
    double rsf[2] = {0, 0}, gsf[2] = {0, 0}, nof[2] = {0, 0};
    uint64_t seed;
    int k;
    (void)state;
    int count = 0, fails[3] = {0, 0, 0};
    seed = 100;
    while (count < SCENES) {
        scene s;
        errs e, g, b;
        double sd[6];
        make_scene(&s, ++seed);
        s.noise_pos = NOISE;
        s.noise_vel = NOISE;
        if (!(crb_key(&s, N, sd) && sd[0] / s.f <= 0.03)) {
            continue; /* well conditioned: the bound on f at most 3% */
        }
        count++;
        rs_flow(&s, LINE_DELAY, NOISE, N, g_flow);
        rs_flow(&s, 0, NOISE, N, g_gs);
        e = solve_err(g_flow, &s, LINE_DELAY, FLOWCAL_MODEL_FREE);
        g = solve_err(g_gs, &s, 0, FLOWCAL_MODEL_FREE);
        b = solve_err(g_flow, &s, 0, FLOWCAL_MODEL_FREE);
        fails[0] += !e.ok;
        fails[1] += !g.ok;
        fails[2] += !b.ok;
        rs[0] += e.f * e.f; rs[1] += e.omega * e.omega; rs[2] += e.vdir * e.vdir;
        gs[0] += g.f * g.f; gs[1] += g.omega * g.omega; gs[2] += g.vdir * g.vdir;
        no[0] += b.f * b.f; no[1] += b.omega * b.omega; no[2] += b.vdir * b.vdir;
        e = solve_err(g_flow, &s, LINE_DELAY, FLOWCAL_MODEL_FIXED_FOCAL);
        g = solve_err(g_gs, &s, 0, FLOWCAL_MODEL_FIXED_FOCAL);
        b = solve_err(g_flow, &s, 0, FLOWCAL_MODEL_FIXED_FOCAL);
        rsf[0] += e.f * e.f; gsf[0] += g.f * g.f; nof[0] += b.f * b.f;
        rsf[1] += e.vdir * e.vdir; gsf[1] += g.vdir * g.vdir; nof[1] += b.vdir * b.vdir;
    }
    for (k = 0; k < 3; k++) {
        rs[k] = sqrt(rs[k] / SCENES);
        gs[k] = sqrt(gs[k] / SCENES);
        no[k] = sqrt(no[k] / SCENES);
    }
    for (k = 0; k < 2; k++) {
        rsf[k] = sqrt(rsf[k] / SCENES);
        gsf[k] = sqrt(gsf[k] / SCENES);
        nof[k] = sqrt(nof[k] / SCENES);
    }
    printf("noisy RMS, free:  f %.4f / %.4f / %.4f  omega %.4f / %.4f / %.4f  v_dir %.4f / "
           "%.4f / %.4f (line_delay / global shutter / none)\n",
           rs[0], gs[0], no[0], rs[1], gs[1], no[1], rs[2], gs[2], no[2]);
    printf("noisy RMS, fixed: f %.4f / %.4f / %.4f  v_dir %.4f / %.4f / %.4f\n", rsf[0],
           gsf[0], nof[0], rsf[1], gsf[1], nof[1]);
    assert_int_equal(fails[0], 0);
    assert_int_equal(fails[1], 0);
    for (k = 0; k < 3; k++) {
        assert_below(rs[k], 1.05 * gs[k]);
    }
    for (k = 0; k < 2; k++) {
        assert_below(rsf[k], 1.05 * gsf[k]);
    }
    assert_true(no[0] > 2 * gs[0]);
    assert_true(nof[0] > 2 * gsf[0]);
}

/* The option's contract: non-finite is FLOWCAL_ERR_NONFINITE (as every option); the
 * workspace grows by n samples only when it is set; the input is not modified and
 * nothing is written past the workspace; a sample the factor cannot correct (1 + g v
 * <= 1/2) is left as given; a correction that overflows is NONFINITE. */
static void test_contract(void **state)
{
    flowcal_options opt;
    flowcal_result res;
    scene s;
    size_t need;
    (void)state;
    make_scene(&s, 3);
    rs_flow(&s, LINE_DELAY, 0, N, g_flow);
    flowcal_options_init(&opt);
    assert_true(opt.line_delay == 0);
    opt.cx = (flowcal_real)s.cx;
    opt.cy = (flowcal_real)s.cy;
    assert_int_equal(flowcal_workspace_size(N, &opt), FLOWCAL_WORKSPACE_SIZE(N));
    opt.line_delay = (flowcal_real)LINE_DELAY;
    need = flowcal_workspace_size(N, &opt);
    assert_int_equal(need, FLOWCAL_WORKSPACE_SIZE_RS(N));
    assert_int_equal(need, FLOWCAL_WORKSPACE_SIZE(N) + N * sizeof(flowcal_flow));
    opt.line_delay = (flowcal_real)-LINE_DELAY;
    assert_int_equal(flowcal_workspace_size(N, &opt), need);
    assert_int_equal(flowcal_workspace_size(SIZE_MAX / 8, &opt), 0);

    /* too small a workspace: the global-shutter size is not enough */
    opt.line_delay = (flowcal_real)LINE_DELAY;
    assert_int_equal(flowcal_solve(g_flow, N, &opt, g_work, FLOWCAL_WORKSPACE_SIZE(N), &res,
                                   NULL, NULL, NULL),
                     FLOWCAL_ERR_WORKSPACE);
    /* exactly the size, at an odd address, canary after it; the input unchanged */
    memcpy(g_copy, g_flow, sizeof g_flow);
    canary_fill(g_work, sizeof g_work);
    assert_int_equal(flowcal_solve(g_flow, N, &opt, g_work + 1, need, &res, NULL, NULL, NULL),
                     FLOWCAL_OK);
    assert_true(canary_intact(g_work + 1 + need, sizeof g_work - 1 - need));
    assert_memory_equal(g_copy, g_flow, sizeof g_flow);
    assert_below(rel_err(res.calib.f, s.f), TOL_EXACT);

    /* non-finite line delay */
    opt.line_delay = (flowcal_real)NAN;
    assert_int_equal(flowcal_solve(g_flow, N, &opt, g_work, sizeof g_work, &res, NULL, NULL,
                                   NULL),
                     FLOWCAL_ERR_NONFINITE);
    assert_int_equal(res.status, FLOWCAL_ERR_NONFINITE);
    opt.line_delay = (flowcal_real)INFINITY;
    assert_int_equal(flowcal_solve(g_flow, N, &opt, g_work, sizeof g_work, &res, NULL, NULL,
                                   NULL),
                     FLOWCAL_ERR_NONFINITE);
    opt.line_delay = (flowcal_real)-INFINITY;
    assert_int_equal(flowcal_solve(g_flow, N, &opt, g_work, sizeof g_work, &res, NULL, NULL,
                                   NULL),
                     FLOWCAL_ERR_NONFINITE);

    /* one sample moving up faster than the scan (1 + g v <= 1/2): left as given, an
     * outlier to LMedS; the answer stands */
    opt.line_delay = (flowcal_real)LINE_DELAY;
    g_flow[5].v = (flowcal_real)(-0.6 / LINE_DELAY);
    assert_int_equal(flowcal_solve(g_flow, N, &opt, g_work, sizeof g_work, &res, NULL, NULL,
                                   NULL),
                     FLOWCAL_OK);
    assert_below(rel_err(res.calib.f, s.f), TOL_EXACT);

    /* a correction that overflows: u near the largest real, divided by 0.6 */
    opt.line_delay = 1;
    g_flow[5].u = FLOWCAL_REAL_MAX * (flowcal_real)0.9;
    g_flow[5].v = (flowcal_real)-0.4;
    assert_int_equal(flowcal_solve(g_flow, N, &opt, g_work, sizeof g_work, &res, NULL, NULL,
                                   NULL),
                     FLOWCAL_ERR_NONFINITE);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_exact),
        cmocka_unit_test(test_noisy),
        cmocka_unit_test(test_contract),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
