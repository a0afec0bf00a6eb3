/* SPDX-License-Identifier: BSD-3-Clause */
/*
 * test_stream.c - the track window (flowcal_tracks_*) and the streaming calibrator
 * (flowcal_stream_*): exact derivatives of polynomial tracks, the rolling shutter's
 * instants, feature lineage, bad input, and the fused focal length of synthetic
 * rolling-shutter tracks against the truth.
 */
#include "testutil.h"
#include "track_scene.h"

#include <float.h>
#include <stdlib.h>

#if defined(FLOWCAL_REAL_FLOAT)
#define TOL_DERIV 2e-4 /* relative: float sums of 5-15 samples of coordinates ~ 600 px */
#else
#define TOL_DERIV 1e-9
#endif

/* A quadratic track per slot: x = a + b t + c t^2 about t = 0.3 s. */
static void quad(int slot, double t, double p[2], double d[2], double a2[2])
{
    const double a[2] = {100 + 37 * slot, 200 - 11 * slot};
    const double b[2] = {30 - 7 * slot, -20 + 3 * slot}; /* px/s */
    const double c[2] = {5 + slot, -8 + 2 * slot};       /* px/s^2 / 2 */
    const double u = t - 0.3;
    int k;
    for (k = 0; k < 2; k++) {
        p[k] = a[k] + b[k] * u + c[k] * u * u;
        d[k] = b[k] + 2 * c[k] * u;
        a2[k] = 2 * c[k];
    }
}

static const double stamps[] = {0.20, 0.231, 0.268, 0.300, 0.333, 0.362, 0.401, 0.43, 0.47};

static void assert_rel(double est, double truth, double scale, double tol)
{
    double e = fabs(est - truth) / scale;
    if (!(e <= tol)) {
        fail_msg("%.12g against %.12g: %.3e > %.3e", est, truth, e, tol);
    }
}

static void test_exact_quadratic(void **state)
{
    uint32_t windows[] = {3, 5, 7, 9}, wi;
    (void)state;
    for (wi = 0; wi < 4; wi++) {
        const uint32_t K = windows[wi], S = 4;
        unsigned char mem[FLOWCAL_TRACKS_SIZE(4, 9)];
        flowcal_tracks tr;
        flowcal_flow flow[4];
        flowcal_real acc[8], xy[8];
        uint32_t slot[4], j;
        uint8_t st[4];
        flowcal_track_flow out;
        assert_int_equal(flowcal_tracks_init(&tr, S, K, mem, sizeof mem), FLOWCAL_OK);
        for (j = 0; j < K; j++) {
            uint32_t i;
            for (i = 0; i < S; i++) {
                double p[2], d[2], a[2];
                quad((int)i, stamps[j], p, d, a);
                xy[2 * i] = (flowcal_real)p[0];
                xy[2 * i + 1] = (flowcal_real)p[1];
                st[i] = j == 0 ? FLOWCAL_TRACK_NEW : FLOWCAL_TRACK_SEEN;
            }
            out.flow = flow;
            out.accel = acc;
            out.slot = slot;
            assert_int_equal(flowcal_tracks_flow(&tr, NULL, &out), FLOWCAL_ERR_NOT_READY);
            assert_int_equal(flowcal_tracks_push(&tr, (flowcal_real)stamps[j], xy, st), FLOWCAL_OK);
        }
        assert_int_equal(flowcal_tracks_flow(&tr, NULL, &out), FLOWCAL_OK);
        assert_int_equal(out.n, S);
        assert_rel(out.t, stamps[(K - 1) / 2], 1, 1e-6);
        for (j = 0; j < S; j++) {
            double p[2], d[2], a[2];
            quad((int)slot[j], (double)out.t, p, d, a);
            assert_int_equal(slot[j], j);
            assert_rel(flow[j].x, p[0], 600, TOL_DERIV);
            assert_rel(flow[j].y, p[1], 600, TOL_DERIV);
            assert_rel(flow[j].u, d[0], 50, 50 * TOL_DERIV);
            assert_rel(flow[j].v, d[1], 50, 50 * TOL_DERIV);
            assert_rel(acc[2 * j], a[0], 20, 2000 * TOL_DERIV);
            assert_rel(acc[2 * j + 1], a[1], 20, 2000 * TOL_DERIV);
        }
        /* the noise ratio is the fit's: sqrt(inv11 / inv00) / h > 0, and for K = 3
         * (exact interpolation) it is that of the three-point derivative */
        assert_true(out.noise_ratio > 0);
    }
}

/* The rolling shutter: a feature moving as quadratic(t) in global time, seen at the
 * instant its row is read, t_j + g (y - row0). The fit must return the global-shutter
 * position and velocity at the centre frame's stamp exactly. */
static void test_rolling_shutter_instants(void **state)
{
    const uint32_t K = 5, S = 4;
    const double g = 0.030 / 480, row0 = 240;
    unsigned char mem[FLOWCAL_TRACKS_SIZE(4, 5)];
    flowcal_tracks tr;
    flowcal_flow flow[4], plain[4];
    flowcal_real xy[8];
    uint8_t st[4];
    flowcal_track_options opt;
    flowcal_track_flow out = {flow, NULL, NULL, 0, 0, 0}, out0 = {plain, NULL, NULL, 0, 0, 0};
    uint32_t i, j;
    double worst_plain = 0;
    (void)state;
    assert_int_equal(flowcal_tracks_init(&tr, S, K, mem, sizeof mem), FLOWCAL_OK);
    for (j = 0; j < K; j++) {
        for (i = 0; i < S; i++) {
            double p[2], d[2], a[2], t = stamps[j];
            int it;
            for (it = 0; it < 30; it++) {
                quad((int)i, t, p, d, a);
                t = stamps[j] + g * (p[1] - row0);
            }
            quad((int)i, t, p, d, a);
            xy[2 * i] = (flowcal_real)p[0];
            xy[2 * i + 1] = (flowcal_real)p[1];
            st[i] = FLOWCAL_TRACK_SEEN;
        }
        assert_int_equal(flowcal_tracks_push(&tr, (flowcal_real)stamps[j], xy, st), FLOWCAL_OK);
    }
    flowcal_track_options_init(&opt);
    opt.line_delay = (flowcal_real)g;
    opt.row0 = (flowcal_real)row0;
    assert_int_equal(flowcal_tracks_flow(&tr, &opt, &out), FLOWCAL_OK);
    assert_int_equal(flowcal_tracks_flow(&tr, NULL, &out0), FLOWCAL_OK);
    assert_int_equal(out.n, S);
    for (i = 0; i < S; i++) {
        double p[2], d[2], a[2];
        quad((int)i, stamps[2], p, d, a);
        assert_rel(flow[i].x, p[0], 600, TOL_DERIV);
        assert_rel(flow[i].y, p[1], 600, TOL_DERIV);
        assert_rel(flow[i].u, d[0], 50, 50 * TOL_DERIV);
        assert_rel(flow[i].v, d[1], 50, 50 * TOL_DERIV);
        if (fabs(plain[i].x - p[0]) > worst_plain) {
            worst_plain = fabs(plain[i].x - p[0]);
        }
    }
    /* without the line delay the positions are those of their rows' instants: up to
     * g (y - row0) u off, 0.4 px for these rows and speeds (the test can fail) */
    assert_true(worst_plain > 0.05);
}

/* Lineage: a NEW feature in a slot starts its track there; a gap is spanned; a feature
 * seen only on one side of the centre, or in fewer than min_frames, does not count. */
static void test_lineage(void **state)
{
    const uint32_t K = 5, S = 5;
    unsigned char mem[FLOWCAL_TRACKS_SIZE(5, 5)];
    flowcal_tracks tr;
    flowcal_flow flow[5];
    uint32_t slot[5], j;
    flowcal_track_flow out = {flow, NULL, slot, 0, 0, 0};
    flowcal_track_options opt;
    flowcal_real xy[10];
    /* slot 0: seen throughout; 1: NEW at frame 2 (the centre); 2: gap at frame 1;
     * 3: seen only in frames 0-2 (nothing after the centre); 4: NEW at frame 1 */
    (void)state;
    assert_int_equal(flowcal_tracks_init(&tr, S, K, mem, sizeof mem), FLOWCAL_OK);
    for (j = 0; j < K; j++) {
        uint8_t st[5];
        uint32_t i;
        for (i = 0; i < S; i++) {
            double p[2], d[2], a[2];
            quad((int)i, stamps[j], p, d, a);
            xy[2 * i] = (flowcal_real)p[0];
            xy[2 * i + 1] = (flowcal_real)p[1];
        }
        st[0] = FLOWCAL_TRACK_SEEN;
        st[1] = (j == 2) ? FLOWCAL_TRACK_NEW : FLOWCAL_TRACK_SEEN;
        st[2] = (j == 1) ? FLOWCAL_TRACK_NONE : FLOWCAL_TRACK_SEEN;
        st[3] = (j <= 2) ? FLOWCAL_TRACK_SEEN : FLOWCAL_TRACK_NONE;
        st[4] = (j == 1) ? FLOWCAL_TRACK_NEW : FLOWCAL_TRACK_SEEN;
        assert_int_equal(flowcal_tracks_push(&tr, (flowcal_real)stamps[j], xy, st), FLOWCAL_OK);
    }
    flowcal_track_options_init(&opt);
    /* all 5 frames needed: only slot 0 */
    assert_int_equal(flowcal_tracks_flow(&tr, &opt, &out), FLOWCAL_OK);
    assert_int_equal(out.n, 1);
    assert_int_equal(slot[0], 0);
    /* 4 frames: slot 2 (gap) and slot 4 (new at frame 1) too; never 1 (nothing before
     * the centre) nor 3 (nothing after) */
    opt.min_frames = 4;
    assert_int_equal(flowcal_tracks_flow(&tr, &opt, &out), FLOWCAL_OK);
    assert_int_equal(out.n, 3);
    assert_int_equal(slot[0], 0);
    assert_int_equal(slot[1], 2);
    assert_int_equal(slot[2], 4);
    opt.min_frames = 3;
    assert_int_equal(flowcal_tracks_flow(&tr, &opt, &out), FLOWCAL_OK);
    assert_int_equal(out.n, 3);
}

static void test_tracks_bad_input(void **state)
{
    unsigned char mem[FLOWCAL_TRACKS_SIZE(3, 5) + 16];
    flowcal_tracks tr;
    flowcal_real xy[6] = {1, 2, 3, 4, 5, 6};
    uint8_t st[3] = {1, 1, 1};
    flowcal_flow flow[3];
    flowcal_track_flow out = {flow, NULL, NULL, 0, 0, 0};
    flowcal_track_options opt;
    size_t need = flowcal_tracks_size(3, 5);
    flowcal_real nan_ = (flowcal_real)NAN;
    (void)state;
    assert_true(need > 0 && need <= FLOWCAL_TRACKS_SIZE(3, 5));
    assert_int_equal(flowcal_tracks_size(0, 5), 0);
    assert_int_equal(flowcal_tracks_size(3, 2), 0);
    assert_int_equal(flowcal_tracks_size(3, FLOWCAL_TRACKS_MAX_WINDOW + 1), 0);
    assert_int_equal(flowcal_tracks_init(NULL, 3, 5, mem, need), FLOWCAL_ERR_BAD_ARG);
    assert_int_equal(flowcal_tracks_init(&tr, 3, 4, mem, sizeof mem), FLOWCAL_ERR_BAD_ARG);
    assert_int_equal(flowcal_tracks_init(&tr, 3, 5, NULL, need), FLOWCAL_ERR_BAD_ARG);
    assert_int_equal(flowcal_tracks_init(&tr, 3, 5, mem, need - 1), FLOWCAL_ERR_WORKSPACE);
    /* any alignment, nothing written past the size */
    canary_fill(mem, sizeof mem);
    assert_int_equal(flowcal_tracks_init(&tr, 3, 5, mem + 1, need), FLOWCAL_OK);
    assert_true(canary_intact(mem + 1 + need, sizeof mem - 1 - need));
    assert_int_equal(flowcal_tracks_push(&tr, 1, NULL, st), FLOWCAL_ERR_BAD_ARG);
    assert_int_equal(flowcal_tracks_push(&tr, nan_, xy, st), FLOWCAL_ERR_NONFINITE);
    assert_int_equal(flowcal_tracks_push(&tr, 1, xy, st), FLOWCAL_OK);
    assert_int_equal(flowcal_tracks_push(&tr, 1, xy, st), FLOWCAL_ERR_BAD_ARG); /* not after */
    assert_int_equal(flowcal_tracks_push(&tr, (flowcal_real)0.5, xy, st), FLOWCAL_ERR_BAD_ARG);
    st[1] = 3;
    assert_int_equal(flowcal_tracks_push(&tr, 2, xy, st), FLOWCAL_ERR_BAD_ARG);
    st[1] = 1;
    xy[3] = nan_;
    assert_int_equal(flowcal_tracks_push(&tr, 2, xy, st), FLOWCAL_ERR_NONFINITE);
    st[1] = 0; /* a NaN where the slot is not seen is not read */
    assert_int_equal(flowcal_tracks_push(&tr, 2, xy, st), FLOWCAL_OK);
    assert_int_equal(tr.count, 2);
    assert_int_equal(tr.pushed, 2);
    assert_int_equal(flowcal_tracks_flow(&tr, NULL, &out), FLOWCAL_ERR_NOT_READY);
    assert_int_equal(flowcal_tracks_flow(NULL, NULL, &out), FLOWCAL_ERR_BAD_ARG);
    flowcal_track_options_init(&opt);
    opt.min_frames = 6;
    assert_int_equal(flowcal_tracks_flow(&tr, &opt, &out), FLOWCAL_ERR_BAD_ARG);
    opt.min_frames = 0;
    opt.line_delay = nan_;
    assert_int_equal(flowcal_tracks_flow(&tr, &opt, &out), FLOWCAL_ERR_NONFINITE);
    opt.line_delay = 0;
    opt.row0 = nan_;
    assert_int_equal(flowcal_tracks_flow(&tr, &opt, &out), FLOWCAL_ERR_NONFINITE);
    out.flow = NULL;
    assert_int_equal(flowcal_tracks_flow(&tr, &opt, &out), FLOWCAL_ERR_BAD_ARG);
    out.flow = flow;
    if (sizeof(size_t) < 8) { /* the most slots: sizeable with a 64-bit size_t only */
        assert_int_equal(flowcal_tracks_size(0xFFFFFFFFu, FLOWCAL_TRACKS_MAX_WINDOW), 0);
    } else {
        assert_true(flowcal_tracks_size(0xFFFFFFFFu, FLOWCAL_TRACKS_MAX_WINDOW) >
                    (size_t)0xFFFFFFFFu);
    }
    assert_true(canary_intact(mem + 1 + need, sizeof mem - 1 - need));
}

/* Runs a stream over frames 0..frames-1 of s; returns the fused f (0 if none). */
static double run_stream(const track_scene *s, uint32_t frames, flowcal_model model,
                         double line_delay, flowcal_stream_fused *fused)
{
    flowcal_stream_options o;
    flowcal_stream str;
    static flowcal_real xy[2 * TRACK_SCENE_MAX_POINTS];
    static uint8_t st[TRACK_SCENE_MAX_POINTS], prev[TRACK_SCENE_MAX_POINTS];
    size_t need;
    void *mem;
    uint32_t j;
    flowcal_stream_options_init(&o);
    o.solve.cx = (flowcal_real)s->cx;
    o.solve.cy = (flowcal_real)s->cy;
    o.solve.model = model;
    o.track.line_delay = (flowcal_real)line_delay;
    o.track.row0 = (flowcal_real)s->row0;
    need = flowcal_stream_size((uint32_t)s->points, &o);
    assert_true(need > 0);
    mem = malloc(need); /* the test's memory; the library allocates nothing */
    assert_non_null(mem);
    assert_int_equal(flowcal_stream_init(&str, (uint32_t)s->points, &o, mem, need), FLOWCAL_OK);
    memset(prev, 0, sizeof prev);
    for (j = 0; j < frames; j++) {
        flowcal_status rc;
        track_scene_frame(s, j, xy, st, prev);
        rc = flowcal_stream_push(&str, (flowcal_real)track_scene_time(s, j), xy, st, NULL);
        assert_true(rc <= 0); /* a status, never a positive value */
    }
    *fused = str.fused;
    free(mem);
    return (double)str.fused.f;
}

/*
 * The synthetic target: 30 frames at 30 Hz read by a rolling shutter in 30 ms
 * of the 33 ms frame, 0.3 px tracker noise: the fused focal length within 1% with the
 * line delay given, for the default model and the constant focal length, over seeds,
 * and within 3 fused sigmas.
 */
static void test_stream_rolling_shutter_fused(void **state)
{
    static track_scene s;
    const double readout = 0.030;
    uint64_t seed;
    double worst = 0, worst_plain = 0;
    (void)state;
    for (seed = 1; seed <= 12; seed++) {
        int m;
        for (m = 0; m < 2; m++) {
            const flowcal_model model = m ? FLOWCAL_MODEL_FIXED_FOCAL : FLOWCAL_MODEL_AUTO;
            flowcal_stream_fused fu, fu0;
            double f, e, f0;
            track_scene_init(&s, seed, 600, readout, 0.3);
            f = run_stream(&s, 30, model, readout / s.height, &fu);
            e = fabs(f / s.f - 1);
            f0 = run_stream(&s, 30, model, 0, &fu0);
            printf("seed %d %s: fused f %.2f (%+.2f%%, sd %.2f%%, %u frames) without the line "
                   "delay %.2f (%+.2f%%)\n",
                   (int)seed, m ? "fixed" : "auto", f, 100 * (f / s.f - 1),
                   100 * (double)fu.f_sigma / s.f, fu.frames, f0, 100 * (f0 / s.f - 1));
            assert_true(fu.frames >= 10);
            assert_int_equal(fu.status, FLOWCAL_OK);
            assert_below(fabs(f - s.f), 3 * (double)fu.f_sigma);
            if (e > worst) {
                worst = e;
            }
            if (f0 > 0 && fabs(f0 / s.f - 1) > worst_plain) {
                worst_plain = fabs(f0 / s.f - 1);
            }
        }
    }
    printf("worst fused focal error %.3f%%, without the line delay %.3f%%\n", 100 * worst,
           100 * worst_plain);
    assert_below(worst, 0.01);
    /* the shutter matters here: the test would fail without the correction */
    assert_true(worst_plain > 0.01);
}

/* A camera driving straight ahead (the translation along the optical axis, a little
 * yaw): the flow does not fix f, and the stream must not report a fused focal length,
 * however many frames it is given. */
static void test_stream_straight_ahead(void **state)
{
    static track_scene s;
    uint64_t seed;
    int answered = 0;
    (void)state;
    for (seed = 1; seed <= 4; seed++) {
        int m;
        for (m = 0; m < 2; m++) {
            flowcal_stream_fused fu;
            track_scene_init(&s, seed, 600, 0.030, 0.3);
            s.v0[0] = 0.01;
            s.v0[1] = 0.005;
            s.v0[2] = 1.0;
            s.v1[0] = s.v1[1] = s.v1[2] = 0;
            s.omega0[0] = 0.01;
            s.omega0[1] = 0.03;
            s.omega0[2] = 0;
            s.omega1[0] = s.omega1[1] = s.omega1[2] = 0.005;
            run_stream(&s, 60, m ? FLOWCAL_MODEL_FIXED_FOCAL : FLOWCAL_MODEL_AUTO,
                       0.030 / s.height, &fu);
            printf("straight ahead, seed %d %s: %u answers fused, status %s\n", (int)seed,
                   m ? "fixed" : "auto", fu.frames, flowcal_status_str(fu.status));
            answered += fu.status == FLOWCAL_OK;
        }
    }
    assert_int_equal(answered, 0);
}

static void test_stream_bad_input(void **state)
{
    flowcal_stream_options o;
    flowcal_stream str;
    static unsigned char mem[1 << 16];
    flowcal_real xy[2 * 8] = {0};
    uint8_t st[8] = {0};
    (void)state;
    flowcal_stream_options_init(&o);
    assert_true(flowcal_stream_size(8, &o) > 0);
    assert_true(flowcal_stream_size(8, NULL) == flowcal_stream_size(8, &o));
    assert_int_equal(flowcal_stream_size(0, &o), 0);
    o.window = 4;
    assert_int_equal(flowcal_stream_size(8, &o), 0);
    assert_int_equal(flowcal_stream_init(&str, 8, &o, mem, sizeof mem), FLOWCAL_ERR_BAD_ARG);
    o.window = 5;
    o.solve.line_delay = (flowcal_real)1e-4; /* the shutter belongs to the window */
    assert_int_equal(flowcal_stream_init(&str, 8, &o, mem, sizeof mem), FLOWCAL_ERR_BAD_ARG);
    o.solve.line_delay = 0;
    o.stride = 0;
    assert_int_equal(flowcal_stream_init(&str, 8, &o, mem, sizeof mem), FLOWCAL_ERR_BAD_ARG);
    o.stride = 1;
    o.converged = (flowcal_real)NAN;
    assert_int_equal(flowcal_stream_init(&str, 8, &o, mem, sizeof mem), FLOWCAL_ERR_NONFINITE);
    o.converged = 0; /* converged must be > 0 */
    assert_int_equal(flowcal_stream_init(&str, 8, &o, mem, sizeof mem), FLOWCAL_ERR_BAD_ARG);
    o.converged = (flowcal_real)0.02;
    /* each option out of its range, one at a time: the size is 0 and init refuses */
    {
        flowcal_stream_options b;
        int k;
        for (k = 0; k < 6; k++) {
            b = o;
            switch (k) {
            case 0: b.window = 1; break;
            case 1: b.window = FLOWCAL_TRACKS_MAX_WINDOW + 2; break;
            case 2: b.track.min_frames = b.window + 1; break;
            case 3: b.history = 0; break;
            case 4: b.history = 65536; break;
            default: b.converged = -1; break;
            }
            assert_int_equal(flowcal_stream_size(8, &b), 0);
            assert_int_equal(flowcal_stream_init(&str, 8, &b, mem, sizeof mem),
                             FLOWCAL_ERR_BAD_ARG);
        }
    }
    assert_int_equal(flowcal_stream_init(NULL, 8, &o, mem, sizeof mem), FLOWCAL_ERR_BAD_ARG);
    assert_int_equal(flowcal_stream_init(&str, 8, &o, NULL, sizeof mem), FLOWCAL_ERR_BAD_ARG);
    assert_int_equal(flowcal_stream_init(&str, 0, &o, mem, sizeof mem), FLOWCAL_ERR_BAD_ARG);
    /* the most slots: with a 32-bit size_t their arrays cannot be sized (no size, no
     * stream); with a 64-bit one they can, and this memory is too small */
    {
        const size_t big = flowcal_stream_size(0xFFFFFFFFu, &o);
        if (sizeof(size_t) < 8) {
            assert_int_equal(big, 0);
            assert_int_equal(flowcal_stream_init(&str, 0xFFFFFFFFu, &o, mem, sizeof mem),
                             FLOWCAL_ERR_BAD_ARG);
        } else {
            assert_true(big > (size_t)0xFFFFFFFFu);
            assert_int_equal(flowcal_stream_init(&str, 0xFFFFFFFFu, &o, mem, sizeof mem),
                             FLOWCAL_ERR_WORKSPACE);
        }
    }
    /* the defaults (opt NULL) are the options' */
    assert_int_equal(flowcal_stream_init(&str, 8, NULL, mem, sizeof mem), FLOWCAL_OK);
    assert_int_equal(flowcal_stream_init(&str, 8, &o, mem, flowcal_stream_size(8, &o) - 1),
                     FLOWCAL_ERR_WORKSPACE);
    assert_int_equal(flowcal_stream_init(&str, 8, &o, mem + 3, flowcal_stream_size(8, &o)),
                     FLOWCAL_OK);
    assert_int_equal(flowcal_stream_push(NULL, 0, xy, st, NULL), FLOWCAL_ERR_BAD_ARG);
    assert_int_equal(flowcal_stream_push(&str, 0, xy, st, NULL), FLOWCAL_ERR_NOT_READY);
    assert_int_equal(flowcal_stream_push(&str, 0, xy, st, NULL), FLOWCAL_ERR_BAD_ARG);
    {
        /* a full window of nothing seen: too few points, with a result that says so */
        flowcal_result r;
        int j;
        for (j = 1; j < 4; j++) {
            assert_int_equal(flowcal_stream_push(&str, (flowcal_real)j, xy, st, NULL),
                             FLOWCAL_ERR_NOT_READY);
        }
        assert_int_equal(flowcal_stream_push(&str, 4, xy, st, &r), FLOWCAL_ERR_TOO_FEW_POINTS);
        assert_int_equal(r.status, FLOWCAL_ERR_TOO_FEW_POINTS);
        assert_int_equal(str.evaluated, 1);
        assert_int_equal(str.answered, 0);
        assert_true(str.fused.f == 0);
    }
}

/* A tracks struct the caller damaged (a field overwritten, a window never
 * initialised): every call refuses it with bad_arg and writes nothing; missing
 * arguments likewise. And the paths a good window takes that the other tests do not:
 * min_frames under 3 (a quadratic needs three: taken as 3), time stamps so far apart
 * that their difference overflows (nonfinite). */
static void test_tracks_damaged(void **state)
{
    unsigned char mem[FLOWCAL_TRACKS_SIZE(3, 3) + 16];
    flowcal_tracks tr, bad;
    flowcal_real xy[6] = {10, 20, 30, 40, 50, 60};
    uint8_t st[3] = {1, 1, 1};
    flowcal_flow flow[3];
    flowcal_track_flow out = {flow, NULL, NULL, 0, 0, 0};
    flowcal_track_options opt;
    const size_t need = flowcal_tracks_size(3, 3);
    const flowcal_real big =
        (flowcal_real)((sizeof(flowcal_real) == sizeof(float)) ? FLT_MAX : DBL_MAX);
    int k, j;
    (void)state;
    flowcal_track_options_init(NULL); /* no options to set: nothing happens */
    assert_int_equal(flowcal_tracks_init(&tr, 0, 3, mem, sizeof mem), FLOWCAL_ERR_BAD_ARG);
    assert_int_equal(flowcal_tracks_init(&tr, 3, 3, mem, need), FLOWCAL_OK);
    assert_int_equal(flowcal_tracks_push(&tr, 0, xy, NULL), FLOWCAL_ERR_BAD_ARG);
    for (j = 0; j < 3; j++) {
        for (k = 0; k < 6; k++) {
            xy[k] += (flowcal_real)(k + 1);
        }
        assert_int_equal(flowcal_tracks_push(&tr, (flowcal_real)j, xy, st), FLOWCAL_OK);
    }
    for (k = 0; k < 8; k++) {
        bad = tr;
        switch (k) {
        case 0: bad.xy = NULL; break;
        case 1: bad.seen = NULL; break;
        case 2: bad.age = NULL; break;
        case 3: bad.slots = 0; break;
        case 4: bad.window = 1; break;
        case 5: bad.window = FLOWCAL_TRACKS_MAX_WINDOW + 2; break;
        case 6: bad.count = bad.window + 1; break;
        default: bad.head = bad.window; break;
        }
        out.n = 99;
        assert_int_equal(flowcal_tracks_push(&bad, 9, xy, st), FLOWCAL_ERR_BAD_ARG);
        assert_int_equal(flowcal_tracks_flow(&bad, NULL, &out), FLOWCAL_ERR_BAD_ARG);
        assert_int_equal(out.n, 99);
    }
    assert_int_equal(flowcal_tracks_flow(&tr, NULL, NULL), FLOWCAL_ERR_BAD_ARG);
    /* min_frames 2 is taken as 3: the three points of a quadratic in the window of 3 */
    flowcal_track_options_init(&opt);
    opt.min_frames = 2;
    assert_int_equal(flowcal_tracks_flow(&tr, &opt, &out), FLOWCAL_OK);
    assert_int_equal(out.n, 3);
    /* x moved by 1, 2, ... per unit time in slot 0: the velocity is exact */
    assert_true(fabs((double)flow[0].u - 1) < 1e-4);
    /* stamps 1.6 times the largest real apart around the centre: the step overflows */
    assert_int_equal(flowcal_tracks_init(&tr, 3, 3, mem, need), FLOWCAL_OK);
    assert_int_equal(flowcal_tracks_push(&tr, -big, xy, st), FLOWCAL_OK);
    assert_int_equal(flowcal_tracks_push(&tr, big * (flowcal_real)0.6, xy, st), FLOWCAL_OK);
    assert_int_equal(flowcal_tracks_push(&tr, big * (flowcal_real)0.9, xy, st), FLOWCAL_OK);
    assert_int_equal(flowcal_tracks_flow(&tr, NULL, &out), FLOWCAL_ERR_NONFINITE);
}

/*
 * A stream the caller damaged is refused (bad_arg); the options' defaults are set
 * only where there are options. And the stream's bookkeeping on a synthetic camera
 * (track_scene, 0.3 px): with a history of 4 answers the history fills and the oldest
 * answer is dropped, the fused f still within 3 of its sigma; with a stride of 3 a
 * frame in three is solved; with the focal length known no answer is fused (nothing
 * to fuse: f is given), and the answers are still counted.
 */
static void test_stream_bookkeeping(void **state)
{
    flowcal_stream_options o;
    flowcal_stream str, bad;
    static unsigned char mem[1 << 16];
    static flowcal_real xy[2 * TRACK_SCENE_MAX_POINTS];
    static uint8_t st[TRACK_SCENE_MAX_POINTS], prev[TRACK_SCENE_MAX_POINTS];
    track_scene s;
    int k, cfg;
    uint32_t j;
    (void)state;
    flowcal_stream_options_init(NULL); /* nothing to set */
    flowcal_stream_options_init(&o);
    assert_int_equal(flowcal_stream_init(&str, 8, &o, mem, sizeof mem), FLOWCAL_OK);
    for (k = 0; k < 4; k++) {
        bad = str;
        switch (k) {
        case 0: bad.work = NULL; break;
        case 1: bad.frame.flow = NULL; break;
        case 2: bad.answers = NULL; break;
        default: bad.answered_at = NULL; break;
        }
        assert_int_equal(flowcal_stream_push(&bad, 0, xy, st, NULL), FLOWCAL_ERR_BAD_ARG);
        assert_int_equal(bad.tracks.pushed, 0);
    }
    track_scene_init(&s, 3, 300, 0.030, 0.3);
    for (cfg = 0; cfg < 3; cfg++) {
        size_t need;
        void *m;
        flowcal_stream_options_init(&o);
        o.solve.cx = (flowcal_real)s.cx;
        o.solve.cy = (flowcal_real)s.cy;
        o.track.line_delay = (flowcal_real)(s.readout / s.height);
        o.track.row0 = (flowcal_real)s.row0;
        if (cfg == 0) {
            o.history = 4;
        } else if (cfg == 1) {
            o.stride = 3;
        } else {
            o.solve.model = FLOWCAL_MODEL_KNOWN_FOCAL;
            o.solve.focal = (flowcal_real)s.f;
        }
        need = flowcal_stream_size((uint32_t)s.points, &o);
        assert_true(need > 0);
        m = malloc(need); /* the test's memory; the library allocates nothing */
        assert_non_null(m);
        assert_int_equal(flowcal_stream_init(&str, (uint32_t)s.points, &o, m, need),
                         FLOWCAL_OK);
        memset(prev, 0, sizeof prev);
        for (j = 0; j < 40; j++) {
            track_scene_frame(&s, j, xy, st, prev);
            assert_true(flowcal_stream_push(&str, (flowcal_real)track_scene_time(&s, j), xy, st,
                                            NULL) <= 0);
        }
        print_message("bookkeeping %d: %u evaluated, %u answered, %u held, fused %s f %.1f "
                      "sd %.1f (truth %.0f)\n", cfg, str.evaluated, str.answered, str.stored,
                      flowcal_status_str(str.fused.status), (double)str.fused.f,
                      (double)str.fused.f_sigma, s.f);
        if (cfg == 0) {
            assert_int_equal(str.evaluated, 36); /* from the 5th frame on */
            assert_int_equal(str.stored, 4);
            assert_true(str.answered > 4);
            assert_true(str.recent < str.evaluated); /* the history spans its 4 answers */
            assert_int_equal(str.fused.status, FLOWCAL_OK); /* within 3 of its sigma */
            assert_true(fabs((double)str.fused.f - s.f) < 3 * (double)str.fused.f_sigma);
        } else if (cfg == 1) {
            assert_int_equal(str.evaluated, 12); /* frames 5, 8, ..., 38 */
            assert_true(str.answered >= 3);
        } else {
            assert_int_equal(str.evaluated, 36);
            assert_true(str.answered > 0);
            assert_int_equal(str.stored, 0);
            assert_true(str.fused.f == 0);
        }
        free(m);
    }
}

/* flowcal_fusion_add_result(): the model-error part never shrinks below the frames'
 * own, and with no model error it is flowcal_fusion_add() exactly. */
static void test_fusion_model_error(void **state)
{
    flowcal_fusion a, b;
    flowcal_result r;
    int i;
    (void)state;
    memset(&r, 0, sizeof r);
    flowcal_fusion_init(&a, 0);
    flowcal_fusion_init(&b, 0);
    for (i = 0; i < 40; i++) {
        flowcal_real f = (flowcal_real)(500 + 3 * ((i * 7) % 5) - 6);
        r.status = FLOWCAL_OK;
        r.calib.f = f;
        r.f_sigma = 10;
        r.f_sigma_noise = 10;
        assert_int_equal(flowcal_fusion_add_result(&a, &r), flowcal_fusion_add(&b, f, 10));
        assert_true(a.f == b.f && a.f_sigma == b.f_sigma);
    }
    assert_true(a.f_sigma_model == 0);
    flowcal_fusion_init(&a, 0);
    for (i = 0; i < 40; i++) {
        r.calib.f = (flowcal_real)(500 + (i % 3));
        r.f_sigma = 10;
        r.f_sigma_noise = 6; /* model error 8 */
        assert_int_equal(flowcal_fusion_add_result(&a, &r), FLOWCAL_OK);
    }
    assert_true(a.f_sigma >= (flowcal_real)7.99);
    assert_true(fabs((double)a.f_sigma_model - 8) < 1e-3);
    r.status = FLOWCAL_ERR_FOCAL_UNDETERMINED;
    assert_int_equal(flowcal_fusion_add_result(&a, &r), FLOWCAL_ERR_FOCAL_UNDETERMINED);
    assert_int_equal(flowcal_fusion_add_result(&a, NULL), FLOWCAL_ERR_BAD_ARG);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_exact_quadratic),
        cmocka_unit_test(test_rolling_shutter_instants),
        cmocka_unit_test(test_lineage),
        cmocka_unit_test(test_tracks_bad_input),
        cmocka_unit_test(test_stream_bad_input),
        cmocka_unit_test(test_tracks_damaged),
        cmocka_unit_test(test_stream_bookkeeping),
        cmocka_unit_test(test_fusion_model_error),
        cmocka_unit_test(test_stream_rolling_shutter_fused),
        cmocka_unit_test(test_stream_straight_ahead),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
