/* SPDX-License-Identifier: BSD-3-Clause */
/* normal_matrix.h - design rows, the weighted distances' gradients and the streamed
 * 9x9 normal matrix of §7.2 and §7.5 (normal_matrix.c). */
#ifndef FLOWCAL_NORMAL_MATRIX_H
#define FLOWCAL_NORMAL_MATRIX_H

#include "flowcal_internal.h"

/* Row u with u . e = m^T W mdot + m^T C m for m = [m0, m1, 1], mdot = [md0, md1, 0]. */
void flowcal_design_row(const flowcal_real m[2], const flowcal_real md[2],
                        flowcal_real u[9]);

/* Sampson residual and its gradient over the noisy (x, y, kappa u, kappa v): g2 of
 * FLOWCAL_W_SAMPSON is |g|^2. Linear in cw, so it also gives the derivative of both
 * along a derivative of cw. */
void flowcal_residual_grad(const flowcal_cw *cw, flowcal_real kappa,
                           const flowcal_real m[2], const flowcal_real md[2],
                           flowcal_real *r, flowcal_real g[4]);

/* Weight of one sample in the normal matrix: 1 without weight_cw, else 1/g2 from cw,
 * times Tukey's biweight (1 - d^2/c2)^2 of its squared distance d^2 when c2 > 0. */
flowcal_real flowcal_weight(const flowcal_cw *cw, flowcal_weighting wt,
                            flowcal_real kappa2, flowcal_real c2, const flowcal_real m[2],
                            const flowcal_real md[2]);

/* H's upper triangle (n x n, row-major) += w J J^T, as a loop: what the written-out
 * sums of the fits (here, egomotion.c, param.c) become when optimising for size, the
 * same products in the same order (so the same sums) in a ninth of the code (96 bytes
 * against 560 for n = 9 on the Cortex-M4F at -Os). */
#if defined(__OPTIMIZE_SIZE__)
void flowcal_add_outer(flowcal_real *H, const flowcal_real *J, int n, flowcal_real w);
#endif

/* One sample in normalised coordinates and its design row. */
typedef struct flowcal_sample_ws {
    flowcal_real m[2], md[2], row[9];
} flowcal_sample_ws;

/* M = sum over the samples of cx with bit 0 of use[i] set (all when use is NULL) of
 * weight u u^T (flowcal_weight(), in cx's frame, distance and noise ratio), streamed:
 * no n x 9 matrix is stored. M is full 9x9, row-major. The sample and its row are in
 * s (the fits' arrays, in the workspace). Returns the number of samples with a
 * positive weight. */
size_t flowcal_normal_matrix_ws(const flowcal_ctx *cx, const uint8_t *use,
                                const flowcal_cw *weight_cw, flowcal_real c2,
                                flowcal_real M[81], flowcal_sample_ws *s);

#endif /* FLOWCAL_NORMAL_MATRIX_H */
