#include "ball/tracker_config.h"

#include <filesystem>

#include "core/file_util.h"

namespace ttv::ball {

void ReadBallTrackerOptions(ConfigSection section,
                            const std::string& base_dir,
                            BallTrackerOptions* options) {
  FlightModel& model = options->model;
  section.GetEnum("bounce_model",
                  {{"physical", BounceModel::kPhysical}, {"linear", BounceModel::kLinear}},
                  &model.bounce_model);
  std::string coefficients;
  section.Get("bounce_coefficients", &coefficients);
  if (!coefficients.empty()) {
    const Result<LinearBounceOptions> linear = ReadLinearBounceFile(PathRelativeTo(base_dir, coefficients));
    if (linear.ok()) {
      model.linear = *linear;
    } else {
      section.Fail("bounce_coefficients", linear.status().ToString());
    }
  }
  ConfigSection linear = section.Section("linear");
  linear.Get("kx", &model.linear.kx);
  linear.Get("ky", &model.linear.ky);
  linear.Get("kz", &model.linear.kz);
  linear.Get("bx", &model.linear.bx);
  linear.Get("bz", &model.linear.bz);
  section.Get("table_restitution", &model.table.restitution);
  section.Get("table_friction", &model.table.friction);
  section.Get("drag_kd", &model.aero.drag_kd);
  section.Get("magnus_km", &model.aero.magnus_km);
  section.Get("spin_decay_per_s", &model.aero.spin_decay_per_s);
  section.Get("gravity", &model.aero.gravity);
  section.Get("mass", &model.aero.mass);
  section.Get("process_noise_psd", &options->process_noise_psd);
  section.Get("bounce_velocity_sigma_mps", &options->bounce_velocity_sigma_mps);
  section.Get("gate_chi2", &options->gate_chi2);
  section.Get("confirm_observations", &options->confirm_observations);
  section.Get("max_init_speed_mps", &options->max_init_speed_mps);
  section.Get("max_coast_s", &options->max_coast_s);
  section.Get("min_z_m", &options->min_z_m);
  section.Get("max_abs_x_m", &options->max_abs_x_m);
  section.Get("max_abs_y_m", &options->max_abs_y_m);
  section.Get("estimate_spin", &options->estimate_spin);
  section.Get("spin_prior_sigma_rad_s", &options->spin_prior_sigma_rad_s);
  section.Get("bounce_spin_sigma_rad_s", &options->bounce_spin_sigma_rad_s);
  section.Get("spin_valid_sigma_rad_s", &options->spin_valid_sigma_rad_s);
  section.Get("spin_window", &options->spin_window);
  section.Get("spin_min_observations", &options->spin_min_observations);
  section.Get("spin_iterations", &options->spin_iterations);
  section.Get("timing_sigma_s", &options->timing_sigma_s);
  section.Get("forecast_from_fit", &options->forecast_from_fit);
  section.Get("confident_observations", &options->confident_observations);
  section.Get("forecast_model_sigma_mps2", &options->forecast_model_sigma_mps2);
  ConfigSection clock = section.Section("clock");
  clock.Get("enabled", &options->clock.enabled);
  clock.Get("window", &options->clock.window);
  clock.Get("min_samples", &options->clock.min_samples);
  clock.Get("max_jitter_fraction", &options->clock.max_jitter_fraction);
  clock.Get("max_gap_s", &options->clock.max_gap_s);
  for (const auto& [key, value] : std::initializer_list<std::pair<const char*, bool*>>{
           {"adapt_bounce", &options->adapt_bounce},
           {"adapt_friction", &options->adapt_friction},
           {"adapt_drag", &options->adapt_drag},
           {"adapt_spin_prior", &options->adapt_spin_prior},
           {"adapt_noise", &options->adapt_noise}}) {
    section.Get(key, value);
  }
  section.Get("adapt_after_observations", &options->adapt_after_observations);
  section.Get("adapt_min_side_observations", &options->adapt_min_side_observations);
  section.Get("adapt_drag_min_observations", &options->adapt_drag_min_observations);
  for (const auto& [key, value] : std::initializer_list<std::pair<const char*, double*>>{
           {"adapt_forgetting", &options->adapt_forgetting},
           {"adapt_spin_sigma_min_rad_s", &options->adapt_spin_sigma_min_rad_s},
           {"adapt_prior_samples", &options->adapt_prior_samples},
           {"adapt_window_s", &options->adapt_window_s},
           {"adapt_max_rms_m", &options->adapt_max_rms_m},
           {"adapt_friction_margin", &options->adapt_friction_margin},
           {"adapt_restitution_min", &options->adapt_restitution_min},
           {"adapt_restitution_max", &options->adapt_restitution_max},
           {"adapt_friction_min", &options->adapt_friction_min},
           {"adapt_friction_max", &options->adapt_friction_max},
           {"adapt_drag_scale_min", &options->adapt_drag_scale_min},
           {"adapt_drag_scale_max", &options->adapt_drag_scale_max},
           {"adapt_linear_k_max", &options->adapt_linear_k_max},
           {"adapt_linear_b_max", &options->adapt_linear_b_max}}) {
    section.Get(key, value);
  }
  ConfigSection forecast = section.Section("forecast");
  forecast.Get("path_step_s", &options->forecast.path_step_s);
  forecast.Get("path_horizon_s", &options->forecast.path_horizon_s);
  forecast.Get("hitting_plane_x", &options->forecast.hitting_plane_x);
  forecast.Get("hitting_plane_horizon_s", &options->forecast.hitting_plane_horizon_s);
  forecast.Get("bounce_horizon_s", &options->forecast.bounce_horizon_s);
  const Status forecast_checked = options->forecast.Check();
  forecast.Check(forecast_checked);
  // Field names of the nested structs map back onto this file's keys.
  const Status checked = options->Check();
  if (forecast_checked.ok() && !checked.ok()) {
    std::string field = checked.field();
    for (const auto& [from, to] : std::initializer_list<std::pair<const char*, const char*>>{
             {"table.restitution", "table_restitution"},
             {"table.friction", "table_friction"}}) {
      if (field.rfind(from, 0) == 0) field = to + field.substr(std::string(from).size());
    }
    section.Check(Status::BadField(field, checked.message()));
  }
}

Result<BallTrackerOptions> LoadBallTrackerOptions(const std::string& path) {
  Result<ConfigReader> reader = ConfigReader::FromFile(path);
  if (!reader.ok()) return reader.status();
  BallTrackerOptions options;
  ReadBallTrackerOptions(reader->Root(), std::filesystem::path(path).parent_path().string(),
                         &options);
  TTV_RETURN_IF_ERROR(reader->Finish());
  return options;
}

}  // namespace ttv::ball
