#include "ball/fusion.h"

#include <algorithm>
#include <cmath>

#include "core/triangulation.h"

namespace ttv::ball {
namespace {

// Camera moved by `shift` (table frame): it sees a point X where the real one sees X - shift.
CameraModel Shifted(const CameraModel& m, const Eigen::Vector3d& shift) {
  CameraModel s = m;
  s.translation_cam_from_table = m.translation_cam_from_table - m.rotation_cam_from_table * shift;
  return s;
}

class Solver {
 public:
  Solver(const FusionOptions& options, std::span<const CameraBalls> cameras)
      : options_(options), cameras_(cameras) {
    triangulation_.pixel_sigma = options.pixel_sigma;
  }

  // Triangulates the chosen candidates (chosen[i] < 0: camera i unused), dropping the worst view
  // while it reprojects beyond the limit.
  std::optional<FusedBall> Solve(std::vector<int> chosen, const Eigen::Vector3d& velocity,
                                 double limit_px) const {
    for (;;) {
      int64_t t_ref = 0;
      int views = 0;
      for (size_t i = 0; i < chosen.size(); ++i) {
        if (chosen[i] < 0) continue;
        const int64_t t = Time(i, chosen[i]);
        t_ref = views == 0 ? t : std::max(t_ref, t);
        ++views;
      }
      if (views < 2) return std::nullopt;
      std::vector<CameraModel> models;
      models.reserve(chosen.size());
      std::vector<ViewObservation> observations;
      std::vector<size_t> index;
      for (size_t i = 0; i < chosen.size(); ++i) {
        if (chosen[i] < 0) continue;
        const double dt = 1e-9 * static_cast<double>(t_ref - Time(i, chosen[i]));
        models.push_back(Shifted(*cameras_[i].camera, velocity * dt));
        index.push_back(i);
      }
      for (size_t k = 0; k < index.size(); ++k) {
        observations.push_back(
            {&models[k], cameras_[index[k]].candidates[static_cast<size_t>(chosen[index[k]])].centre_px});
      }
      const Result<Triangulation> t = Triangulate(triangulation_, observations);
      if (!t.ok()) return std::nullopt;
      const auto worst = std::max_element(t->residuals_px.begin(), t->residuals_px.end());
      if (*worst > limit_px) {
        if (views == 2) return std::nullopt;
        chosen[index[static_cast<size_t>(worst - t->residuals_px.begin())]] = -1;
        continue;
      }
      FusedBall fused;
      fused.timestamp_ns = t_ref;
      fused.position_in_table = t->point_in_table;
      fused.covariance = t->covariance;
      fused.used = chosen;
      fused.num_cameras = views;
      fused.rms_px = t->rms_px;
      return fused;
    }
  }

  // The instant candidate k of camera i shows.
  int64_t Time(size_t i, int k) const {
    return cameras_[i].timestamp_ns - cameras_[i].candidates[static_cast<size_t>(k)].before_end_ns;
  }

  // Better: more cameras, then the lower reprojection error.
  static bool Better(const FusedBall& a, const std::optional<FusedBall>& b) {
    if (!b) return true;
    if (a.num_cameras != b->num_cameras) return a.num_cameras > b->num_cameras;
    return a.rms_px < b->rms_px;
  }

 private:
  const FusionOptions& options_;
  std::span<const CameraBalls> cameras_;
  TriangulationOptions triangulation_;
};

}  // namespace

Status FusionOptions::Check() const {
  TTV_OPTION_GT(pixel_sigma, 0.0);
  TTV_OPTION_GT(max_reprojection_px, 0.0);
  TTV_OPTION_GT(association_gate_px, 0.0);
  TTV_OPTION_GT(prior_gate_px, 0.0);
  TTV_OPTION_GT(max_prior_distance_m, 0.0);
  return Status::Ok();
}

std::optional<FusedBall> FuseBall(const FusionOptions& options, std::span<const CameraBalls> cameras,
                                  const std::optional<MotionPrior>& prior) {
  const size_t n = cameras.size();
  const Solver solver(options, cameras);
  if (prior) {
    // Each camera's candidate nearest the prior's projection at that camera's instant.
    std::vector<int> chosen(n, -1);
    for (size_t i = 0; i < n; ++i) {
      double best = options.prior_gate_px;
      for (size_t k = 0; k < cameras[i].candidates.size(); ++k) {
        const BallCandidate& c = cameras[i].candidates[k];
        const double dt = 1e-9 * static_cast<double>(cameras[i].timestamp_ns - c.before_end_ns - prior->timestamp_ns);
        const std::optional<Eigen::Vector2d> pixel =
            cameras[i].camera->Project(prior->position_in_table + prior->velocity * dt);
        if (!pixel) continue;
        const double d = (c.centre_px - *pixel).norm();
        if (d < best) {
          best = d;
          chosen[i] = static_cast<int>(k);
        }
      }
    }
    if (std::optional<FusedBall> fused = solver.Solve(chosen, prior->velocity, options.max_reprojection_px)) {
      const double dt = 1e-9 * static_cast<double>(fused->timestamp_ns - prior->timestamp_ns);
      const Eigen::Vector3d expected = prior->position_in_table + prior->velocity * dt;
      if ((fused->position_in_table - expected).norm() <= options.max_prior_distance_m) return fused;
    }
  }
  // No prior (or it did not fit): every pair of candidates in two cameras is a hypothesis; each
  // gathers the other cameras' candidates that reproject near it.
  std::optional<FusedBall> best;
  for (size_t i = 0; i < n; ++i) {
    for (size_t j = i + 1; j < n; ++j) {
      for (size_t a = 0; a < cameras[i].candidates.size(); ++a) {
        for (size_t b = 0; b < cameras[j].candidates.size(); ++b) {
          std::vector<int> chosen(n, -1);
          chosen[i] = static_cast<int>(a);
          chosen[j] = static_cast<int>(b);
          const std::optional<FusedBall> pair =
              solver.Solve(chosen, Eigen::Vector3d::Zero(), options.association_gate_px);
          if (!pair) continue;
          for (size_t k = 0; k < n; ++k) {
            if (k == i || k == j) continue;
            const std::optional<Eigen::Vector2d> pixel = cameras[k].camera->Project(pair->position_in_table);
            if (!pixel) continue;
            double nearest = options.association_gate_px;
            for (size_t c = 0; c < cameras[k].candidates.size(); ++c) {
              const double d = (cameras[k].candidates[c].centre_px - *pixel).norm();
              if (d < nearest) {
                nearest = d;
                chosen[k] = static_cast<int>(c);
              }
            }
          }
          // The views were not compensated for time offsets: allow the association gate.
          std::optional<FusedBall> fused =
              solver.Solve(chosen, Eigen::Vector3d::Zero(), options.association_gate_px);
          if (fused && Solver::Better(*fused, best)) best = std::move(fused);
        }
      }
    }
  }
  return best;
}

}  // namespace ttv::ball
