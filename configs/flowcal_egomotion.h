/* SPDX-License-Identifier: BSD-3-Clause */
/*
 * flowcal_egomotion.h - a flowcal configuration (flowcal_config.h): ego-motion of a
 * calibrated camera at frame rate, FLOWCAL_MODEL_KNOWN_FOCAL with or without a gyro,
 * with the standard deviations of the block jackknife (without the doubt that freeing f
 * and the shutter adds where the jackknife shows model error: its derivative is the
 * self-calibration's, so on hand-held rolling-shutter flow they are too small; docs/
 * method.md, section 9); no self-calibration (the other
 * models are unsupported, flowcal_calibrate() absent), no fusion of focal lengths
 * (flowcal_fusion_*() absent) and no rolling-shutter correction (line_delay != 0 is
 * unsupported, flowcal_rolling_shutter() absent).
 *   cmake -DFLOWCAL_CONFIG_FILE=$PWD/configs/flowcal_egomotion.h ...
 */
#define FLOWCAL_WITH_SELF_CALIBRATION 0
#define FLOWCAL_WITH_FUSION 0
#define FLOWCAL_WITH_ROLLING_SHUTTER 0
