#include "pipeline/pipeline_config.h"

#include "ball/tracker_config.h"

namespace ttv {

void ReadPipelineOptions(ConfigSection section, const std::string& base_dir, PipelineOptions* options) {
  section.Get("roi", &options->ball_roi);
  section.Get("threads", &options->threads);
  ConfigSection d = section.Section("detector");
  ball::BallDetectorOptions& o = options->detector;
  d.GetEnum("colour", {{"orange", ball::BallColour::kOrange}, {"white", ball::BallColour::kWhite}}, &o.colour);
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
  if (options->threads < 1) section.Fail("threads", "must be >= 1");
}

}  // namespace ttv
