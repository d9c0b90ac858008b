#include "pipeline/pipeline_config.h"

#include "ball/tracker_config.h"
#include "core/file_util.h"

namespace ttv {

void ReadPipelineOptions(ConfigSection section, const std::string& base_dir, PipelineOptions* options) {
  section.Get("roi", &options->ball_roi);
  section.Get("threads", &options->threads);
  ConfigSection d = section.Section("detector");
  ball::BallDetectorOptions& o = options->detector;
  d.GetEnum("method", {{"background", ball::DetectionMethod::kBackground}, {"motion", ball::DetectionMethod::kMotion}},
            &o.method);
  d.GetEnum("colour", {{"orange", ball::BallColour::kOrange}, {"white", ball::BallColour::kWhite}}, &o.colour);
  d.Get("motion_min_contrast", &o.motion_min_contrast);
  d.GetEnum("colour_space", {{"ycbcr", ball::ColourSpace::kYCbCr}, {"hsv", ball::ColourSpace::kHsv}},
            &o.colour_space);
  d.GetEnum("centre_method",
            {{"moments", ball::CentreMethod::kMoments},
             {"seed_lsq", ball::CentreMethod::kSeedLsq},
             {"fit_ellipse", ball::CentreMethod::kFitEllipse},
             {"ams", ball::CentreMethod::kAms},
             {"direct", ball::CentreMethod::kDirect}},
            &o.centre_method);
  d.Get("shadow_correction", &o.shadow_correction);
  d.Get("cr_min", &o.cr_min);
  d.Get("chroma_ratio", &o.chroma_ratio);
  d.Get("min_saturation", &o.min_saturation);
  d.Get("y_min", &o.y_min);
  d.Get("white_chroma_max", &o.white_chroma_max);
  d.Get("hue_min_deg", &o.hue_min_deg);
  d.Get("hue_max_deg", &o.hue_max_deg);
  d.Get("hsv_saturation_min", &o.hsv_saturation_min);
  d.Get("value_min", &o.value_min);
  d.Get("seed_factor", &o.seed_factor);
  d.Get("min_radius_px", &o.min_radius_px);
  d.Get("max_radius_px", &o.max_radius_px);
  d.Get("min_seed_cells", &o.min_seed_cells);
  d.Get("coarse_stride", &o.coarse_stride);
  d.Get("max_candidates", &o.max_candidates);
  d.Get("min_score", &o.min_score);
  d.Get("roi_margin_px", &o.roi_margin_px);
  d.Get("background_rate_shift", &o.background_rate_shift);
  d.Get("background_slices", &o.background_slices);
  d.Get("foreground_diff", &o.foreground_diff);
  d.Check(o.Check());
  ConfigSection f = section.Section("fusion");
  f.Get("pixel_sigma", &options->fusion.pixel_sigma);
  f.Get("max_reprojection_px", &options->fusion.max_reprojection_px);
  f.Get("association_gate_px", &options->fusion.association_gate_px);
  f.Get("prior_gate_px", &options->fusion.prior_gate_px);
  f.Get("max_prior_distance_m", &options->fusion.max_prior_distance_m);
  f.Check(options->fusion.Check());
  ball::ReadBallTrackerOptions(section.Section("tracker"), base_dir, &options->tracker);
  ConfigSection m = section.Section("monocular");
  m.Get("enabled", &options->monocular.enabled);
  m.Get("after_s", &options->monocular.after_s);
  m.Get("before_s", &options->monocular.before_s);
  m.Get("max_rms_px", &options->monocular.max_rms_px);
  m.Check(options->monocular.Check());
  if (options->threads < 1) section.Fail("threads", "must be >= 1");
}

namespace {

void ReadVector3(ConfigSection* section, std::string_view key, Eigen::Vector3d* out) {
  std::vector<double> values;
  section->Get(key, &values);
  if (values.empty()) return;
  if (values.size() != 3) {
    section->Fail(key, "expected [x, y, z]");
    return;
  }
  *out = Eigen::Vector3d(values[0], values[1], values[2]);
}

}  // namespace

void ReadRacketStageOptions(ConfigSection section, RacketStageOptions* options) {
  section.Get("enabled", &options->enabled);
  section.Get("roi", &options->roi);
  ReadVector3(&section, "volume_min", &options->volume_min);
  ReadVector3(&section, "volume_max", &options->volume_max);
  section.Get("min_position_sigma_m", &options->min_position_sigma_m);
  section.Get("min_normal_sigma_rad", &options->min_normal_sigma_rad);
  section.Get("handle_from_m", &options->handle_from_m);
  section.Get("handle_to_m", &options->handle_to_m);
  section.Get("handle_radius_m", &options->handle_radius_m);
  section.Get("blade_clearance_m", &options->blade_clearance_m);
  section.Get("blade_reach_m", &options->blade_reach_m);

  ConfigSection d = section.Section("detector");
  racket::RacketDetectorOptions& o = options->detector;
  d.Get("hue_half_width_deg", &o.hue_half_width_deg);
  d.Get("rubber_hue_deg", &o.rubber_hue_deg);
  std::string colour;
  d.Get("rubber_colour", &colour);
  if (!colour.empty() && !racket::ParseRubberColour(colour, &o.rubber_hue_deg)) {
    d.Fail("rubber_colour", "expected red | pink | blue | green | violet, got \"" + colour + "\"");
  }
  d.Get("learn_colour", &o.learn_colour);
  d.Get("colour_learn_rate", &o.colour_learn_rate);
  d.Get("colour_learn_max_deg", &o.colour_learn_max_deg);
  d.Get("saturation_min", &o.saturation_min);
  d.Get("value_min", &o.value_min);
  d.Get("foreground_diff", &o.foreground_diff);
  d.Get("background_slices", &o.background_slices);
  d.Get("static_learn_frames", &o.static_learn_frames);
  d.Get("coarse_stride", &o.coarse_stride);
  d.Get("morphology_px", &o.morphology_px);
  d.Get("aspect_min", &o.aspect_min);
  d.Get("aspect_max", &o.aspect_max);
  d.Get("extent_min", &o.extent_min);
  d.Get("area_min_fraction", &o.area_min_fraction);
  d.Get("area_max_fraction", &o.area_max_fraction);
  d.Get("bucket_fill", &o.bucket_fill);
  d.Get("fill_hue", &o.fill_hue);
  d.Get("fill_saturation", &o.fill_saturation);
  d.Get("fill_value", &o.fill_value);
  d.GetEnum("fit", {{"ls", racket::EllipseFit::kLs}, {"ams", racket::EllipseFit::kAms},
                    {"direct", racket::EllipseFit::kDirect}}, &o.fit);
  d.Get("roi_margin", &o.roi_margin);
  d.Get("max_edge_points", &o.max_edge_points);
  d.Get("edge_profile_px", &o.edge_profile_px);
  d.Get("dark_side", &o.dark_side);
  d.Get("dark_value_max", &o.dark_value_max);
  d.Check(o.Check());

  ConfigSection p = section.Section("pose");
  racket::RacketPoseOptions& q = options->pose;
  p.Get("rubber_semi_along_m", &q.rubber_semi_along_m);
  p.Get("rubber_semi_across_m", &q.rubber_semi_across_m);
  p.Get("size_min_m", &q.size_min_m);
  p.Get("size_max_m", &q.size_max_m);
  p.Get("ransac_threshold_px", &q.ransac_threshold_px);
  p.Get("min_pairs", &q.min_pairs);
  p.Get("min_edge_points", &q.min_edge_points);
  p.Get("refine", &q.refine);
  p.Get("refine_iterations", &q.refine_iterations);
  p.Get("huber_px", &q.huber_px);
  p.Get("scale_prior_sigma", &q.scale_prior_sigma);
  p.Get("pixel_sigma", &q.pixel_sigma);
  p.Get("max_rms_px", &q.max_rms_px);
  p.Get("max_scale_error", &q.max_scale_error);
  p.Get("aspect_prior_sigma", &q.aspect_prior_sigma);
  p.Get("max_aspect_error", &q.max_aspect_error);
  p.Get("min_coverage", &q.min_coverage);
  p.Get("learn_shape", &q.learn_shape);
  p.Get("shape_min_poses", &q.shape_min_poses);
  p.Get("shape_max_rms_px", &q.shape_max_rms_px);
  p.Get("shape_max_speed_mps", &q.shape_max_speed_mps);
  p.Get("shape_memory", &q.shape_memory);
  p.Get("paper_fallback", &q.paper_fallback);
  p.Get("paper_fallback_min_inliers", &q.paper_fallback_min_inliers);
  p.Get("paper_fallback_max_jump_m", &q.paper_fallback_max_jump_m);
  p.Get("paper_fallback_max_jump_deg", &q.paper_fallback_max_jump_deg);
  p.Get("find_handle", &q.find_handle);
  p.Get("handle_from_m", &q.handle_from_m);
  p.Get("handle_to_m", &q.handle_to_m);
  p.Get("handle_hue_min_deg", &q.handle_hue_min_deg);
  p.Get("handle_hue_max_deg", &q.handle_hue_max_deg);
  p.Get("handle_saturation_min", &q.handle_saturation_min);
  p.Get("handle_margin", &q.handle_margin);
  p.Get("black_confidence", &q.black_confidence);
  p.Check(q.Check());
  // The detector's area bounds use the same rubber.
  o.rubber_semi_along_m = q.rubber_semi_along_m;
  o.rubber_semi_across_m = q.rubber_semi_across_m;

  ConfigSection t = section.Section("tracker");
  racket::RacketTrackerOptions& r = options->tracker;
  t.Get("jerk_psd", &r.jerk_psd);
  t.Get("normal_accel_psd", &r.normal_accel_psd);
  t.Get("gate_chi2", &r.gate_chi2);
  t.Get("max_position_jump_m", &r.max_position_jump_m);
  t.Get("max_normal_jump_deg", &r.max_normal_jump_deg);
  t.Get("max_coast_s", &r.max_coast_s);
  t.Get("initial_velocity_sigma_mps", &r.initial_velocity_sigma_mps);
  t.Get("initial_acceleration_sigma_mps2", &r.initial_acceleration_sigma_mps2);
  t.Get("initial_normal_rate_sigma_per_s", &r.initial_normal_rate_sigma_per_s);
  t.Check(r.Check());
  if (!(options->min_position_sigma_m > 0.0)) section.Fail("min_position_sigma_m", "must be > 0");
  if (!(options->min_normal_sigma_rad > 0.0)) section.Fail("min_normal_sigma_rad", "must be > 0");
  if (!(options->handle_to_m > options->handle_from_m)) section.Fail("handle_to_m", "must be > handle_from_m");
  if (!(options->handle_radius_m >= 0.0)) section.Fail("handle_radius_m", "must be >= 0");
  if (!(options->volume_min.array() < options->volume_max.array()).all()) {
    section.Fail("volume_min", "must be below volume_max on every axis");
  }
}

void ReadStrokeStageOptions(ConfigSection section, const std::string& base_dir, StrokeStageOptions* options) {
  section.Get("enabled", &options->enabled);
  std::string model_path, gate_path;
  section.Get("model_path", &model_path);
  section.Get("gate_path", &gate_path);
  if (!model_path.empty()) options->model_path = PathRelativeTo(base_dir, model_path);
  if (!gate_path.empty()) options->gate_path = PathRelativeTo(base_dir, gate_path);
  stroke::StrokeClassifierOptions& c = options->classifier;
  section.Get("gate_threshold", &c.gate_threshold);
  section.Get("min_interval_s", &c.min_interval_s);
  section.Get("ball_min_vx_mps", &c.ball_min_vx_mps);
  section.Get("ball_contact_distance_m", &c.ball_contact_distance_m);
  section.Get("abstain_below", &c.abstain_below);
  ConfigSection w = section.Section("swing");
  w.Get("speed_span", &c.swing.speed_span);
  w.Get("rest_speed_mps", &c.swing.rest_speed_mps);
  w.Get("min_peak_speed_mps", &c.swing.min_peak_speed_mps);
  w.Get("confirm_drop_fraction", &c.swing.confirm_drop_fraction);
  w.Get("confirm_samples", &c.swing.confirm_samples);
  w.Get("confirm_after_s", &c.swing.confirm_after_s);
  w.Get("fit_above_fraction", &c.swing.fit_above_fraction);
  w.Get("max_fit_half_width_s", &c.swing.max_fit_half_width_s);
  w.Get("knot_range_s", &c.swing.knot_range_s);
  w.Check(c.swing.Check());
  section.Check(options->Check());
}

}  // namespace ttv

namespace ttv {

void CopyLiveOptions(const PipelineOptions& from, PipelineOptions* to) {
  // The ball detector's thresholds.
  const ball::BallDetectorOptions& d = from.detector;
  ball::BallDetectorOptions& t = to->detector;
  t.cr_min = d.cr_min;
  t.chroma_ratio = d.chroma_ratio;
  t.min_saturation = d.min_saturation;
  t.y_min = d.y_min;
  t.white_chroma_max = d.white_chroma_max;
  t.hue_min_deg = d.hue_min_deg;
  t.hue_max_deg = d.hue_max_deg;
  t.hsv_saturation_min = d.hsv_saturation_min;
  t.value_min = d.value_min;
  t.min_radius_px = d.min_radius_px;
  t.max_radius_px = d.max_radius_px;
  t.min_score = d.min_score;
  to->fusion.max_reprojection_px = from.fusion.max_reprojection_px;
  to->tracker.forecast.hitting_plane_x = from.tracker.forecast.hitting_plane_x;
  to->tracker.forecast.path_horizon_s = from.tracker.forecast.path_horizon_s;
  // The racket's.
  to->racket.detector.hue_half_width_deg = from.racket.detector.hue_half_width_deg;
  to->racket.detector.rubber_hue_deg = from.racket.detector.rubber_hue_deg;
  to->racket.detector.learn_colour = from.racket.detector.learn_colour;
  to->racket.detector.saturation_min = from.racket.detector.saturation_min;
  to->racket.detector.value_min = from.racket.detector.value_min;
  to->racket.pose.max_rms_px = from.racket.pose.max_rms_px;
  // The stroke classifier's.
  to->stroke.classifier.gate_threshold = from.stroke.classifier.gate_threshold;
  to->stroke.classifier.min_interval_s = from.stroke.classifier.min_interval_s;
  to->stroke.classifier.ball_contact_distance_m = from.stroke.classifier.ball_contact_distance_m;
}

}  // namespace ttv
