/* SPDX-License-Identifier: BSD-3-Clause */
/* normalize.h - Hartley normalisation of positions and velocities (normalize.c). */
#ifndef FLOWCAL_NORMALIZE_H
#define FLOWCAL_NORMALIZE_H

#include "flowcal_internal.h"

/* m' = s (m - centroid), mdot' = s tau mdot: mean |m'| = sqrt 2 (Hartley) and median
 * |mdot'| = sqrt 2, over the samples marked in use (all when NULL); scratch holds n
 * reals. The affine map is the same for both (mdot is its derivative); tau only
 * changes the unit of time, so that W's columns of the design matrix are as large as
 * C's. */
flowcal_status flowcal_normalize_fit(const flowcal_flow *flow, size_t n,
                                     const uint8_t *use, flowcal_real *scratch,
                                     flowcal_norm *T);
/* One sample in the frame T (inline: every pass does it for every sample). */
static inline void flowcal_normalize_point_inline(const flowcal_norm *T,
                                                  const flowcal_flow *in, flowcal_real m[2],
                                                  flowcal_real md[2])
{
    const flowcal_real k = T->s * T->tau;
    m[0] = T->s * (in->x - T->mx);
    m[1] = T->s * (in->y - T->my);
    md[0] = k * in->u;
    md[1] = k * in->v;
}
/* Optimising for size, one copy in normalize.c (as distance.h's kernels): inlined, the
 * passes over the data carried 40-80 bytes each on the Cortex-M4F at -Os. */
#if defined(__OPTIMIZE_SIZE__)
void flowcal_normalize_point(const flowcal_norm *T, const flowcal_flow *in, flowcal_real m[2],
                             flowcal_real md[2]);
#else
#define flowcal_normalize_point flowcal_normalize_point_inline
#endif
/* H with m_pixel -> m' = H m_pixel, for flowcal_cw_transform(). */
void flowcal_normalize_matrix(const flowcal_norm *T, flowcal_real H[9]);

#endif /* FLOWCAL_NORMALIZE_H */
