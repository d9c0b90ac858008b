#include "ball/tracker.h"

#include <Eigen/Cholesky>
#include <cmath>

namespace ttv::ball {
namespace {

constexpr double kNsPerS = 1e9;

Eigen::Matrix3d Symmetric(const Eigen::Matrix3d& m) { return 0.5 * (m + m.transpose()); }

}  // namespace

Status BallTrackerOptions::Check() const {
  TTV_RETURN_IF_ERROR(model.Check());
  TTV_RETURN_IF_ERROR(forecast.Check());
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
  return Status::Ok();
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
  const PropagateResult moved = Propagate(options_.model, start, dt, 1);
  Matrix6d f = Matrix6d::Identity();
  if (!moved.bounce_dt_s) {
    // Linearised flight: d a / d v = -c (|v| I + v v^T / |v|) + m [w]x, constant over the step.
    const AeroOptions& aero = options_.model.aero;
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
      const BallState moved_k = Propagate(options_.model, perturbed, dt, 1).state;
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

double BallTracker::Distance(const Filter& filter, const BallObservation& observation) const {
  const Eigen::Matrix3d s = filter.p.topLeftCorner<3, 3>() + observation.covariance;
  const Eigen::Vector3d y = observation.position_in_table - filter.x.head<3>();
  const Eigen::LDLT<Eigen::Matrix3d> ldlt(s);
  return y.dot(ldlt.solve(y));
}

void BallTracker::Correct(Filter* filter, const BallObservation& observation) const {
  const Eigen::Matrix3d& r = observation.covariance;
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

bool BallTracker::FeedCandidate(const BallObservation& observation) {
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
      return static_cast<int>(c.observations.size()) >= options_.confirm_observations;
    }
  }
  c = Candidate{};
  c.observations.push_back(observation);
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
  const double sigma = options_.spin_prior_sigma_rad_s;
  track.spin_prior_covariance = Eigen::Matrix3d::Identity() * sigma * sigma;
  track.spin_covariance = track.spin_prior_covariance;
  for (const BallObservation& o : candidate_.observations) {
    track.segment.push_back({static_cast<double>(o.timestamp_ns - track.origin_ns) / kNsPerS,
                             o.position_in_table, SqrtInformation(Symmetric(o.covariance))});
  }
  candidate_ = Candidate{};
  track_ = std::move(track);
  FitSpin(&*track_);
}

void BallTracker::AfterPredict(Track* track) const {
  if (!track->filter.bounce_ns) return;
  track->pending_bounce_ns = track->filter.bounce_ns;
  track->filter.bounce_ns.reset();
  // A new contact-free segment; its spin prior is what the bounce model made of the spin.
  track->segment.clear();
  track->segment_fitted = false;
  track->spin_prior_mean = track->filter.spin;
  const double sigma = options_.bounce_spin_sigma_rad_s;
  track->spin_prior_covariance =
      track->spin_covariance + Eigen::Matrix3d::Identity() * sigma * sigma;
  track->spin_covariance = track->spin_prior_covariance;
  track->spin_valid = false;
}

void BallTracker::FitSpin(Track* track) const {
  if (!options_.estimate_spin ||
      static_cast<int>(track->segment.size()) < options_.spin_min_observations) {
    return;
  }
  while (static_cast<int>(track->segment.size()) > options_.spin_window) {
    track->segment.pop_front();
  }
  const std::vector<TimedObservation> observations(track->segment.begin(), track->segment.end());
  Filter& filter = track->filter;
  BallState initial;
  initial.position = filter.x.head<3>();
  initial.velocity = filter.x.tail<3>();
  initial.spin = filter.spin;
  const std::optional<FlightFit> fit =
      FitFlight(options_.model.aero, observations,
                static_cast<double>(filter.timestamp_ns - track->origin_ns) / kNsPerS, initial,
                track->spin_prior_mean, track->spin_prior_covariance,
                track->segment_fitted ? options_.spin_iterations : 3);
  if (!fit || !fit->state.spin.allFinite()) return;
  track->segment_fitted = true;
  filter.spin = fit->state.spin;
  track->spin_covariance = fit->covariance.bottomRightCorner<3, 3>();
  track->spin_valid = SpinConfidenceSigma(track->spin_covariance, initial.velocity) <
                      options_.spin_valid_sigma_rad_s;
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
  const int64_t max_coast_ns = static_cast<int64_t>(options_.max_coast_s * kNsPerS);
  if (track_ && observation.timestamp_ns - track_->last_measured_ns > max_coast_ns) {
    track_.reset();
  }
  if (track_) {
    Filter predicted = track_->filter;
    Predict(&predicted, observation.timestamp_ns);
    if (!InPlay(predicted)) {
      track_.reset();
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
        FitSpin(&*track_);
        candidate_ = Candidate{};
        return TakeState();
      }
      track_->frame = observation.frame;
      track_->measured = false;
    }
  }
  if (!FeedCandidate(observation)) return std::nullopt;
  StartTrack(observation);
  return TakeState();
}

std::optional<BallTrackState> BallTracker::Coast(uint64_t frame, int64_t timestamp_ns) {
  if (!track_) return std::nullopt;
  const int64_t max_coast_ns = static_cast<int64_t>(options_.max_coast_s * kNsPerS);
  if (timestamp_ns - track_->last_measured_ns > max_coast_ns) {
    track_.reset();
    return std::nullopt;
  }
  if (timestamp_ns > track_->filter.timestamp_ns) {
    Predict(&track_->filter, timestamp_ns);
    AfterPredict(&*track_);
  }
  if (!InPlay(track_->filter)) {
    track_.reset();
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
  BallForecast forecast =
      ForecastFlight(options_.model, options_.forecast, start, filter.timestamp_ns);
  forecast.frame = track_->frame;
  forecast.track_id = track_->id;
  return forecast;
}

}  // namespace ttv::ball
