/* SPDX-License-Identifier: BSD-3-Clause */
/*
 * options.c - flowcal_solve()'s arguments: the options' defaults and the ranges
 * flowcal.h gives them, the workspace it needs, the checks of all of them; and the
 * names of the status codes.
 */
#include <stddef.h>
#include <string.h>

#include "options.h"
#include "calibrate.h"

/* The names in the order of the codes, 0 down to FLOWCAL_ERR_UNSUPPORTED, then the one
 * of any other value: one string, not a table of twenty pointers to them. */
static const char status_names[] =
    "ok\0bad_arg\0workspace_too_small\0too_few_points\0nonfinite\0degenerate_data\0"
    "no_translation\0no_forward_motion\0no_lateral_motion\0degenerate_rotation\0"
    "no_real_focal\0no_convergence\0too_few_inliers\0no_depth\0no_consensus\0"
    "inconsistent\0focal_undetermined\0not_ready\0unsupported\0unknown";
typedef char flowcal_status_names_end[(FLOWCAL_ERR_UNSUPPORTED == -18) ? 1 : -1];

const char *flowcal_status_str(flowcal_status status)
{
    const char *p = status_names;
    int k = ((int)status > 0 || (int)status < -18) ? 19 : -(int)status; /* 19: "unknown" */
    for (; k > 0; k--) {
        while (*p++ != '\0') {
        }
    }
    return p;
}

void flowcal_options_init(flowcal_options *opt)
{
    if (opt == NULL) {
        return;
    }
    opt->cx = 0;
    opt->cy = 0;
    opt->estimator = FLOWCAL_EST_IRLS;
    opt->noise_ratio = 1;
    opt->max_iterations = 30u;
#if defined(FLOWCAL_REAL_FLOAT)
    opt->tolerance = FLOWCAL_R(1e-6);
#else
    opt->tolerance = FLOWCAL_R(1e-12);
#endif
    opt->degeneracy_tol = flowcal_default_tol();
    opt->robust = 1;
    opt->seed = 1u;
    opt->outlier_fraction = FLOWCAL_R(0.2);
    opt->confidence = FLOWCAL_R(0.95);
    opt->adaptive = 1;
    opt->max_samples = 500u;
    opt->inlier_k = FLOWCAL_R(2.5);
    opt->reclassify = 1;
    opt->model = FLOWCAL_MODEL_AUTO;
    opt->focal = 0;
    opt->refine = 1;
    opt->line_delay = 0;
    opt->gyro[0] = 0;
    opt->gyro[1] = 0;
    opt->gyro[2] = 0;
    opt->gyro_sigma = 0;
}

/* Offsets of the options' reals, to check for NaN and infinity. */
#define OPT_AT(m) ((uint8_t)offsetof(flowcal_options, m))
typedef char flowcal_options_offsets_fit[(sizeof(flowcal_options) <= 255u) ? 1 : -1];
static const uint8_t option_reals[14] = {
    OPT_AT(cx), OPT_AT(cy), OPT_AT(noise_ratio), OPT_AT(tolerance), OPT_AT(degeneracy_tol),
    OPT_AT(outlier_fraction), OPT_AT(confidence), OPT_AT(inlier_k), OPT_AT(focal),
    OPT_AT(line_delay), OPT_AT(gyro), (uint8_t)(OPT_AT(gyro) + sizeof(flowcal_real)),
    (uint8_t)(OPT_AT(gyro) + 2u * sizeof(flowcal_real)), OPT_AT(gyro_sigma)};
/* The options' switches, each 0 or 1. */
static const uint8_t option_flags[4] = {OPT_AT(robust), OPT_AT(adaptive), OPT_AT(reclassify),
                                        OPT_AT(refine)};

int flowcal_finite_at(const void *base, const uint8_t *at, int count)
{
    int k;
    for (k = 0; k < count; k++) {
        const flowcal_real *x =
            (const flowcal_real *)(const void *)((const unsigned char *)base + at[k]);
        if (!FLOWCAL_ISFINITE(*x)) {
            return 0;
        }
    }
    return 1;
}

static flowcal_status check_options(const flowcal_options *o)
{
    int k;
    if (!flowcal_finite_at(o, option_reals, 14)) {
        return FLOWCAL_ERR_NONFINITE;
    }
    for (k = 0; k < 4; k++) {
        int v;
        memcpy(&v, (const unsigned char *)o + option_flags[k], sizeof v);
        if (v != 0 && v != 1) {
            return FLOWCAL_ERR_BAD_ARG;
        }
    }
    if ((unsigned)o->estimator > (unsigned)FLOWCAL_EST_IRLS_PAPER ||
        !(o->noise_ratio > 0) || o->max_iterations < 1u || o->max_iterations > 1000u ||
        !(o->tolerance > 0) || !(o->degeneracy_tol > 0 && o->degeneracy_tol < 1) ||
        !(o->outlier_fraction >= 0) ||
        !(o->outlier_fraction <= FLOWCAL_R(0.9)) || !(o->confidence >= FLOWCAL_R(0.5)) ||
        !(o->confidence <= FLOWCAL_R(0.9999)) || o->max_samples < 1u ||
        o->max_samples > 100000u || !(o->inlier_k > 0) ||
        (unsigned)o->model > (unsigned)FLOWCAL_MODEL_AUTO ||
        (o->model != FLOWCAL_MODEL_FREE && o->model != FLOWCAL_MODEL_AUTO && o->refine == 0) ||
        (o->model == FLOWCAL_MODEL_KNOWN_FOCAL && !(o->focal > 0)) ||
        !(o->gyro_sigma >= 0) ||
        (o->gyro_sigma > 0 && o->model != FLOWCAL_MODEL_KNOWN_FOCAL)) {
        return FLOWCAL_ERR_BAD_ARG;
    }
    /* what this build left out (flowcal_config.h) */
    if ((!FLOWCAL_WITH_SELF_CALIBRATION && o->model != FLOWCAL_MODEL_KNOWN_FOCAL) ||
        (!FLOWCAL_WITH_ZOOM && (o->model == FLOWCAL_MODEL_FREE ||
                                (o->model == FLOWCAL_MODEL_AUTO && o->refine == 0))) ||
        (!FLOWCAL_WITH_ROLLING_SHUTTER && o->line_delay != 0)) {
        return FLOWCAL_ERR_UNSUPPORTED;
    }
    return FLOWCAL_OK;
}

int flowcal_flow_finite(const flowcal_flow *flow, size_t n)
{
    size_t i;
    for (i = 0; i < n; i++) {
        if (!FLOWCAL_ISFINITE(flow[i].x) || !FLOWCAL_ISFINITE(flow[i].y) ||
            !FLOWCAL_ISFINITE(flow[i].u) || !FLOWCAL_ISFINITE(flow[i].v)) {
            return 0;
        }
    }
    return 1;
}

size_t flowcal_workspace_size(size_t n, const flowcal_options *opt)
{
    /* n distances, an n-byte mask and the eigen-solver's arrays (in
     * FLOWCAL_WORKSPACE_FIXED); with a rolling shutter, the corrected flow as well */
    size_t per = sizeof(flowcal_real) + 1u;
    if (opt != NULL && opt->line_delay != 0) {
        per += sizeof(flowcal_flow);
    }
    if (n > (SIZE_MAX - FLOWCAL_WORKSPACE_FIXED) / per) {
        return 0;
    }
    return n * per + FLOWCAL_WORKSPACE_FIXED;
}

flowcal_status flowcal_check_inputs(const flowcal_flow *flow, size_t n,
                                    const flowcal_options *opt_in, const void *work,
                                    size_t work_size)
{
    /* the defaults' model is AUTO, which a build without self-calibration left out */
    flowcal_status st = (opt_in != NULL)               ? check_options(opt_in)
                        : FLOWCAL_WITH_SELF_CALIBRATION ? FLOWCAL_OK
                                                        : FLOWCAL_ERR_UNSUPPORTED;
    size_t need;
    if (st == FLOWCAL_OK && n < FLOWCAL_MIN_POINTS) {
        st = FLOWCAL_ERR_TOO_FEW_POINTS;
    }
    if (st == FLOWCAL_OK && n > 0xFFFFFFFFu) {
        st = FLOWCAL_ERR_BAD_ARG; /* sample indices are 32-bit */
    }
    need = flowcal_workspace_size(n, opt_in);
    if (st == FLOWCAL_OK && (work == NULL || need == 0 || work_size < need)) {
        st = FLOWCAL_ERR_WORKSPACE;
    }
    if (st == FLOWCAL_OK && !flowcal_flow_finite(flow, n)) {
        st = FLOWCAL_ERR_NONFINITE;
    }
    return st;
}

void flowcal_result_reset(flowcal_result *result, size_t n, flowcal_model model)
{
    int j;
    result->status = FLOWCAL_ERR_BAD_ARG;
    result->n = n;
    result->n_inliers = 0;
    result->samples = 0;
    result->iterations = 0;
    result->refine_iterations = 0;
    result->sigma = 0;
    result->f_sigma = 0;
    result->fdot_sigma = 0;
    for (j = 0; j < 3; j++) {
        result->omega_sigma[j] = 0;
    }
    result->v_dir_sigma = 0;
    result->f_sigma_noise = 0;
    result->model = model;
}
