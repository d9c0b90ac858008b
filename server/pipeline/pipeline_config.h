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

// RacketStageOptions from the `racket` section:
//
//   racket:
//     enabled: true
//     roi: true
//     volume_min: [x, y, z]   volume_max: [x, y, z]   min_position_sigma_m   min_normal_sigma_rad
//     handle_from_m   handle_to_m   handle_radius_m    (ball candidates on the handle are dropped)
//     blade_clearance_m   blade_reach_m              (fused balls in the blade are dropped)
//     detector: {hue_half_width_deg, saturation_min, value_min, foreground_diff,
//                background_slices, static_learn_frames, coarse_stride, morphology_px,
//                aspect_min, aspect_max, extent_min, area_min_fraction, area_max_fraction,
//                bucket_fill, fill_hue, fill_saturation, fill_value, fit: ls | ams | direct,
//                roi_margin, max_edge_points, edge_profile_px, dark_side, dark_value_max}
//     pose: {rubber_semi_along_m, rubber_semi_across_m, size_min_m, size_max_m,
//            ransac_threshold_px, min_pairs, min_edge_points, refine, refine_iterations,
//            huber_px, scale_prior_sigma, pixel_sigma, max_rms_px, max_scale_error, min_coverage, find_handle, handle_from_m,
//            handle_to_m, handle_hue_min_deg, handle_hue_max_deg, handle_saturation_min,
//            handle_margin, black_confidence}
//     tracker: {jerk_psd, normal_accel_psd, gate_chi2, max_position_jump_m,
//               max_normal_jump_deg, max_coast_s, initial_velocity_sigma_mps,
//               initial_acceleration_sigma_mps2, initial_normal_rate_sigma_per_s}
void ReadRacketStageOptions(ConfigSection section, RacketStageOptions* options);

// The `stroke` section: {enabled, model_path, gate_path, gate_threshold, min_interval_s,
//   ball_min_vx_mps, ball_contact_distance_m,
//   swing: {speed_span, rest_speed_mps, min_peak_speed_mps, confirm_drop_fraction, confirm_samples,
//           confirm_after_s, fit_above_fraction, max_fit_half_width_s, knot_range_s}}
// model_path and gate_path, when given, are relative to `base_dir` (the config file's folder).
void ReadStrokeStageOptions(ConfigSection section, const std::string& base_dir, StrokeStageOptions* options);

}  // namespace ttv
