#include "sim/racket_look.h"

namespace ttv::sim {

const std::vector<RacketLook>& StandardRacketLooks() {
  static const std::vector<RacketLook> looks = [] {
    std::vector<RacketLook> out;
    auto add = [&](const std::string& name, auto change) {
      RacketLook look;
      look.name = name;
      change(&look);
      out.push_back(look);
    };
    add("nominal", [](RacketLook*) {});
    // Blades of 150-165 mm across and along (the rubber's outline with them).
    add("blade_large", [](RacketLook* l) { l->blade_semi_along_m = 0.0825; l->blade_semi_across_m = 0.0800; });
    add("blade_small", [](RacketLook* l) { l->blade_semi_along_m = 0.0760; l->blade_semi_across_m = 0.0720; });
    add("blade_round", [](RacketLook* l) { l->blade_semi_along_m = 0.0790; l->blade_semi_across_m = 0.0790; });
    add("rubber_full", [](RacketLook* l) { l->wood_edge_fraction = 0.0; });
    add("wood_wide", [](RacketLook* l) { l->wood_edge_fraction = 0.09; });
    add("tape_black", [](RacketLook* l) { l->tape_m = 0.006; l->tape_bgr = {34.f, 34.f, 38.f}; });
    add("tape_silver", [](RacketLook* l) { l->tape_m = 0.006; l->tape_bgr = {185.f, 185.f, 190.f}; });
    // The coloured rubbers allowed since 2021 (ITTF), against a black back.
    add("pink", [](RacketLook* l) { l->rubber_bgr = {160.f, 90.f, 225.f}; });
    add("blue", [](RacketLook* l) { l->rubber_bgr = {190.f, 90.f, 30.f}; });
    add("green", [](RacketLook* l) { l->rubber_bgr = {60.f, 160.f, 40.f}; });
    add("violet", [](RacketLook* l) { l->rubber_bgr = {160.f, 40.f, 110.f}; });
    add("handle_dark", [](RacketLook* l) { l->handle_bgr = {35.f, 40.f, 60.f}; });
    add("handle_flared", [](RacketLook* l) { l->handle_end_radius_m = 0.021; });
    add("overexposed", [](RacketLook* l) { l->exposure_gain = 1.5; });
    add("underexposed", [](RacketLook* l) { l->exposure_gain = 0.55; });
    add("warm", [](RacketLook* l) { l->white_balance = {0.8f, 1.0f, 1.2f}; });
    add("cool", [](RacketLook* l) { l->white_balance = {1.2f, 1.0f, 0.8f}; });
    add("defocus", [](RacketLook* l) { l->defocus_sigma_px = 1.5; });
    // Light from the side and low (a window, a hall lit from its walls), a dim corner, and a
    // glossy rubber's highlight.
    add("light_side", [](RacketLook* l) { l->light_direction = {0.0, 1.0, 0.35}; l->light_ambient = 0.35; });
    add("light_dim", [](RacketLook* l) { l->light_ambient = 0.3; l->light_direction = {-0.3, 0.0, 1.0}; });
    add("glossy", [](RacketLook* l) { l->gloss = 140.0; });
    return out;
  }();
  return looks;
}

Result<RacketLook> FindRacketLook(const std::string& name) {
  std::string known;
  for (const RacketLook& look : StandardRacketLooks()) {
    if (look.name == name) return look;
    known += (known.empty() ? "" : " | ") + look.name;
  }
  return Status::BadField("racket_looks", StrCat("unknown racket look \"", name, "\" (", known, ")"));
}

}  // namespace ttv::sim
