// The ball detector's options: names and checks.
#include <array>

#include "ball/detector.h"

namespace ttv::ball {
namespace {

constexpr std::array<std::string_view, 5> kMethodNames = {"moments", "seed_lsq", "fit_ellipse",
                                                          "ams", "direct"};

}  // namespace

bool ParseCentreMethod(std::string_view text, CentreMethod* method) {
  for (size_t i = 0; i < kMethodNames.size(); ++i) {
    if (text == kMethodNames[i]) {
      *method = static_cast<CentreMethod>(i);
      return true;
    }
  }
  return false;
}

std::string_view CentreMethodName(CentreMethod method) {
  return kMethodNames[static_cast<size_t>(method)];
}

Status BallDetectorOptions::Check() const {
  TTV_OPTION_GT(cr_min, 0.0);
  TTV_OPTION_GE(chroma_ratio, 0.0);
  TTV_OPTION_GE(min_saturation, 0.0);
  TTV_OPTION_GE(hsv_saturation_min, 0.0);
  TTV_OPTION_LE(hsv_saturation_min, 1.0);
  TTV_OPTION_GT(y_min, 0.0);
  TTV_OPTION_GT(white_chroma_max, 0.0);
  TTV_OPTION_LT(hue_min_deg, hue_max_deg);
  TTV_OPTION_GT(value_min, 0.0);
  TTV_OPTION_GE(seed_factor, 1.0);
  TTV_OPTION_GT(min_radius_px, 0.0);
  TTV_OPTION_GT(max_radius_px, min_radius_px);
  TTV_OPTION_GE(min_seed_cells, 1);
  TTV_OPTION_GE(coarse_stride, 0);
  TTV_OPTION_LE(coarse_stride, 8);
  if (coarse_stride % 2 != 0) return Status::BadField("coarse_stride", StrCat("must be even (0: auto), got ", coarse_stride));
  TTV_OPTION_GE(max_candidates, 1);
  TTV_OPTION_GE(min_score, 0.0);
  TTV_OPTION_LT(min_score, 1.0);
  TTV_OPTION_GE(roi_margin_px, 0.0);
  TTV_OPTION_GE(background_rate_shift, 0);
  TTV_OPTION_LE(background_rate_shift, 7);
  TTV_OPTION_GE(background_slices, 1);
  TTV_OPTION_GT(foreground_diff, 0.0);
  TTV_OPTION_GT(motion_min_contrast, 0.0);
  TTV_OPTION_LT(motion_min_contrast, 255.0);
  return Status::Ok();
}

}  // namespace ttv::ball
