// The racket detector's options: names and checks.
#include "racket/detector.h"

namespace ttv::racket {

bool ParseEllipseFit(std::string_view text, EllipseFit* fit) {
  if (text == "ls")
    *fit = EllipseFit::kLs;
  else if (text == "ams")
    *fit = EllipseFit::kAms;
  else if (text == "direct")
    *fit = EllipseFit::kDirect;
  else
    return false;
  return true;
}

std::string_view EllipseFitName(EllipseFit fit) {
  switch (fit) {
    case EllipseFit::kLs:
      return "ls";
    case EllipseFit::kAms:
      return "ams";
    case EllipseFit::kDirect:
      return "direct";
  }
  return "direct";
}

Status RacketDetectorOptions::Check() const {
  TTV_OPTION_GT(hue_half_width_deg, 0.0);
  TTV_OPTION_LE(hue_half_width_deg, 60.0);
  TTV_OPTION_GE(saturation_min, 0);
  TTV_OPTION_LE(saturation_min, 255);
  TTV_OPTION_GE(value_min, 0);
  TTV_OPTION_LE(value_min, 255);
  TTV_OPTION_GE(foreground_diff, 0);
  TTV_OPTION_GE(background_slices, 1);
  TTV_OPTION_GE(static_learn_frames, 1);
  TTV_OPTION_GE(dark_value_max, 0);
  TTV_OPTION_LE(dark_value_max, 255);
  TTV_OPTION_GE(coarse_stride, 1);
  TTV_OPTION_GE(morphology_px, 1);
  TTV_OPTION_GT(aspect_min, 0.0);
  TTV_OPTION_GT(aspect_max, aspect_min);
  TTV_OPTION_GE(extent_min, 0.0);
  TTV_OPTION_LE(extent_min, 1.0);
  TTV_OPTION_GT(area_min_fraction, 0.0);
  TTV_OPTION_GT(area_max_fraction, 0.0);
  TTV_OPTION_GT(near_m, 0.0);
  TTV_OPTION_GT(far_m, near_m);
  TTV_OPTION_GE(fill_hue, 0);
  TTV_OPTION_GE(fill_saturation, 0);
  TTV_OPTION_GE(fill_value, 0);
  TTV_OPTION_GT(roi_margin, 0.0);
  TTV_OPTION_GE(max_edge_points, 6);
  TTV_OPTION_GT(edge_profile_px, 0.0);
  TTV_OPTION_GT(rubber_semi_along_m, 0.0);
  TTV_OPTION_GT(rubber_semi_across_m, 0.0);
  return Status::Ok();
}

}  // namespace ttv::racket
