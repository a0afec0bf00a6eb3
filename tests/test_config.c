/* SPDX-License-Identifier: BSD-3-Clause */
/*
 * test_config.c - the build's configuration (flowcal_config.h's FLOWCAL_WITH_*), as
 * flowcal.h promises it: every model and option of a feature left out answers
 * FLOWCAL_ERR_UNSUPPORTED and its functions are absent; what it keeps answers, on
 * noise-free flow, to TOL_EXACT. Runs in every configuration check.sh builds
 * (configs/), the default (everything) included.
 */
#include "testutil.h"

#define N 150

static flowcal_flow g_flow[N];
static unsigned char g_work[FLOWCAL_WORKSPACE_SIZE_RS(N)];

static flowcal_status solve_model(const scene *s, flowcal_model model, flowcal_result *res)
{
    flowcal_options opt;
    flowcal_options_init(&opt);
    opt.cx = (flowcal_real)s->cx;
    opt.cy = (flowcal_real)s->cy;
    opt.model = model;
    if (model == FLOWCAL_MODEL_KNOWN_FOCAL) {
        opt.focal = (flowcal_real)s->f;
    }
    return flowcal_solve(g_flow, N, &opt, g_work, sizeof g_work, res, NULL, NULL, NULL);
}

static void exact_scene(scene *s, uint64_t seed, int zoom)
{
    scene_random(s, seed, 400, 1500, 4);
    if (!zoom) {
        s->fdot = 0;
    }
    scene_flow(s, N, g_flow, NULL, NULL);
}

/* Known focal, with and without a gyro, is in every configuration. */
static void test_known_focal(void **state)
{
    scene s;
    flowcal_options opt;
    flowcal_result res;
    int j;
    (void)state;
    exact_scene(&s, 5, 0);
    assert_int_equal(solve_model(&s, FLOWCAL_MODEL_KNOWN_FOCAL, &res), FLOWCAL_OK);
    assert_below(vec_err(res.calib.omega, s.omega), TOL_EXACT);
    assert_below(dir_err(res.calib.v_dir, s.v), TOL_EXACT);
    /* the standard deviations exist, jackknife or not: positive and finite on exact
     * flow only to rounding, so just not the "undetermined" marker */
    for (j = 0; j < 3; j++) {
        assert_true(res.omega_sigma[j] >= 0 && (double)res.omega_sigma[j] < 1e30);
    }
    flowcal_options_init(&opt);
    opt.cx = (flowcal_real)s.cx;
    opt.cy = (flowcal_real)s.cy;
    opt.model = FLOWCAL_MODEL_KNOWN_FOCAL;
    opt.focal = (flowcal_real)s.f;
    for (j = 0; j < 3; j++) {
        opt.gyro[j] = (flowcal_real)s.omega[j];
    }
    opt.gyro_sigma = (flowcal_real)1e-3;
    assert_int_equal(flowcal_solve(g_flow, N, &opt, g_work, sizeof g_work, &res, NULL, NULL,
                                   NULL),
                     FLOWCAL_OK);
    assert_below(dir_err(res.calib.v_dir, s.v), TOL_EXACT);
    assert_string_equal(flowcal_status_str(FLOWCAL_ERR_UNSUPPORTED), "unsupported");
}

/* Self-calibration and the zoom: answered or unsupported, as configured. */
static void test_models(void **state)
{
    scene s;
    flowcal_result res;
    flowcal_status st;
    (void)state;
    exact_scene(&s, 7, 0);
    st = solve_model(&s, FLOWCAL_MODEL_FIXED_FOCAL, &res);
    if (FLOWCAL_WITH_SELF_CALIBRATION) {
        assert_int_equal(st, FLOWCAL_OK);
        assert_below(rel_err(res.calib.f, s.f), TOL_EXACT);
    } else {
        assert_int_equal(st, FLOWCAL_ERR_UNSUPPORTED);
        assert_int_equal(res.status, FLOWCAL_ERR_UNSUPPORTED);
    }
    st = solve_model(&s, FLOWCAL_MODEL_AUTO, &res);
    if (FLOWCAL_WITH_SELF_CALIBRATION) {
        assert_int_equal(st, FLOWCAL_OK);
        assert_below(rel_err(res.calib.f, s.f), TOL_EXACT);
        if (!FLOWCAL_WITH_ZOOM) {
            assert_int_equal(res.model, FLOWCAL_MODEL_FIXED_FOCAL);
        }
    } else {
        assert_int_equal(st, FLOWCAL_ERR_UNSUPPORTED);
    }
    /* the defaults (opt NULL) are AUTO's: where the build left self-calibration out,
     * unsupported at once, before a sample is drawn */
    st = flowcal_solve(g_flow, N, NULL, g_work, sizeof g_work, &res, NULL, NULL, NULL);
    if (FLOWCAL_WITH_SELF_CALIBRATION) {
        assert_true(st != FLOWCAL_ERR_UNSUPPORTED);
    } else {
        assert_int_equal(st, FLOWCAL_ERR_UNSUPPORTED);
        assert_int_equal(res.samples, 0);
    }
    exact_scene(&s, 7, 1);
    st = solve_model(&s, FLOWCAL_MODEL_FREE, &res);
    if (FLOWCAL_WITH_ZOOM) {
        assert_int_equal(st, FLOWCAL_OK);
        assert_below(rel_err(res.calib.f, s.f), TOL_EXACT);
        assert_below(fabs((double)res.calib.fdot - s.fdot) / s.f, TOL_EXACT);
    } else {
        assert_int_equal(st, FLOWCAL_ERR_UNSUPPORTED);
    }
#if FLOWCAL_WITH_SELF_CALIBRATION
    {
        /* the closed form, for callers with their own pair: declared only with it */
        flowcal_calibration c;
        flowcal_real C[9] = {0}, W[9] = {0};
        assert_int_equal(flowcal_calibrate(C, W, 0, 0, 0, &c), FLOWCAL_ERR_NO_TRANSLATION);
    }
#endif
}

/* The rolling shutter and the fusion: present or not. */
static void test_shutter_and_fusion(void **state)
{
    scene s;
    flowcal_options opt;
    flowcal_result res;
    flowcal_status st;
    (void)state;
    exact_scene(&s, 9, 0);
    flowcal_options_init(&opt);
    opt.cx = (flowcal_real)s.cx;
    opt.cy = (flowcal_real)s.cy;
    opt.model = FLOWCAL_MODEL_KNOWN_FOCAL;
    opt.focal = (flowcal_real)s.f;
    opt.line_delay = (flowcal_real)1e-9; /* a shutter too fast to matter on this flow */
    st = flowcal_solve(g_flow, N, &opt, g_work, sizeof g_work, &res, NULL, NULL, NULL);
    assert_int_equal(st, FLOWCAL_WITH_ROLLING_SHUTTER ? FLOWCAL_OK : FLOWCAL_ERR_UNSUPPORTED);
#if FLOWCAL_WITH_ROLLING_SHUTTER
    assert_int_equal(flowcal_rolling_shutter(g_flow, NULL, N, 0, 0, g_flow), FLOWCAL_OK);
#endif
#if FLOWCAL_WITH_FUSION
    {
        flowcal_fusion fu;
        flowcal_fusion_init(&fu, 0);
        assert_int_equal(flowcal_fusion_add(&fu, 500, 10), FLOWCAL_OK);
        assert_true(fu.f == 500);
    }
#endif
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_known_focal),
        cmocka_unit_test(test_models),
        cmocka_unit_test(test_shutter_and_fusion),
    };
    print_message("flowcal configuration: self-calibration %d, zoom %d, uncertainty %d, "
                  "fusion %d, rolling shutter %d\n",
                  FLOWCAL_WITH_SELF_CALIBRATION, FLOWCAL_WITH_ZOOM, FLOWCAL_WITH_UNCERTAINTY,
                  FLOWCAL_WITH_FUSION, FLOWCAL_WITH_ROLLING_SHUTTER);
    return cmocka_run_group_tests(tests, NULL, NULL);
}
