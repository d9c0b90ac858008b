// BallTrackerOptions from YAML (core/config_reader.h): the keys below, absent ones keep their
// defaults, errors name the file, line, key and reason. The server config can call
// ReadBallTrackerOptions on its own section; `ttvision predict --config FILE` reads a file
// with these keys at the top level.
//
//   bounce_model: physical        # physical | linear
//   bounce_coefficients: FILE     # fit-bounce YAML (linear coefficients); relative to this file
//   linear: {kx, ky, kz, bx, bz}  # or the linear coefficients inline
//   table_restitution, table_friction, drag_kd, magnus_km, spin_decay_per_s, gravity, mass
//   process_noise_psd, bounce_velocity_sigma_mps, gate_chi2, confirm_observations,
//   max_init_speed_mps, max_coast_s, min_z_m, max_abs_x_m, max_abs_y_m,
//   estimate_spin, spin_prior_sigma_rad_s, bounce_spin_sigma_rad_s, spin_valid_sigma_rad_s,
//   spin_window, spin_min_observations, spin_iterations, timing_sigma_s, forecast_from_fit,
//   confident_observations, forecast_model_sigma_mps2,
//   clock: {enabled, window, min_samples, max_jitter_fraction, max_gap_s}
//   adapt_bounce, adapt_friction, adapt_drag, adapt_spin_prior, adapt_spin_sigma_min_rad_s,
//   adapt_noise,
//   adapt_forgetting, adapt_prior_samples,
//   adapt_after_observations, adapt_min_side_observations, adapt_window_s, adapt_max_rms_m,
//   adapt_friction_margin, adapt_drag_min_observations, adapt_restitution_min,
//   adapt_restitution_max, adapt_friction_min, adapt_friction_max, adapt_drag_scale_min,
//   adapt_drag_scale_max, adapt_linear_k_max, adapt_linear_b_max
//   forecast: {path_step_s, path_horizon_s, hitting_plane_x, hitting_plane_horizon_s,
//              bounce_horizon_s}
#pragma once

#include <string>

#include "ball/tracker.h"
#include "core/config_reader.h"

namespace ttv::ball {

// `base_dir` resolves a relative bounce_coefficients path.
void ReadBallTrackerOptions(ConfigSection section,
                            const std::string& base_dir,
                            BallTrackerOptions* options);
Result<BallTrackerOptions> LoadBallTrackerOptions(const std::string& path);

}  // namespace ttv::ball
