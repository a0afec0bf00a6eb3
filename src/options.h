/* SPDX-License-Identifier: BSD-3-Clause */
/* options.h - the checks of flowcal_solve()'s arguments and the result they leave
 * (options.c; the options' defaults, the workspace size and the status names are in
 * flowcal.h). */
#ifndef FLOWCAL_OPTIONS_H
#define FLOWCAL_OPTIONS_H

#include "flowcal_internal.h"

/* flow (not NULL), n, the options (NULL: the defaults, which pass) and the workspace,
 * in that order: FLOWCAL_ERR_BAD_ARG for an option out of its range (flowcal.h) or
 * more than 2^32 - 1 samples, FLOWCAL_ERR_NONFINITE for a NaN or an infinity in the
 * options or the flow, FLOWCAL_ERR_TOO_FEW_POINTS, FLOWCAL_ERR_WORKSPACE;
 * FLOWCAL_OK when all hold. */
flowcal_status flowcal_check_inputs(const flowcal_flow *flow, size_t n,
                                    const flowcal_options *opt_in, const void *work,
                                    size_t work_size);

/* 1 when the count reals at base + at[k] are all finite (FLOWCAL_ISFINITE). */
int flowcal_finite_at(const void *base, const uint8_t *at, int count);

/* 1 when every x, y, u, v of the n samples is finite. */
int flowcal_flow_finite(const flowcal_flow *flow, size_t n);

/* What a failed check leaves in the result: FLOWCAL_ERR_BAD_ARG, n, the model asked
 * for, and zero for every count and standard deviation. */
void flowcal_result_reset(flowcal_result *result, size_t n, flowcal_model model);

#endif /* FLOWCAL_OPTIONS_H */
