// The reference rigs of the README (and CONTRACTS.md) as simulator presets.
//   corners4:  four cameras at the ceiling corners, ~3 m from the table centre, 1.5 m above the
//              surface; the two at the robot's (+x) end face the player (role racket), the two at
//              the player's end watch the ball (role ball). f 1000-1400 px.
//   parallel2: a parallel-axis pair with a 0.4 m baseline, 3 m behind the robot's end, f 1200 px.
//   broadcast1: one ball camera, an elevated side view as match broadcasts have, 6.2 m off the
//              table's side, f 850 px at 1280x720 (a ball about 5 px across).
// corners4 and parallel2 are defined at 1280x1024, broadcast1 at 1280x720; a smaller image keeps
// the field of view (intrinsics scaled).
#pragma once

#include <string>

#include "core/rig.h"

namespace ttv::sim {

struct RigPresetOptions {
  std::string name = "corners4";  // corners4 | parallel2 | broadcast1
  int image_width = 1280;         // pixels; must keep the preset's aspect (5:4; broadcast1 16:9)
  int image_height = 1024;
  double frame_rate = 150.0;
  double exposure_s = 0.004;

  Status Check() const;
};

// The preset rig with sources "<camera>/%06d.png"; fails on an unknown name.
Result<Rig> MakePresetRig(const RigPresetOptions& options);

}  // namespace ttv::sim
