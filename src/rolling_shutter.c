/*
 * rolling_shutter.c - the first stage when opt->line_delay != 0: the flow of a rolling
 * shutter turned into the flow the differential epipolar equation (eq. 12) describes.
 *
 * Why a rolling shutter needs it. A rolling shutter reads row y at t + g y (g, the line
 * delay, in the flow's time unit per row), so each sample is seen at the instant its
 * own row was read. The position needs no change for that: with the camera's angular
 * and linear velocity constant over the readout (the model's own assumption), eq. (12)
 * holds at every instant with the same pair (C, W), so a position seen at its row's
 * instant satisfies it as well as one at any other. The velocity does: from frame to
 * frame a point that moves down the image by ydot rows per unit time is read g ydot
 * later each frame, so the measured velocity is the true one times 1 + g ydot_true
 * per unit of frame time, i.e. m = p' (1 + g m_y) and
 *     p' = m / (1 + g m_y),
 * the same factor for both components. This is Zhuang, Cheong and Lee,
 * "Rolling-shutter-aware differential SfM and image rectification" (ICCV 2017): under
 * constant velocity, their rolling-shutter differential epipolar constraint is the
 * global-shutter one on each flow vector scaled by that factor. (Their second model,
 * constant acceleration, needs more unknowns than eq. (12) has; not done.)
 *
 * What it does not do: refer the positions to one instant (x -= g (y - y0) u, as
 * tools/flow's rolling_shutter_correct does with the track's acceleration). Without the
 * acceleration that moves the position and leaves the velocity at the row's instant,
 * a pair from two instants: measured on constant-velocity synthetic flow it biases f
 * (median 1.8% for 0.65% uncorrected), and on the TUM flows the Python correction's
 * gain comes from the acceleration term, which a flow sample does not carry
 * (docs/method.md, §8).
 *
 * Cost: one pass, a division per sample; n flow samples of workspace for the copy.
 */
#include "flowcal_internal.h"

/* 1 + g m_y at or below this: the sample's true vertical speed would be the scan's or
 * more (1/g rows per unit time, 24000 px/s for a 20 ms readout of 480 rows), which no
 * static point shows; such a sample is left as given, for the robust fit to reject,
 * and the correction's gain stays below 2. */
#define FLOWCAL_RS_MIN_FACTOR FLOWCAL_R(0.5)

flowcal_status flowcal_rolling_shutter(const flowcal_flow *in, size_t n,
                                       flowcal_real line_delay, flowcal_flow *out)
{
    size_t i;
    for (i = 0; i < n; i++) {
        flowcal_real k = 1 + line_delay * in[i].v;
        out[i] = in[i];
        if (k > FLOWCAL_RS_MIN_FACTOR) {
            out[i].u = in[i].u / k;
            out[i].v = in[i].v / k;
        }
        if (!FLOWCAL_ISFINITE(out[i].u) || !FLOWCAL_ISFINITE(out[i].v)) {
            return FLOWCAL_ERR_NONFINITE; /* line_delay * v overflowed */
        }
    }
    return FLOWCAL_OK;
}
