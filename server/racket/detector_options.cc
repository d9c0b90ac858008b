// The racket detector's options: names and checks.
#include "racket/detector.h"

#include <cmath>
#include <utility>

#include "core/enum_names.h"

namespace ttv::racket {

namespace {
constexpr auto kEllipseFits = MakeEnumNames<EllipseFit>(
    {{EllipseFit::kLs, "ls"}, {EllipseFit::kAms, "ams"}, {EllipseFit::kDirect, "direct"}});
}  // namespace

bool ParseEllipseFit(std::string_view text, EllipseFit* fit) { return kEllipseFits.Parse(text, fit); }

std::string_view EllipseFitName(EllipseFit fit) { return kEllipseFits.Name(fit, "direct"); }

namespace {
constexpr std::pair<std::string_view, double> kColours[kRubberColours] = {
    {"red", 0.0}, {"pink", 330.0}, {"blue", 218.0}, {"green", 130.0}, {"violet", 275.0}};
}  // namespace

bool ParseRubberColour(std::string_view text, double* hue_deg) {
  for (const auto& [name, hue] : kColours) {
    if (text == name) {
      *hue_deg = hue;
      return true;
    }
  }
  return false;
}

std::string_view RubberColourName(int colour) {
  return colour >= 0 && colour < kRubberColours ? kColours[colour].first : "red";
}

double RubberColourHue(int colour) {
  return colour >= 0 && colour < kRubberColours ? kColours[colour].second : 0.0;
}

int NearestRubberColour(double hue_deg) {
  int best = 0;
  double best_d = 1e9;
  for (int c = 0; c < kRubberColours; ++c) {
    const double d = std::abs(std::remainder(hue_deg - kColours[c].second, 360.0));
    if (d < best_d) {
      best_d = d;
      best = c;
    }
  }
  return best;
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
  TTV_OPTION_GE(colour_learn_rate, 0.0);
  TTV_OPTION_LE(colour_learn_rate, 1.0);
  TTV_OPTION_GE(colour_learn_max_deg, 0.0);
  TTV_OPTION_GE(colour_saturation_margin, 0.0);
  TTV_OPTION_GE(colour_saturation_after, 1);
  TTV_OPTION_GE(colour_forget_frames, 0);
  TTV_OPTION_GE(colour_other_after_frames, 0);
  TTV_OPTION_LE(colour_learn_max_deg, 60.0);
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
  TTV_OPTION_GE(min_edge_points, 0);
  TTV_OPTION_GT(edge_profile_px, 0.0);
  TTV_OPTION_GT(rubber_semi_along_m, 0.0);
  TTV_OPTION_GT(rubber_semi_across_m, 0.0);
  return Status::Ok();
}

}  // namespace ttv::racket
