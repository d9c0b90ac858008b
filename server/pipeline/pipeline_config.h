// PipelineOptions from the `ball` section of the server config (config/ttvision.yaml):
//
//   ball:
//     roi: true                 # search around the track's prediction first
//     threads: 2
//     detector: {colour: orange | white, colour_space: ycbcr | hsv,
//                centre_method: moments | seed_lsq | fit_ellipse | ams | direct,
//                shadow_correction, cr_min, chroma_ratio, min_saturation, y_min,
//                white_chroma_max, hue_min_deg, hue_max_deg, hsv_saturation_min, value_min,
//                seed_factor, min_radius_px, max_radius_px, min_seed_cells, max_candidates, min_score,
//                coarse_stride, roi_margin_px, background_rate_shift, background_slices,
//                foreground_diff}
//     fusion: {pixel_sigma, max_reprojection_px, association_gate_px, prior_gate_px,
//              max_prior_distance_m}
//     tracker: {...}            # ball/tracker_config.h
#pragma once

#include <string>

#include "core/config_reader.h"
#include "pipeline/pipeline.h"

namespace ttv {

// `base_dir` resolves relative paths (the config file's folder).
void ReadPipelineOptions(ConfigSection section, const std::string& base_dir, PipelineOptions* options);

}  // namespace ttv
