// How the simulated racket looks: the variations real rackets have (issue 26), so that the
// racket stage is measured on more than one drawing of a racket. The truth pose stays the
// blade's centre and the normal out of the coloured face whatever the look.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "core/status.h"

namespace ttv::sim {

struct RacketLook {
  std::string name = "nominal";
  double blade_semi_along_m = 0.090;   // the blade's ellipse: handle -> tip
  double blade_semi_across_m = 0.075;
  // Wood showing round the rubber at the rim, as a fraction of the blade's elliptic radius
  // (0: the rubber covers the blade; 0.0228: about 2 mm, the nominal drawing).
  double wood_edge_fraction = 1.0 - 0.977241;
  double tape_m = 0.0;                 // edge tape over the rim (0: none), drawn tape_bgr
  Eigen::Vector3f rubber_bgr{38.f, 34.f, 196.f};  // the coloured face
  Eigen::Vector3f back_bgr{30.f, 28.f, 29.f};     // the other face
  Eigen::Vector3f wood_bgr{62.f, 98.f, 138.f};
  Eigen::Vector3f tape_bgr{40.f, 40.f, 44.f};
  Eigen::Vector3f handle_bgr{78.f, 128.f, 176.f};
  double handle_radius_m = 0.014;      // at the blade
  double handle_end_radius_m = 0.014;  // at its end (larger: a flared handle)
  // Camera and light: a gain on the whole image (exposure), per channel (white balance), and
  // a Gaussian defocus of the whole image (sigma, pixels at 1280 px width).
  double exposure_gain = 1.0;
  // The light on the blade: its direction (zero: the hall's overhead lights), the ambient share
  // (the face turned away from the light gets this much) and a specular highlight's peak (8-bit
  // units; 0: matt rubber).
  Eigen::Vector3d light_direction = Eigen::Vector3d::Zero();
  double light_ambient = 0.55;
  double gloss = 0.0;
  Eigen::Vector3f white_balance{1.f, 1.f, 1.f};
  double defocus_sigma_px = 0.0;
};

// The named variations: nominal, blade_large, blade_small, blade_round, rubber_full (no wood at
// the rim), wood_wide, tape_black, tape_silver, pink, blue, green, violet, handle_dark,
// handle_flared, overexposed, underexposed, warm, cool, defocus, light_side, light_dim, glossy.
const std::vector<RacketLook>& StandardRacketLooks();
// A look by name, or an error naming the known ones.
Result<RacketLook> FindRacketLook(const std::string& name);

}  // namespace ttv::sim
