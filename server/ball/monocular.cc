#include "ball/monocular.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

namespace ttv::ball {
namespace {

constexpr int kParams = 9;  // contact x, y, time; velocity before; velocity after
constexpr size_t kMaxMarks = 10;  // per side of a contact
using Params = Eigen::Matrix<double, kParams, 1>;

// A mark as the fit sees it: seconds from the reference instant, ideal normalised coordinates.
struct Observation {
  double t = 0.0;
  Eigen::Vector2d normalised = Eigen::Vector2d::Zero();
};

struct Model {
  const CameraModel* camera = nullptr;
  const AeroOptions* aero = nullptr;
  std::vector<Observation> before;  // latest first (integrated backwards from the contact)
  std::vector<Observation> after;   // earliest first
  const MonocularOptions* options = nullptr;

  size_t size() const { return 2 * (before.size() + after.size()); }

  // The ball centres at the observations' instants, before then after (no spin: gravity and
  // drag), by RK4 in steps of at most 2 ms from the contact outwards.
  void Positions(const Params& p, std::vector<Eigen::Vector3d>* out) const {
    out->clear();
    const Eigen::Vector3d contact(p(0), p(1), kBallRadius);
    for (int side = 0; side < 2; ++side) {
      const std::vector<Observation>& obs = side == 0 ? before : after;
      BallState s;
      s.position = contact;
      s.velocity = side == 0 ? Eigen::Vector3d(p.segment<3>(3)) : Eigen::Vector3d(p.segment<3>(6));
      double t = p(2);
      for (const Observation& o : obs) {
        const double span = o.t - t;
        const int steps = std::max(1, static_cast<int>(std::ceil(std::abs(span) / 0.002)));
        for (int k = 0; k < steps; ++k) s = Rk4Step(*aero, s, span / steps);
        t = o.t;
        out->push_back(s.position);
      }
    }
  }

  // Reprojection residuals, pixels (fx times the normalised error), then the bounce prior's
  // three (horizontal velocity kept by a factor, vertical reversed by one), each over its sigma
  // (as if in pixels of 1 px noise): a few marks after the contact say little about the
  // velocity along the camera's axis.
  Eigen::VectorXd Residuals(const Params& p) const {
    std::vector<Eigen::Vector3d> positions;
    Positions(p, &positions);
    Eigen::VectorXd r(static_cast<Eigen::Index>(size() + 3));
    const MonocularOptions& prior = *options;
    const Eigen::Vector3d vin = p.segment<3>(3), vout = p.segment<3>(6);
    r.tail<3>() << (vout.x() - prior.prior_horizontal_ratio * vin.x()) / prior.prior_horizontal_sigma_mps,
        (vout.y() - prior.prior_horizontal_ratio * vin.y()) / prior.prior_horizontal_sigma_mps,
        (vout.z() + prior.prior_vertical_ratio * vin.z()) / prior.prior_vertical_sigma_mps;
    size_t i = 0;
    for (int side = 0; side < 2; ++side) {
      for (const Observation& o : side == 0 ? before : after) {
        const Eigen::Vector3d c = camera->CamFromTable(positions[i]);
        Eigen::Vector2d e(1e3, 1e3);  // behind the camera: far off
        if (c.z() > 0.05) e = c.head<2>() / c.z() - o.normalised;
        r.segment<2>(static_cast<Eigen::Index>(2 * i)) = camera->fx * e;
        ++i;
      }
    }
    return r;
  }

  // Without drag the marks are linear in the contact point and the two velocities at a given
  // contact time: x = P + v dt - g dt^2 / 2 z. Least squares over the projection equations
  // (a . x + b = 0 per image axis), rows weighted by the inverse depth of `depth_from`.
  std::optional<Params> Linear(double tb, const std::optional<Params>& depth_from) const {
    const Eigen::Matrix3d& R = camera->rotation_cam_from_table;
    const Eigen::Vector3d& T = camera->translation_cam_from_table;
    const double g = aero->gravity;
    std::vector<Eigen::Vector3d> positions;
    if (depth_from) Positions(*depth_from, &positions);
    Eigen::MatrixXd A = Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(size()), 8);
    Eigen::VectorXd b = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(size()));
    Eigen::Index row = 0;
    size_t i = 0;
    for (int side = 0; side < 2; ++side) {
      for (const Observation& o : side == 0 ? before : after) {
        const double dt = o.t - tb;
        double w = 1.0;
        if (depth_from) w = 1.0 / std::max(0.1, camera->CamFromTable(positions[i]).z());
        for (int k = 0; k < 2; ++k) {
          const Eigen::Vector3d a = R.row(k).transpose() - o.normalised(k) * R.row(2).transpose();
          const double c = T(k) - o.normalised(k) * T(2);
          A(row, 0) = w * a.x();
          A(row, 1) = w * a.y();
          A.block<1, 3>(row, side == 0 ? 2 : 5) = w * dt * a.transpose();
          b(row) = w * (-c - a.z() * kBallRadius + a.z() * 0.5 * g * dt * dt);
          ++row;
        }
        ++i;
      }
    }
    const Eigen::VectorXd u = A.colPivHouseholderQr().solve(b);
    if (!u.allFinite()) return std::nullopt;
    Params p;
    p << u(0), u(1), tb, u.segment<3>(2), u.segment<3>(5);
    return p;
  }
};

// The reprojection RMS of residuals (the prior's three rows left out), pixels.
double Rms(const Eigen::VectorXd& r) {
  const Eigen::Index n = r.size() - 3;
  return std::sqrt(r.head(n).squaredNorm() / static_cast<double>(n / 2));
}

}  // namespace

Status MonocularOptions::Check() const {
  TTV_OPTION_GT(before_s, 0.0);
  TTV_OPTION_GT(after_s, 0.0);
  TTV_OPTION_GE(min_before, 2);
  TTV_OPTION_GE(min_after, 2);
  TTV_OPTION_GT(max_rms_px, 0.0);
  TTV_OPTION_GE(table_margin_m, 0.0);
  TTV_OPTION_GT(max_turn_rad, 0.0);
  TTV_OPTION_GT(max_vertical_ratio, min_vertical_ratio);
  TTV_OPTION_GT(max_speed_ratio, min_speed_ratio);
  TTV_OPTION_GT(pixel_sigma_px, 0.0);
  TTV_OPTION_GE(model_position_sigma_m, 0.0);
  TTV_OPTION_GE(model_speed_fraction, 0.0);
  TTV_OPTION_GT(max_position_sigma_m, 0.0);
  TTV_OPTION_GT(prior_horizontal_sigma_mps, 0.0);
  TTV_OPTION_GT(prior_vertical_sigma_mps, 0.0);
  return Status::Ok();
}

bool RegisteredToTable(const CameraModel& camera) {
  if (camera.CenterInTable().z() < 0.1) return false;
  const std::optional<Eigen::Vector2d> centre = camera.Project(Eigen::Vector3d::Zero());
  return centre && camera.InImage(*centre);
}

MonocularBounceFinder::MonocularBounceFinder(const CameraModel& camera, const MonocularOptions& options,
                                             const AeroOptions& aero, double frame_rate_hz)
    : camera_(camera), options_(options), aero_(aero), frame_rate_hz_(frame_rate_hz > 0.0 ? frame_rate_hz : 25.0) {
  before_frames_ = std::max(options_.min_before, static_cast<int>(std::lround(options_.before_s * frame_rate_hz_)));
  after_frames_ = std::max(options_.min_after, static_cast<int>(std::lround(options_.after_s * frame_rate_hz_)));
  // Candidates this close are one bounce (the best fit is kept); the next bounce comes later.
  merge_frames_ = static_cast<uint64_t>(std::max(2L, std::lround(0.06 * frame_rate_hz_)));
  gap_frames_ = static_cast<uint64_t>(std::max(3L, std::lround(0.1 * frame_rate_hz_)));
}

void MonocularBounceFinder::AddMark(uint64_t frame, int64_t mid_exposure_ns, const Eigen::Vector2d& pixel,
                                    uint32_t track_id) {
  marks_[frame] = Mark{frame, mid_exposure_ns, pixel, track_id};
}

std::vector<MonocularBounce> MonocularBounceFinder::Update(uint64_t frame) {
  std::vector<MonocularBounce> out;
  const uint64_t keep = static_cast<uint64_t>(before_frames_ + after_frames_ + 8);
  while (!marks_.empty() && marks_.begin()->first + keep < frame) marks_.erase(marks_.begin());
  if (frame + 1 < static_cast<uint64_t>(after_frames_)) return out;
  // The candidate contact just before the mark of frame `split`, now that the after-window is in.
  const uint64_t split = frame + 1 - static_cast<uint64_t>(after_frames_);
  auto publish = [&] {
    out.push_back(pending_->second);
    last_published_split_ = pending_->first;
    pending_.reset();
  };
  if (pending_ && split > pending_->first + merge_frames_) publish();
  const auto first_after = marks_.find(split);
  if (first_after == marks_.end() || first_after == marks_.begin()) return out;
  if (last_published_split_ > 0 && split <= last_published_split_ + gap_frames_) return out;
  std::vector<Mark> before, after;
  for (auto it = marks_.begin(); it != first_after; ++it) {
    if (it->first + static_cast<uint64_t>(before_frames_) >= split) before.push_back(it->second);
  }
  for (auto it = first_after; it != marks_.end() && it->first <= frame; ++it) after.push_back(it->second);
  if (static_cast<int>(before.size()) < options_.min_before || static_cast<int>(after.size()) < options_.min_after ||
      split - before.back().frame > 3) {
    return out;
  }
  // The whole windows first; then, as a hit or a lost mark may end the flight close to the
  // contact, fewer of them, nearest the contact (not below min_before, min_after). Each side is thinned to at most kMaxMarks evenly spread marks, the one next to
  // the contact kept: more says little more at high frame rates and costs time.
  auto thin = [](const std::vector<Mark>& marks, size_t keep, bool from_end) {
    std::vector<Mark> near(from_end ? marks.end() - static_cast<std::ptrdiff_t>(keep) : marks.begin(),
                           from_end ? marks.end() : marks.begin() + static_cast<std::ptrdiff_t>(keep));
    if (near.size() <= kMaxMarks) return near;
    std::vector<Mark> out;
    for (size_t k = 0; k < kMaxMarks; ++k) out.push_back(near[k * (near.size() - 1) / (kMaxMarks - 1)]);
    return out;
  };
  // Window sizes: all, then about a third fewer each time (one fewer in short windows).
  auto sizes = [](size_t n, size_t least) {
    std::vector<size_t> out{n};
    while (out.size() < 4 && out.back() > least) out.push_back(std::max(least, out.back() - std::max<size_t>(1, out.back() / 3)));
    return out;
  };
  std::optional<MonocularBounce> bounce;
  for (size_t nb : sizes(before.size(), static_cast<size_t>(options_.min_before))) {
    if (bounce) break;
    bounce = Fit(thin(before, nb, true), thin(after, after.size(), false));
  }
  const std::vector<size_t> after_sizes = sizes(after.size(), static_cast<size_t>(options_.min_after));
  for (size_t k = 1; k < after_sizes.size() && !bounce; ++k) {
    bounce = Fit(thin(before, before.size(), true), thin(after, after_sizes[k], false));
  }
  if (!bounce) return out;
  if (pending_ && split <= pending_->first + merge_frames_) {
    if (bounce->rms_px < pending_->second.rms_px) pending_ = {split, *bounce};
  } else {
    pending_ = {split, *bounce};
  }
  return out;
}

std::optional<MonocularBounce> MonocularBounceFinder::Fit(const std::vector<Mark>& before,
                                                         const std::vector<Mark>& after) const {
  if (before.empty() || after.empty()) return std::nullopt;
  const int64_t ref_ns = after.front().t_ns;
  auto seconds = [&](int64_t t) { return static_cast<double>(t - ref_ns) * 1e-9; };
  Model model;
  model.camera = &camera_;
  model.aero = &aero_;
  model.options = &options_;
  for (auto it = before.rbegin(); it != before.rend(); ++it) {
    const std::optional<Eigen::Vector2d> n = camera_.Undistort(it->pixel);
    if (!n) return std::nullopt;
    model.before.push_back({seconds(it->t_ns), *n});
  }
  for (const Mark& m : after) {
    const std::optional<Eigen::Vector2d> n = camera_.Undistort(m.pixel);
    if (!n) return std::nullopt;
    model.after.push_back({seconds(m.t_ns), *n});
  }
  const double t0 = model.before.front().t, t1 = model.after.front().t;  // the contact is between
  if (!(t1 > t0)) return std::nullopt;

  // Start: the best contact time of a grid, each solved linearly (twice: the second pass
  // weights the rows by the first's depths).
  std::optional<Params> best;
  double best_rms = 1e18;
  constexpr int kGrid = 8;
  for (int k = 0; k < kGrid; ++k) {
    const double tb = t0 + (k + 0.5) / kGrid * (t1 - t0);
    std::optional<Params> p = model.Linear(tb, std::nullopt);
    if (p) p = model.Linear(tb, p);
    if (!p) continue;
    const double rms = Rms(model.Residuals(*p));
    if (rms < best_rms) {
      best_rms = rms;
      best = p;
    }
  }
  if (!best || best_rms > 5.0 * options_.max_rms_px) return std::nullopt;

  // Gauss-Newton with Levenberg-Marquardt damping, drag included, numeric Jacobian.
  Params p = *best;
  Eigen::VectorXd r = model.Residuals(p);
  double cost = r.squaredNorm();
  const Params step = (Params() << 1e-4, 1e-4, 1e-5, 1e-3, 1e-3, 1e-3, 1e-3, 1e-3, 1e-3).finished();
  Eigen::MatrixXd J(r.size(), kParams);
  auto jacobian = [&] {
    for (int j = 0; j < kParams; ++j) {
      Params q = p;
      q(j) += step(j);
      J.col(j) = (model.Residuals(q) - r) / step(j);
    }
  };
  double lambda = 1e-3;
  for (int iteration = 0; iteration < 20; ++iteration) {
    jacobian();
    const Eigen::Matrix<double, kParams, kParams> A = J.transpose() * J;
    const Params g = J.transpose() * r;
    bool improved = false;
    for (int attempt = 0; attempt < 6 && !improved; ++attempt) {
      Eigen::Matrix<double, kParams, kParams> damped = A;
      damped.diagonal() += lambda * A.diagonal().cwiseMax(1e-9);
      Params q = p - damped.ldlt().solve(g);
      q(2) = std::clamp(q(2), t0 + 1e-4, t1 - 1e-4);
      const Eigen::VectorXd rq = model.Residuals(q);
      if (rq.allFinite() && rq.squaredNorm() < cost) {
        const double gain = cost - rq.squaredNorm();
        p = q, r = rq, cost = rq.squaredNorm();
        lambda = std::max(1e-7, lambda / 3.0);
        improved = true;
        if (gain < 1e-6 * cost + 1e-9) iteration = 1 << 20;  // converged
      } else {
        lambda *= 4.0;
      }
    }
    if (!improved) break;
  }
  jacobian();

  MonocularBounce b;
  b.rms_px = Rms(r);
  b.position = Eigen::Vector3d(p(0), p(1), kBallRadius);
  b.velocity_in = p.segment<3>(3);
  b.velocity_out = p.segment<3>(6);
  b.speed_in_mps = b.velocity_in.head<2>().norm();
  b.speed_out_mps = b.velocity_out.head<2>().norm();
  b.timestamp_ns = ref_ns + static_cast<int64_t>(std::llround(p(2) * 1e9));
  b.track_id = after.front().track_id;
  b.marks_before = static_cast<int>(before.size());
  b.marks_after = static_cast<int>(after.size());

  // A bounce, not a hit, a net ball or a wrong contact time.
  if (!(b.rms_px <= options_.max_rms_px)) return std::nullopt;
  if (std::abs(p(0)) > 0.5 * kTableLength + options_.table_margin_m ||
      std::abs(p(1)) > 0.5 * kTableWidth + options_.table_margin_m) {
    return std::nullopt;
  }
  if (!(b.velocity_in.z() < -0.2 && b.velocity_out.z() > 0.2)) return std::nullopt;
  const double vertical = -b.velocity_out.z() / b.velocity_in.z();
  if (vertical < options_.min_vertical_ratio || vertical > options_.max_vertical_ratio) return std::nullopt;
  if (b.speed_in_mps < 0.3) return std::nullopt;
  const double ratio = b.speed_out_mps / b.speed_in_mps;
  if (ratio < options_.min_speed_ratio || ratio > options_.max_speed_ratio) return std::nullopt;
  const double turn = std::acos(std::clamp(b.velocity_in.head<2>().normalized().dot(b.velocity_out.head<2>().normalized()), -1.0, 1.0));
  if (turn > options_.max_turn_rad) return std::nullopt;
  std::vector<Eigen::Vector3d> positions;
  model.Positions(p, &positions);
  for (const Eigen::Vector3d& x : positions) {
    const bool over_table = std::abs(x.x()) <= 0.5 * kTableLength && std::abs(x.y()) <= 0.5 * kTableWidth;
    if (over_table && x.z() < kBallRadius - 0.015) return std::nullopt;  // through the table
  }

  // Uncertainty: the fit's covariance at the larger of its residual and the noise floor.
  const Eigen::Matrix<double, kParams, kParams> A = J.transpose() * J;
  Eigen::FullPivLU<Eigen::Matrix<double, kParams, kParams>> lu(A);
  if (lu.rank() == kParams) {
    const double sigma = std::max(b.rms_px, options_.pixel_sigma_px);
    const Eigen::Matrix<double, kParams, kParams> cov = sigma * sigma * lu.inverse();
    // The fit's own spread plus the model's error (spin is not modelled).
    const double floor = options_.model_position_sigma_m;
    b.position_sigma_m = Eigen::Vector2d(std::sqrt(std::max(0.0, cov(0, 0)) + floor * floor),
                                         std::sqrt(std::max(0.0, cov(1, 1)) + floor * floor));
    for (int side = 0; side < 2; ++side) {
      const int o = side == 0 ? 3 : 6;
      const Eigen::Vector2d v = p.segment<2>(o);
      const Eigen::Vector2d grad = v.norm() > 1e-9 ? Eigen::Vector2d(v / v.norm()) : Eigen::Vector2d::Zero();
      const double model = options_.model_speed_fraction * v.norm();
      const double var = grad.dot(cov.block<2, 2>(o, o) * grad) + model * model;
      (side == 0 ? b.speed_in_sigma_mps : b.speed_out_sigma_mps) = std::sqrt(std::max(0.0, var));
    }
  } else {
    return std::nullopt;  // not determined
  }
  if (b.position_sigma_m.maxCoeff() > options_.max_position_sigma_m) return std::nullopt;
  return b;
}

}  // namespace ttv::ball
