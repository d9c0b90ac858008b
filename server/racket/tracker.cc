#include "racket/tracker.h"

#include <Eigen/Cholesky>
#include <cmath>

namespace ttv::racket {
namespace {

constexpr double kNsPerS = 1e9;
constexpr double kDegToRad = M_PI / 180.0;
// Measurement sigmas below this are taken as this (m, rad): a zero sigma would make S singular.
constexpr double kMinSigma = 1e-6;
// Offsets of the blocks of X, eq. (15).
constexpr int kP = 0, kV = 3, kA = 6, kN = 9, kNDot = 12;

bool Finite(const RacketMeasurement& m) {
  return m.position.allFinite() && m.normal.allFinite() && std::isfinite(m.position_sigma_m) &&
         std::isfinite(m.normal_sigma_rad) && (!m.tip || m.tip->allFinite());
}

// The unit vector of `v` without its component along the unit `n`; nullopt when that is
// (nearly) nothing.
std::optional<Eigen::Vector3d> Perpendicular(const Eigen::Vector3d& v, const Eigen::Vector3d& n) {
  const Eigen::Vector3d u = v - v.dot(n) * n;
  const double norm = u.norm();
  if (!(norm > 1e-3 * std::max(v.norm(), 1e-12))) return std::nullopt;
  return u / norm;
}

// `v` turned by the minimal rotation that takes the unit `from` to the unit `to` (Rodrigues
// with k = from x to: R v = c v + k x v + (k . v) k / (1 + c)); about an axis perpendicular to
// `from` when they are opposite.
Eigen::Vector3d Turn(const Eigen::Vector3d& v,
                     const Eigen::Vector3d& from,
                     const Eigen::Vector3d& to) {
  const double c = from.dot(to);
  if (c < -1.0 + 1e-12) {
    const Eigen::Vector3d axis = from.unitOrthogonal();
    return 2.0 * axis.dot(v) * axis - v;
  }
  const Eigen::Vector3d k = from.cross(to);
  return c * v + k.cross(v) + (k.dot(v) / (1.0 + c)) * k;
}

}  // namespace

Status RacketTrackerOptions::Check() const {
  TTV_OPTION_GE(jerk_psd, 0.0);
  TTV_OPTION_GE(normal_accel_psd, 0.0);
  TTV_OPTION_GT(max_position_jump_m, 0.0);
  TTV_OPTION_GT(max_normal_jump_deg, 0.0);
  TTV_OPTION_LE(max_normal_jump_deg, 180.0);
  TTV_OPTION_GT(gate_chi2, 0.0);
  TTV_OPTION_GT(max_coast_s, 0.0);
  TTV_OPTION_GT(initial_velocity_sigma_mps, 0.0);
  TTV_OPTION_GT(initial_acceleration_sigma_mps2, 0.0);
  TTV_OPTION_GT(initial_normal_rate_sigma_per_s, 0.0);
  return Status::Ok();
}

Result<std::unique_ptr<RacketTracker>> RacketTracker::Create(const RacketTrackerOptions& options) {
  TTV_RETURN_IF_ERROR(options.Check());
  return std::unique_ptr<RacketTracker>(new RacketTracker(options));
}

void RacketTracker::Predict(Filter* filter, int64_t timestamp_ns) const {
  const double dt = static_cast<double>(timestamp_ns - filter->timestamp_ns) / kNsPerS;
  filter->timestamp_ns = timestamp_ns;
  if (dt == 0.0) return;
  // Eqs. (16)-(18). Backwards (dt < 0) the mean is extrapolated exactly; the process noise is
  // that of |dt|.
  Matrix15d f = Matrix15d::Identity();
  const Eigen::Matrix3d i3 = Eigen::Matrix3d::Identity();
  f.block<3, 3>(kP, kV) = i3 * dt;
  f.block<3, 3>(kP, kA) = i3 * (0.5 * dt * dt);
  f.block<3, 3>(kV, kA) = i3 * dt;
  f.block<3, 3>(kN, kNDot) = i3 * dt;
  const double h = std::abs(dt), h2 = h * h, h3 = h2 * h, h4 = h3 * h, h5 = h4 * h;
  const double qj = options_.jerk_psd, qn = options_.normal_accel_psd;
  Matrix15d q = Matrix15d::Zero();
  const double position_q[3][3] = {
      {h5 / 20, h4 / 8, h3 / 6}, {h4 / 8, h3 / 3, h2 / 2}, {h3 / 6, h2 / 2, h}};
  const double normal_q[2][2] = {{h3 / 3, h2 / 2}, {h2 / 2, h}};
  const int position_blocks[3] = {kP, kV, kA}, normal_blocks[2] = {kN, kNDot};
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) {
      q.block<3, 3>(position_blocks[r], position_blocks[c]) = i3 * (qj * position_q[r][c]);
    }
  }
  for (int r = 0; r < 2; ++r) {
    for (int c = 0; c < 2; ++c) {
      q.block<3, 3>(normal_blocks[r], normal_blocks[c]) = i3 * (qn * normal_q[r][c]);
    }
  }
  filter->x = f * filter->x;
  const Matrix15d p = f * filter->p * f.transpose() + q;
  filter->p = 0.5 * (p + p.transpose());
}

namespace {

using Matrix6x15d = Eigen::Matrix<double, 6, 15>;
using Vector6d = Eigen::Matrix<double, 6, 1>;
using Matrix6d = Eigen::Matrix<double, 6, 6>;

Matrix6x15d MeasurementMatrix() {
  Matrix6x15d h = Matrix6x15d::Zero();
  h.block<3, 3>(0, kP).setIdentity();
  h.block<3, 3>(3, kN).setIdentity();
  return h;
}

Vector6d Innovation(const Eigen::Matrix<double, 15, 1>& x, const RacketMeasurement& m) {
  Vector6d y;
  y.head<3>() = m.position - x.segment<3>(kP);
  y.tail<3>() = m.normal.normalized() - x.segment<3>(kN);
  return y;
}

Matrix6d MeasurementCovariance(const RacketMeasurement& m) {
  const double sp = std::max(m.position_sigma_m, kMinSigma);
  const double sn = std::max(m.normal_sigma_rad, kMinSigma);
  Vector6d r;
  r << sp * sp, sp * sp, sp * sp, sn * sn, sn * sn, sn * sn;
  return r.asDiagonal();
}

}  // namespace

void RacketTracker::Normalize(Filter* filter) {
  // n / |n|, n_dot without its component along n, and the covariance through their Jacobians,
  // (I - n n^T) / |n| and (I - n n^T).
  const double norm = filter->x.segment<3>(kN).norm();
  const Eigen::Vector3d n = filter->x.segment<3>(kN) / norm;
  filter->x.segment<3>(kN) = n;
  const Eigen::Vector3d n_dot = filter->x.segment<3>(kNDot);
  filter->x.segment<3>(kNDot) = n_dot - n.dot(n_dot) * n;
  const Eigen::Matrix3d projection = Eigen::Matrix3d::Identity() - n * n.transpose();
  Matrix15d t = Matrix15d::Identity();
  t.block<3, 3>(kN, kN) = projection / norm;
  t.block<3, 3>(kNDot, kNDot) = projection;
  const Matrix15d p = t * filter->p * t.transpose();
  filter->p = 0.5 * (p + p.transpose());
}

bool RacketTracker::InGate(const Filter& predicted, const RacketMeasurement& measurement) const {
  const Eigen::Vector3d p = predicted.x.segment<3>(kP);
  if ((measurement.position - p).norm() > options_.max_position_jump_m) return false;
  const Eigen::Vector3d n = predicted.x.segment<3>(kN).normalized();
  const double cos_angle = std::clamp(n.dot(measurement.normal.normalized()), -1.0, 1.0);
  if (std::acos(cos_angle) > options_.max_normal_jump_deg * kDegToRad) return false;
  const Matrix6x15d h = MeasurementMatrix();
  const Matrix6d s = h * predicted.p * h.transpose() + MeasurementCovariance(measurement);
  const Vector6d y = Innovation(predicted.x, measurement);
  const double chi2 = y.dot(s.ldlt().solve(y));
  return chi2 <= options_.gate_chi2;
}

void RacketTracker::Correct(Filter* filter, const RacketMeasurement& measurement) const {
  const Matrix6x15d h = MeasurementMatrix();
  const Matrix6d r = MeasurementCovariance(measurement);
  const Matrix6d s = h * filter->p * h.transpose() + r;
  const Eigen::Matrix<double, 15, 6> k =
      s.ldlt().solve(h * filter->p).transpose();  // P H^T S^-1 (S and P symmetric)
  filter->x += k * Innovation(filter->x, measurement);
  const Matrix15d i_kh = Matrix15d::Identity() - k * h;
  filter->p = i_kh * filter->p * i_kh.transpose() + k * r * k.transpose();  // Joseph form
  Normalize(filter);
}

void RacketTracker::StartTrack(const RacketMeasurement& m) {
  Track track;
  track.id = next_id_++;
  Filter& filter = track.filter;
  filter.timestamp_ns = m.timestamp_ns;
  const Eigen::Vector3d n = m.normal.normalized();
  filter.x.setZero();
  filter.x.segment<3>(kP) = m.position;
  filter.x.segment<3>(kN) = n;
  const double sp = std::max(m.position_sigma_m, kMinSigma);
  const double sn = std::max(m.normal_sigma_rad, kMinSigma);
  const double sv = options_.initial_velocity_sigma_mps;
  const double sa = options_.initial_acceleration_sigma_mps2;
  const double sr = options_.initial_normal_rate_sigma_per_s;
  const Eigen::Matrix3d i3 = Eigen::Matrix3d::Identity();
  const Eigen::Matrix3d projection = i3 - n * n.transpose();
  filter.p.setZero();
  filter.p.block<3, 3>(kP, kP) = i3 * (sp * sp);
  filter.p.block<3, 3>(kV, kV) = i3 * (sv * sv);
  filter.p.block<3, 3>(kA, kA) = i3 * (sa * sa);
  filter.p.block<3, 3>(kN, kN) = projection * (sn * sn);
  filter.p.block<3, 3>(kNDot, kNDot) = projection * (sr * sr);
  track_ = std::move(track);
}

bool RacketTracker::Live(const Track& track, int64_t timestamp_ns) const {
  return static_cast<double>(timestamp_ns - track.last_measured_ns) / kNsPerS <=
         options_.max_coast_s;
}

std::optional<Eigen::Vector3d> RacketTracker::TipAt(const Track& track,
                                                    const Filter& filter) const {
  if (!track.tip) return std::nullopt;
  if (static_cast<double>(filter.timestamp_ns - track.last_tip_ns) / kNsPerS >
      options_.max_coast_s) {
    return std::nullopt;
  }
  const Eigen::Vector3d n = filter.x.segment<3>(kN).normalized();
  return Perpendicular(Turn(*track.tip, track.tip_normal, n), n);
}

void RacketTracker::CarryTip(Track* track) const {
  track->tip = TipAt(*track, track->filter);
  track->tip_normal = track->filter.x.segment<3>(kN).normalized();
}

RacketTrackState RacketTracker::StateOf(const Track& track, const Filter& filter) const {
  RacketTrackState state;
  state.frame = track.frame;
  state.timestamp_ns = filter.timestamp_ns;
  state.position = filter.x.segment<3>(kP);
  state.velocity = filter.x.segment<3>(kV);
  state.acceleration = filter.x.segment<3>(kA);
  const Eigen::Vector3d n_raw = filter.x.segment<3>(kN);
  const double n_norm = n_raw.norm();
  state.normal = n_raw / n_norm;
  const Eigen::Vector3d n_dot = filter.x.segment<3>(kNDot);
  state.normal_rate = (n_dot - state.normal.dot(n_dot) * state.normal) / n_norm;
  state.angular_velocity = state.normal.cross(state.normal_rate);
  if (const std::optional<Eigen::Vector3d> tip = TipAt(track, filter)) {
    Eigen::Matrix3d r;
    r.col(0) = *tip;
    r.col(1) = state.normal.cross(*tip);
    r.col(2) = state.normal;
    state.orientation = Eigen::Quaterniond(r).normalized();
    state.orientation_valid = true;
  }
  state.position_covariance = filter.p.block<3, 3>(kP, kP);
  state.track_id = track.id;
  state.confidence = track.confidence;
  return state;
}

RacketTrackState RacketTracker::Update(const RacketMeasurement& m) {
  const bool valid = Finite(m) && m.normal.norm() > 1e-6;
  if (track_ && !Live(*track_, m.timestamp_ns)) track_.reset();
  if (!valid || (track_ && m.timestamp_ns < track_->filter.timestamp_ns)) {
    RacketTrackState ignored;
    if (std::optional<RacketTrackState> predicted = PredictTo(m.timestamp_ns)) ignored = *predicted;
    ignored.frame = m.frame;
    ignored.timestamp_ns = m.timestamp_ns;
    return ignored;
  }
  bool new_track = !track_;
  if (track_) {
    Filter predicted = track_->filter;
    Predict(&predicted, m.timestamp_ns);
    Normalize(&predicted);
    if (InGate(predicted, m)) {
      Correct(&predicted, m);
      track_->filter = predicted;
      CarryTip(&*track_);
    } else {
      new_track = true;
    }
  }
  if (new_track) StartTrack(m);
  Track& track = *track_;
  track.frame = m.frame;
  track.last_measured_ns = m.timestamp_ns;
  track.confidence = m.confidence;
  if (m.tip) {
    const Eigen::Vector3d n = track.filter.x.segment<3>(kN);
    if (const std::optional<Eigen::Vector3d> tip = Perpendicular(*m.tip, n)) {
      track.tip = tip;
      track.tip_normal = n;
      track.last_tip_ns = m.timestamp_ns;
    }
  }
  RacketTrackState state = StateOf(track, track.filter);
  state.measured = true;
  state.num_cameras = m.num_cameras;
  state.face = m.face;
  state.method = m.method;
  state.colour = m.face == RacketFace::kRed ? m.colour : -1;
  return state;
}

std::optional<RacketTrackState> RacketTracker::Coast(uint64_t frame, int64_t timestamp_ns) {
  if (!track_) return std::nullopt;
  if (!Live(*track_, timestamp_ns)) {
    track_.reset();
    return std::nullopt;
  }
  if (timestamp_ns < track_->filter.timestamp_ns) {
    std::optional<RacketTrackState> state = PredictTo(timestamp_ns);
    if (state) state->frame = frame;
    return state;
  }
  Predict(&track_->filter, timestamp_ns);
  CarryTip(&*track_);
  track_->frame = frame;
  return StateOf(*track_, track_->filter);
}

std::optional<RacketTrackState> RacketTracker::PredictTo(int64_t timestamp_ns) const {
  if (!track_ || !Live(*track_, timestamp_ns)) return std::nullopt;
  Filter filter = track_->filter;
  Predict(&filter, timestamp_ns);
  return StateOf(*track_, filter);
}

}  // namespace ttv::racket
