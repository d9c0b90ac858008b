#include "ball/tracker.h"

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <cmath>

namespace ttv::ball {
namespace {

constexpr double kNsPerS = 1e9;

Eigen::Matrix3d Symmetric(const Eigen::Matrix3d& m) { return 0.5 * (m + m.transpose()); }

// Adaptation: a sample whose standard deviation is at most this has full weight.
constexpr double kRestitutionSigmaRef = 0.01;
constexpr double kFrictionSigmaRef = 0.02;
constexpr double kDragScaleSigmaRef = 0.03;
constexpr double kLinearSigmaRefMps = 0.03;  // of the outgoing velocity, per axis
// Observations this close to a modelled contact are used by neither side, s.
constexpr double kContactGuardS = 0.002;
// Typical regressors of the linear model's prior information (m/s): |vx|, |vy|, |vz| in.
constexpr double kTypicalVx = 5.0, kTypicalVy = 0.7, kTypicalVz = 3.0;
constexpr double kDragStep = 0.05;  // the drag profile's spacing in scale

double SampleWeight(double sigma, double sigma_ref) {
  if (!(sigma > 0.0) || !std::isfinite(sigma)) return 0.0;
  return std::min(1.0, (sigma_ref / sigma) * (sigma_ref / sigma));
}

// Position, and velocity from the first and last observation under gravity, at `time_s`.
BallState GuessState(const AeroOptions& aero,
                     const std::vector<TimedObservation>& side,
                     double time_s,
                     const Eigen::Vector3d& spin) {
  const TimedObservation& a = side.front();
  const TimedObservation& b = side.back();
  const double span = std::max(b.time_s - a.time_s, 1e-3);
  const Eigen::Vector3d gravity(0.0, 0.0, -aero.gravity);
  BallState state;
  const Eigen::Vector3d mid_velocity = (b.position - a.position) / span;
  const double mid_t = 0.5 * (a.time_s + b.time_s);
  state.velocity = mid_velocity + gravity * (time_s - mid_t);
  const TimedObservation& near = std::abs(a.time_s - time_s) < std::abs(b.time_s - time_s) ? a : b;
  const double d = time_s - near.time_s;
  state.position = near.position + state.velocity * d - 0.5 * gravity * d * d;
  state.spin = spin;
  return state;
}

// Flight without bounces, forwards or backwards.
BallState Fly(const FlightModel& model, const BallState& state, double dt_s) {
  return Propagate(model, state, dt_s, 0).state;
}

}  // namespace

Status BallTrackerOptions::Check() const {
  TTV_RETURN_IF_ERROR(model.Check());
  TTV_RETURN_IF_ERROR(forecast.Check());
  TTV_RETURN_IF_ERROR(clock.Check().WithPrefix("clock"));
  TTV_OPTION_GE(timing_sigma_s, 0.0);
  TTV_OPTION_GE(confident_observations, 0);
  TTV_OPTION_GE(forecast_model_sigma_mps2, 0.0);
  TTV_OPTION_GE(process_noise_psd, 0.0);
  TTV_OPTION_GE(bounce_velocity_sigma_mps, 0.0);
  TTV_OPTION_GT(gate_chi2, 0.0);
  TTV_OPTION_GE(confirm_observations, 2);
  TTV_OPTION_GT(max_init_speed_mps, 0.0);
  TTV_OPTION_GT(max_coast_s, 0.0);
  TTV_OPTION_GT(max_abs_x_m, 0.0);
  TTV_OPTION_GT(max_abs_y_m, 0.0);
  TTV_OPTION_GT(spin_prior_sigma_rad_s, 0.0);
  TTV_OPTION_GE(bounce_spin_sigma_rad_s, 0.0);
  TTV_OPTION_GT(spin_valid_sigma_rad_s, 0.0);
  TTV_OPTION_GE(spin_window, 3);
  TTV_OPTION_GE(spin_min_observations, 3);
  TTV_OPTION_GE(spin_iterations, 1);
  TTV_OPTION_GT(adapt_forgetting, 0.0);
  TTV_OPTION_GT(adapt_spin_sigma_min_rad_s, 0.0);
  TTV_OPTION_LE(adapt_forgetting, 1.0);
  TTV_OPTION_GT(adapt_prior_samples, 0.0);
  TTV_OPTION_GE(adapt_after_observations, 3);
  TTV_OPTION_GE(adapt_min_side_observations, 3);
  TTV_OPTION_GT(adapt_window_s, 0.0);
  TTV_OPTION_GT(adapt_max_rms_m, 0.0);
  TTV_OPTION_GE(adapt_friction_margin, 1.0);
  TTV_OPTION_GE(adapt_drag_min_observations, 6);
  TTV_OPTION_GT(adapt_restitution_min, 0.0);
  TTV_OPTION_GE(adapt_restitution_max, adapt_restitution_min);
  TTV_OPTION_LE(adapt_restitution_max, 1.0);
  TTV_OPTION_GE(adapt_friction_min, 0.0);
  TTV_OPTION_GE(adapt_friction_max, adapt_friction_min);
  TTV_OPTION_GT(adapt_drag_scale_min, 0.0);
  TTV_OPTION_GE(adapt_drag_scale_max, adapt_drag_scale_min);
  TTV_OPTION_GT(adapt_linear_k_max, 0.0);
  TTV_OPTION_GE(adapt_linear_b_max, 0.0);
  return Status::Ok();
}

BallTracker::BallTracker(const BallTrackerOptions& options)
    : options_(options), model_(options.model), clock_(options.clock) {
  const double w0 = options_.adapt_prior_samples;
  const FlightModel& m = options_.model;
  restitution_.Add(m.table.restitution, w0, 1.0);
  spin_variance_.Add(options_.spin_prior_sigma_rad_s * options_.spin_prior_sigma_rad_s, w0, 1.0);
  noise_variance_.Add(1.0, w0, 1.0);
  adaptation_.spin_prior_sigma_rad_s = options_.spin_prior_sigma_rad_s;
  friction_.Add(m.table.friction, w0, 1.0);
  drag_scale_.Add(1.0, w0, 1.0);
  // Prior information of the linear model: w0 samples at typical regressors, for each
  // coefficient separately.
  linear_x_.information.diagonal() << w0 * kTypicalVx * kTypicalVx, w0;
  linear_x_.vector = linear_x_.information * Eigen::Vector2d(m.linear.kx, m.linear.bx);
  linear_y_.information(0, 0) = w0 * kTypicalVy * kTypicalVy;
  linear_y_.vector = linear_y_.information * Eigen::Matrix<double, 1, 1>(m.linear.ky);
  linear_z_.information.diagonal() << w0 * kTypicalVz * kTypicalVz, w0;
  linear_z_.vector = linear_z_.information * Eigen::Vector2d(m.linear.kz, m.linear.bz);
}

void BallTracker::UpdateModel() {
  const BallTrackerOptions& o = options_;
  const auto mean = [](const Estimate& e, double lo, double hi) {
    return std::clamp(e.sum / e.weight, lo, hi);
  };
  model_.table.restitution = mean(restitution_, o.adapt_restitution_min, o.adapt_restitution_max);
  model_.table.friction = mean(friction_, o.adapt_friction_min, o.adapt_friction_max);
  adaptation_.drag_scale = mean(drag_scale_, o.adapt_drag_scale_min, o.adapt_drag_scale_max);
  model_.aero.drag_kd = o.model.aero.drag_kd * adaptation_.drag_scale;
  const Eigen::Vector2d x = linear_x_.information.ldlt().solve(linear_x_.vector);
  const Eigen::Vector2d z = linear_z_.information.ldlt().solve(linear_z_.vector);
  const double ky = linear_y_.vector(0) / linear_y_.information(0, 0);
  const double k_max = o.adapt_linear_k_max, b_max = o.adapt_linear_b_max;
  if (x.allFinite() && z.allFinite() && std::isfinite(ky)) {
    model_.linear.kx = std::clamp(x[0], 0.0, k_max);
    model_.linear.bx = std::clamp(x[1], -b_max, b_max);
    model_.linear.ky = std::clamp(ky, 0.0, k_max);
    model_.linear.kz = std::clamp(z[0], 1e-3, k_max);
    model_.linear.bz = std::clamp(z[1], -b_max, b_max);
  }
}

Result<std::unique_ptr<BallTracker>> BallTracker::Create(const BallTrackerOptions& options) {
  TTV_RETURN_IF_ERROR(options.Check());
  return std::unique_ptr<BallTracker>(new BallTracker(options));
}

void BallTracker::Predict(Filter* filter, int64_t timestamp_ns) const {
  const double dt = static_cast<double>(timestamp_ns - filter->timestamp_ns) / kNsPerS;
  if (dt == 0.0) return;
  BallState start;
  start.position = filter->x.head<3>();
  start.velocity = filter->x.tail<3>();
  start.spin = filter->spin;
  const PropagateResult moved = Propagate(model_, start, dt, 1);
  Matrix6d f = Matrix6d::Identity();
  if (!moved.bounce_dt_s) {
    // Linearised flight: d a / d v = -c (|v| I + v v^T / |v|) + m [w]x, constant over the step.
    const AeroOptions& aero = model_.aero;
    const Eigen::Vector3d v = 0.5 * (start.velocity + moved.state.velocity);
    const double speed = std::max(v.norm(), 1e-9);
    const double c = aero.drag_kd / aero.mass, m = aero.magnus_km / aero.mass;
    const Eigen::Vector3d& w = start.spin;
    Eigen::Matrix3d wx;
    wx << 0, -w.z(), w.y(), w.z(), 0, -w.x(), -w.y(), w.x(), 0;
    const Eigen::Matrix3d j =
        -c * (speed * Eigen::Matrix3d::Identity() + v * v.transpose() / speed) + m * wx;
    const Eigen::Matrix3d i3 = Eigen::Matrix3d::Identity();
    f.topRightCorner<3, 3>() = i3 * dt + j * (0.5 * dt * dt);
    f.bottomRightCorner<3, 3>() = i3 + j * dt + j * j * (0.5 * dt * dt);
  } else {
    // The step's Jacobian with its bounce, by forward differences: includes the contact timing.
    for (int k = 0; k < 6; ++k) {
      BallState perturbed = start;
      constexpr double kStep = 1e-6;
      (k < 3 ? perturbed.position : perturbed.velocity)[k % 3] += kStep;
      const BallState moved_k = Propagate(model_, perturbed, dt, 1).state;
      f.block<3, 1>(0, k) = (moved_k.position - moved.state.position) / kStep;
      f.block<3, 1>(3, k) = (moved_k.velocity - moved.state.velocity) / kStep;
    }
  }
  const double a = std::abs(dt), q = options_.process_noise_psd;
  Matrix6d noise = Matrix6d::Zero();
  const Eigen::Matrix3d i3 = Eigen::Matrix3d::Identity();
  noise.topLeftCorner<3, 3>() = i3 * (q * a * a * a / 3.0);
  noise.topRightCorner<3, 3>() = i3 * (q * a * a / 2.0);
  noise.bottomLeftCorner<3, 3>() = i3 * (q * a * a / 2.0);
  noise.bottomRightCorner<3, 3>() = i3 * (q * a);
  if (moved.bounce_dt_s) {
    const double sigma = options_.bounce_velocity_sigma_mps;
    noise.bottomRightCorner<3, 3>() += i3 * (sigma * sigma);
    filter->bounce_ns =
        filter->timestamp_ns + static_cast<int64_t>(std::llround(*moved.bounce_dt_s * kNsPerS));
  }
  filter->x.head<3>() = moved.state.position;
  filter->x.tail<3>() = moved.state.velocity;
  filter->spin = moved.state.spin;
  filter->p = f * filter->p * f.transpose() + noise;
  filter->p = 0.5 * (filter->p + filter->p.transpose()).eval();
  filter->timestamp_ns = timestamp_ns;
}

Eigen::Matrix3d BallTracker::MeasurementCovariance(const Filter& filter,
                                                   const BallObservation& observation) const {
  // The stamps' jitter about the frame clock moves the ball along its velocity.
  const double jitter = clock_.jitter_s();
  const Eigen::Vector3d v = filter.x.tail<3>();
  const double scale = adaptation_.noise_scale;
  return observation.covariance * (scale * scale) + jitter * jitter * v * v.transpose();
}

double BallTracker::Distance(const Filter& filter, const BallObservation& observation) const {
  const Eigen::Matrix3d s = filter.p.topLeftCorner<3, 3>() + MeasurementCovariance(filter, observation);
  const Eigen::Vector3d y = observation.position_in_table - filter.x.head<3>();
  const Eigen::LDLT<Eigen::Matrix3d> ldlt(s);
  return y.dot(ldlt.solve(y));
}

void BallTracker::Correct(Filter* filter, const BallObservation& observation) const {
  const Eigen::Matrix3d r = MeasurementCovariance(*filter, observation);
  const Eigen::Matrix3d s = filter->p.topLeftCorner<3, 3>() + r;
  const Eigen::Matrix<double, 6, 3> ph = filter->p.leftCols<3>();
  const Eigen::Matrix<double, 6, 3> k =
      Eigen::LDLT<Eigen::Matrix3d>(s).solve(ph.transpose()).transpose();
  filter->x += k * (observation.position_in_table - filter->x.head<3>());
  // Joseph form.
  Matrix6d i_kh = Matrix6d::Identity();
  i_kh.leftCols<3>() -= k;
  filter->p = i_kh * filter->p * i_kh.transpose() + k * r * k.transpose();
  filter->p = 0.5 * (filter->p + filter->p.transpose()).eval();
}

bool BallTracker::FeedCandidate(const BallObservation& observation, const ClockStamp& stamp) {
  Candidate& c = candidate_;
  const int64_t max_gap_ns = static_cast<int64_t>(options_.max_coast_s * kNsPerS);
  if (!c.observations.empty() &&
      observation.timestamp_ns - c.observations.back().timestamp_ns > max_gap_ns) {
    c = Candidate{};
  }
  if (c.filter) {
    Predict(&*c.filter, observation.timestamp_ns);
    if (Distance(*c.filter, observation) <= options_.gate_chi2) {
      Correct(&*c.filter, observation);
      c.observations.push_back(observation);
      c.stamps.push_back(stamp);
      return static_cast<int>(c.observations.size()) >= options_.confirm_observations;
    }
    c = Candidate{};
  }
  if (c.observations.size() == 1) {
    const BallObservation& first = c.observations.front();
    const double dt = static_cast<double>(observation.timestamp_ns - first.timestamp_ns) / kNsPerS;
    if (dt > 0.0 && (observation.position_in_table - first.position_in_table).norm() <=
                        options_.max_init_speed_mps * dt) {
      // Velocity from the two positions under gravity (drag is negligible over a frame).
      const Eigen::Vector3d gravity(0.0, 0.0, -options_.model.aero.gravity);
      Filter filter;
      filter.timestamp_ns = observation.timestamp_ns;
      filter.x.head<3>() = observation.position_in_table;
      filter.x.tail<3>() =
          (observation.position_in_table - first.position_in_table) / dt + 0.5 * dt * gravity;
      const Eigen::Matrix3d& r1 = first.covariance;
      const Eigen::Matrix3d& r2 = observation.covariance;
      filter.p.topLeftCorner<3, 3>() = r2;
      filter.p.topRightCorner<3, 3>() = r2 / dt;
      filter.p.bottomLeftCorner<3, 3>() = r2 / dt;
      filter.p.bottomRightCorner<3, 3>() =
          (r1 + r2) / (dt * dt) + Eigen::Matrix3d::Identity() * 0.05 * 0.05;
      c.filter = filter;
      c.observations.push_back(observation);
      c.stamps.push_back(stamp);
      return static_cast<int>(c.observations.size()) >= options_.confirm_observations;
    }
  }
  c = Candidate{};
  c.observations.push_back(observation);
  c.stamps.push_back(stamp);
  return false;
}

void BallTracker::StartTrack(const BallObservation& observation) {
  Track track;
  track.id = next_id_++;
  track.filter = *candidate_.filter;
  track.frame = observation.frame;
  track.last_measured_ns = observation.timestamp_ns;
  track.num_cameras = observation.num_cameras;
  track.reprojection_rms_px = observation.reprojection_rms_px;
  track.measured = true;
  track.origin_ns = candidate_.observations.front().timestamp_ns;
  const double sigma = adaptation_.spin_prior_sigma_rad_s;
  track.spin_prior_covariance = Eigen::Matrix3d::Identity() * sigma * sigma;
  track.spin_covariance = track.spin_prior_covariance;
  for (const BallObservation& o : candidate_.observations) {
    track.segment.push_back({static_cast<double>(o.timestamp_ns - track.origin_ns) / kNsPerS,
                             o.position_in_table, SqrtInformation(Symmetric(o.covariance))});
  }
  track.stamps.assign(candidate_.stamps.begin(), candidate_.stamps.end());
  track.observations = static_cast<int>(candidate_.observations.size());
  candidate_ = Candidate{};
  track_ = std::move(track);
  FitSpin(&*track_);
}

void BallTracker::AfterPredict(Track* track) {
  if (!track->filter.bounce_ns) return;
  track->pending_bounce_ns = track->filter.bounce_ns;
  track->filter.bounce_ns.reset();
  // The segment before the contact, for the adaptation.
  const double contact_s =
      static_cast<double>(*track->pending_bounce_ns - track->origin_ns) / kNsPerS;
  RefreshSegmentTimes(track);
  std::vector<TimedObservation> before;
  for (const TimedObservation& o : track->segment) {
    if (o.time_s < contact_s - kContactGuardS) before.push_back(o);
  }
  Track::Bounce bounce;
  bounce.time_s = contact_s;
  const double prior_sigma = adaptation_.spin_prior_sigma_rad_s;
  SampleSpin(*track);
  bounce.spin_in_mean = track->fitted_spin.value_or(Eigen::Vector3d::Zero());
  bounce.spin_in_covariance =
      track->fitted_spin ? track->spin_covariance
                         : Eigen::Matrix3d(Eigen::Matrix3d::Identity() * prior_sigma * prior_sigma);
  if (options_.adapt_drag &&
      static_cast<int>(before.size()) >= options_.adapt_drag_min_observations) {
    FitDrag(before, *track);
  }
  // A new contact-free segment; its spin prior is what the bounce model made of the spin.
  track->segment.clear();
  track->stamps.clear();
  track->fitted.reset();
  track->segment_fitted = false;
  track->fitted_spin.reset();
  track->spin_prior_mean = track->filter.spin;
  const double sigma = options_.bounce_spin_sigma_rad_s;
  track->spin_prior_covariance =
      track->spin_covariance + Eigen::Matrix3d::Identity() * sigma * sigma;
  track->spin_covariance = track->spin_prior_covariance;
  track->spin_valid = false;
  track->bounce.reset();
  if (!options_.adapt_bounce) return;
  std::vector<TimedObservation> near;
  for (const TimedObservation& o : before) {
    if (o.time_s >= contact_s - options_.adapt_window_s) near.push_back(o);
  }
  if (static_cast<int>(near.size()) < options_.adapt_min_side_observations) return;
  bounce.before = std::move(near);
  bounce.spin_out_mean = track->spin_prior_mean;
  bounce.spin_out_covariance = track->spin_prior_covariance;
  track->bounce = std::move(bounce);
}

std::optional<FlightFit> BallTracker::FitSide(const std::vector<TimedObservation>& side,
                                              double time_s,
                                              const Eigen::Vector3d& spin_mean,
                                              const Eigen::Matrix3d& spin_covariance,
                                              const AeroOptions& aero) const {
  const std::optional<FlightFit> fit = FitFlight(
      aero, side, time_s, GuessState(aero, side, time_s, spin_mean), spin_mean, spin_covariance, 4);
  if (!fit || !fit->state.position.allFinite() || !fit->state.velocity.allFinite() ||
      !fit->covariance.allFinite() || fit->rms_m > options_.adapt_max_rms_m) {
    return std::nullopt;
  }
  return fit;
}

void BallTracker::FitDrag(const std::vector<TimedObservation>& segment, const Track& track) {
  // The residual at three drag scales; the parabola's minimum and curvature.
  const double scale = adaptation_.drag_scale;
  const double time_s = segment.back().time_s;
  const Eigen::Vector3d spin_mean = track.spin_prior_mean;
  const Eigen::Matrix3d& spin_covariance = track.spin_prior_covariance;
  double chi2[3];
  double sigma2 = 0.0;
  for (const TimedObservation& o : segment) {
    sigma2 += 1.0 / (o.sqrt_information.squaredNorm() / 3.0);
  }
  sigma2 /= static_cast<double>(segment.size());
  for (int k = 0; k < 3; ++k) {
    AeroOptions aero = model_.aero;
    aero.drag_kd = options_.model.aero.drag_kd * (scale + (k - 1) * kDragStep);
    const std::optional<FlightFit> fit = FitSide(segment, time_s, spin_mean, spin_covariance, aero);
    if (!fit) return;
    chi2[k] = fit->rms_m * fit->rms_m * static_cast<double>(fit->observations) / sigma2;
  }
  const double curvature = (chi2[0] - 2.0 * chi2[1] + chi2[2]) / (kDragStep * kDragStep);
  if (!(curvature > 0.0)) return;
  const double gradient = (chi2[2] - chi2[0]) / (2.0 * kDragStep);
  const double best = scale - gradient / curvature;
  // chi2(s) ~ c0 + g (s - scale) + 0.5 h (s - scale)^2 with h = curvature: sigma = sqrt(2 / h).
  const double sigma = std::sqrt(2.0 / curvature);
  if (!std::isfinite(best) || std::abs(best - scale) > 4.0 * kDragStep) return;
  drag_scale_.Add(best, SampleWeight(sigma, kDragScaleSigmaRef), options_.adapt_forgetting);
  ++adaptation_.drag_samples;
  UpdateModel();
}

void BallTracker::FitBounce(Track* track) {
  const Track::Bounce bounce = std::move(*track->bounce);
  track->bounce.reset();
  std::vector<TimedObservation> after;
  for (const TimedObservation& o : track->segment) {
    if (o.time_s > bounce.time_s + kContactGuardS &&
        o.time_s <= bounce.time_s + options_.adapt_window_s) {
      after.push_back(o);
    }
  }
  if (static_cast<int>(after.size()) < options_.adapt_min_side_observations) return;
  const std::optional<FlightFit> in =
      FitSide(bounce.before, bounce.before.back().time_s, bounce.spin_in_mean,
              bounce.spin_in_covariance, model_.aero);
  const std::optional<FlightFit> out = FitSide(after, after.front().time_s, bounce.spin_out_mean,
                                               bounce.spin_out_covariance, model_.aero);
  if (!in || !out) return;
  // The contact: where the incoming flight reaches the radius (Newton).
  double t = bounce.time_s;
  BallState at_in = Fly(model_, in->state, t - bounce.before.back().time_s);
  for (int i = 0; i < 8 && at_in.velocity.z() < -1e-3; ++i) {
    t -= (at_in.position.z() - kBallRadius) / at_in.velocity.z();
    at_in = Fly(model_, in->state, t - bounce.before.back().time_s);
  }
  const BallState at_out = Fly(model_, out->state, t - after.front().time_s);
  if (!(std::abs(at_in.position.z() - kBallRadius) < 1e-5) ||
      !(std::abs(t - bounce.time_s) < 0.02) ||
      !(std::abs(at_out.position.z() - kBallRadius) < 0.005) || !(at_in.velocity.z() < -0.5) ||
      !(at_out.velocity.z() > 0.2)) {
    return;
  }
  const Eigen::Vector3d& v_in = at_in.velocity;
  const Eigen::Vector3d& v_out = at_out.velocity;
  // Velocity variances at each side's reference instant (close enough at the contact).
  const Eigen::Vector3d var_in = in->covariance.block<3, 3>(3, 3).diagonal();
  const Eigen::Vector3d var_out = out->covariance.block<3, 3>(3, 3).diagonal();
  const double forgetting = options_.adapt_forgetting;
  ++adaptation_.bounces;
  if (model_.bounce_model == BounceModel::kPhysical) {
    const double e = -v_out.z() / v_in.z();
    const double sigma_e = std::sqrt(var_out.z() + e * e * var_in.z()) / std::abs(v_in.z());
    restitution_.Add(e, SampleWeight(sigma_e, kRestitutionSigmaRef), forgetting);
    if (options_.adapt_friction) {
      const double normal = v_out.z() - v_in.z();
      const Eigen::Vector2d v_t = v_in.head<2>();
      const Eigen::Vector3d& w = at_in.spin;
      const Eigen::Vector2d slip(v_t.x() - kBallRadius * w.y(), v_t.y() + kBallRadius * w.x());
      const double speed_t = v_t.norm();
      if (speed_t > 0.5) {
        // The slip along the direction of travel needs only the spin across it (observable).
        const double slip_along = std::abs(slip.dot(v_t / speed_t));
        constexpr double kRolling = (2.0 / 3.0) / (1.0 + 2.0 / 3.0);  // core/ball_physics.cc
        if (kRolling * slip_along >
            options_.adapt_friction_margin * model_.table.friction * normal) {
          const double mu = (v_out.head<2>() - v_t).norm() / normal;
          const double sigma_mu =
              std::sqrt(var_in.x() + var_in.y() + var_out.x() + var_out.y()) / normal;
          friction_.Add(mu, SampleWeight(sigma_mu, kFrictionSigmaRef), forgetting);
          ++adaptation_.friction_samples;
        }
      }
    }
  } else {
    const double sign = v_in.x() >= 0.0 ? 1.0 : -1.0;
    linear_x_.Add(Eigen::Vector2d(v_in.x(), sign), v_out.x(),
                  SampleWeight(std::sqrt(var_out.x()), kLinearSigmaRefMps), forgetting);
    linear_y_.Add(Eigen::Matrix<double, 1, 1>(v_in.y()), v_out.y(),
                  SampleWeight(std::sqrt(var_out.y()), kLinearSigmaRefMps), forgetting);
    linear_z_.Add(Eigen::Vector2d(-v_in.z(), 1.0), v_out.z(),
                  SampleWeight(std::sqrt(var_out.z()), kLinearSigmaRefMps), forgetting);
  }
  UpdateModel();
}

void BallTracker::FitSpin(Track* track) {
  if (!options_.estimate_spin ||
      static_cast<int>(track->segment.size()) < options_.spin_min_observations) {
    return;
  }
  // The segment keeps what the drag's adaptation needs; the spin fit takes its newest part.
  const int keep = std::max(options_.spin_window, options_.adapt_drag_min_observations + 15);
  while (static_cast<int>(track->segment.size()) > keep) {
    track->segment.pop_front();
    track->stamps.pop_front();
  }
  RefreshSegmentTimes(track);
  Filter& filter = track->filter;
  // Timing error left after the frame clock spreads each observation along the velocity.
  const size_t fitted = std::min(track->segment.size(), static_cast<size_t>(options_.spin_window));
  std::vector<TimedObservation> observations(track->segment.end() - static_cast<std::ptrdiff_t>(fitted),
                                             track->segment.end());
  const Eigen::Vector3d v = filter.x.tail<3>();
  const double timing = std::min(options_.timing_sigma_s, clock_.jitter_s());
  const double st2 = timing * timing;
  const double noise2 = adaptation_.noise_scale * adaptation_.noise_scale;
  if (st2 > 0.0 || noise2 != 1.0) {
    for (TimedObservation& o : observations) {
      const Eigen::Matrix3d l = o.sqrt_information.inverse();
      o.sqrt_information =
          SqrtInformation(Symmetric(l * l.transpose() * noise2 + st2 * v * v.transpose()));
    }
  }
  const ClockStamp& newest = track->stamps.back();
  const int64_t reference_ns = clock_.Regular(newest.index, newest.ns);
  const double reference_s = static_cast<double>(reference_ns - track->origin_ns) / kNsPerS;
  BallState initial;
  initial.position = filter.x.head<3>();
  initial.velocity = filter.x.tail<3>();
  initial.spin = filter.spin;
  if (track->fitted) {
    initial = Fly(model_, track->fitted->fit.state,
                  static_cast<double>(reference_ns - track->fitted->reference_ns) / kNsPerS);
  }
  const std::optional<FlightFit> fit =
      FitFlight(model_.aero, observations, reference_s, initial, track->spin_prior_mean,
                track->spin_prior_covariance,
                track->segment_fitted ? options_.spin_iterations : 3);
  if (!fit || !fit->state.spin.allFinite() || !fit->state.velocity.allFinite()) return;
  track->segment_fitted = true;
  track->fitted = Track::Fitted{filter.timestamp_ns, reference_ns, *fit};
  // The noise the residuals show, from fits with a few degrees of freedom to spare (position,
  // velocity and the spin across the velocity: 8 unknowns).
  const int dof = 3 * fit->observations - 8;
  if (options_.adapt_noise && fit->observations >= 10 && dof > 0) {
    const double ratio = fit->chi2 / dof * noise2;  // in units of the stated covariances
    noise_variance_.Add(std::clamp(ratio, 1.0, 100.0), 1.0, options_.adapt_forgetting);
    adaptation_.noise_scale =
        std::sqrt(std::clamp(noise_variance_.sum / noise_variance_.weight, 1.0, 100.0));
  }
  filter.spin = fit->state.spin;
  track->fitted_spin = fit->state.spin;
  track->spin_covariance = fit->covariance.bottomRightCorner<3, 3>();
  track->spin_valid = SpinConfidenceSigma(track->spin_covariance, initial.velocity) <
                      options_.spin_valid_sigma_rad_s;
}

void BallTracker::RefreshSegmentTimes(Track* track) const {
  for (size_t i = 0; i < track->segment.size() && i < track->stamps.size(); ++i) {
    const ClockStamp& stamp = track->stamps[i];
    track->segment[i].time_s =
        static_cast<double>(clock_.Regular(stamp.index, stamp.ns) - track->origin_ns) / kNsPerS;
  }
}

void BallTracker::SampleSpin(const Track& track) {
  if (!options_.adapt_spin_prior || !track.fitted_spin || !track.spin_valid) return;
  // The spin across the velocity (what the curvature shows) and its posterior variance: an
  // estimate of the session's spin variance per component (E[w^2] = mean^2 + variance).
  const Eigen::Vector3d v = track.filter.x.tail<3>();
  const double speed = v.norm();
  if (!(speed > 1.0)) return;
  const Eigen::Matrix3d across = Eigen::Matrix3d::Identity() - v * v.transpose() / (speed * speed);
  const Eigen::Vector3d w = across * *track.fitted_spin;
  const double variance =
      0.5 * (w.squaredNorm() + (across * track.spin_covariance * across).trace());
  spin_variance_.Add(variance, 1.0, options_.adapt_forgetting);
  ++adaptation_.spin_samples;
  const double lo = options_.adapt_spin_sigma_min_rad_s, hi = options_.spin_prior_sigma_rad_s;
  adaptation_.spin_prior_sigma_rad_s =
      std::clamp(std::sqrt(spin_variance_.sum / spin_variance_.weight), std::min(lo, hi), hi);
}

void BallTracker::Restart() {
  EndTrack();
  candidate_ = Candidate();
  clock_ = FrameClock(options_.clock);
}

void BallTracker::EndTrack() {
  if (track_) SampleSpin(*track_);
  track_.reset();
}

bool BallTracker::InPlay(const Filter& filter) const {
  const Eigen::Vector3d p = filter.x.head<3>();
  return filter.x.allFinite() && p.z() >= options_.min_z_m &&
         std::abs(p.x()) <= options_.max_abs_x_m && std::abs(p.y()) <= options_.max_abs_y_m;
}

BallTrackState BallTracker::StateOf(const Track& track, const Filter& filter) const {
  BallTrackState state;
  state.frame = track.frame;
  state.timestamp_ns = filter.timestamp_ns;
  state.position = filter.x.head<3>();
  state.velocity = filter.x.tail<3>();
  state.spin = filter.spin;
  state.spin_valid = track.spin_valid;
  state.measured = track.measured && filter.timestamp_ns == track.last_measured_ns;
  state.track_id = track.id;
  state.position_covariance = filter.p.topLeftCorner<3, 3>();
  state.velocity_covariance = filter.p.bottomRightCorner<3, 3>();
  state.num_cameras = state.measured ? track.num_cameras : 0;
  state.reprojection_rms_px = state.measured ? track.reprojection_rms_px : 0.0;
  return state;
}

BallTrackState BallTracker::TakeState() {
  BallTrackState state = StateOf(*track_, track_->filter);
  state.bounce_timestamp_ns = track_->pending_bounce_ns;
  track_->pending_bounce_ns.reset();
  return state;
}

std::optional<BallTrackState> BallTracker::Update(const BallObservation& observation) {
  const ClockStamp stamp{clock_.Add(observation.timestamp_ns), observation.timestamp_ns};
  const int64_t max_coast_ns = static_cast<int64_t>(options_.max_coast_s * kNsPerS);
  if (track_ && observation.timestamp_ns - track_->last_measured_ns > max_coast_ns) {
    EndTrack();
  }
  if (track_) {
    Filter predicted = track_->filter;
    Predict(&predicted, observation.timestamp_ns);
    if (!InPlay(predicted)) {
      EndTrack();
    } else {
      const bool accepted = Distance(predicted, observation) <= options_.gate_chi2;
      track_->filter = predicted;
      AfterPredict(&*track_);
      if (accepted) {
        Correct(&track_->filter, observation);
        track_->frame = observation.frame;
        track_->last_measured_ns = observation.timestamp_ns;
        track_->num_cameras = observation.num_cameras;
        track_->reprojection_rms_px = observation.reprojection_rms_px;
        track_->measured = true;
        track_->segment.push_back(
            {static_cast<double>(observation.timestamp_ns - track_->origin_ns) / kNsPerS,
             observation.position_in_table, SqrtInformation(Symmetric(observation.covariance))});
        track_->stamps.push_back(stamp);
        ++track_->observations;
        FitSpin(&*track_);
        if (track_->bounce) {
          int past = 0;
          for (const TimedObservation& o : track_->segment) {
            past += o.time_s > track_->bounce->time_s + kContactGuardS ? 1 : 0;
          }
          if (past >= options_.adapt_after_observations) FitBounce(&*track_);
        }
        candidate_ = Candidate{};
        return TakeState();
      }
      track_->frame = observation.frame;
      track_->measured = false;
    }
  }
  if (!FeedCandidate(observation, stamp)) return std::nullopt;
  StartTrack(observation);
  return TakeState();
}

std::optional<BallTrackState> BallTracker::Coast(uint64_t frame, int64_t timestamp_ns) {
  if (!track_) return std::nullopt;
  const int64_t max_coast_ns = static_cast<int64_t>(options_.max_coast_s * kNsPerS);
  if (timestamp_ns - track_->last_measured_ns > max_coast_ns) {
    EndTrack();
    return std::nullopt;
  }
  if (timestamp_ns > track_->filter.timestamp_ns) {
    Predict(&track_->filter, timestamp_ns);
    AfterPredict(&*track_);
  }
  if (!InPlay(track_->filter)) {
    EndTrack();
    return std::nullopt;
  }
  track_->frame = frame;
  track_->measured = false;
  return TakeState();
}

std::optional<BallTrackState> BallTracker::PredictTo(int64_t timestamp_ns) const {
  if (!track_) return std::nullopt;
  Filter filter = track_->filter;
  Predict(&filter, timestamp_ns);
  BallTrackState state = StateOf(*track_, filter);
  state.measured = false;
  state.num_cameras = 0;
  state.reprojection_rms_px = 0.0;
  return state;
}

std::optional<BallForecast> BallTracker::Forecast() const {
  if (!track_) return std::nullopt;
  const Filter& filter = track_->filter;
  BallState start;
  start.position = filter.x.head<3>();
  start.velocity = filter.x.tail<3>();
  start.spin = filter.spin;
  ForecastUncertainty uncertainty;
  uncertainty.model_acceleration_sigma = options_.forecast_model_sigma_mps2;
  const std::optional<Track::Fitted>& fitted = track_->fitted;
  if (options_.forecast_from_fit && fitted && fitted->filter_ns == filter.timestamp_ns) {
    // The fit's state at the filter's instant (the two differ by the stamp's jitter).
    start = Fly(model_, fitted->fit.state,
                static_cast<double>(filter.timestamp_ns - fitted->reference_ns) / kNsPerS);
    uncertainty.state_covariance = fitted->fit.covariance;
  } else {
    uncertainty.state_covariance.topLeftCorner<6, 6>() = filter.p;
    uncertainty.state_covariance.bottomRightCorner<3, 3>() = track_->spin_covariance;
  }
  BallForecast forecast = ForecastFlight(model_, options_.forecast, start, filter.timestamp_ns);
  ForecastCovariance(model_, options_.forecast, start, uncertainty, &forecast);
  forecast.frame = track_->frame;
  forecast.track_id = track_->id;
  forecast.low_confidence = track_->observations < options_.confident_observations;
  return forecast;
}

}  // namespace ttv::ball
