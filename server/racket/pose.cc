#include "racket/pose.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>

#include "core/plane_fit.h"
#include "core/triangulation.h"

namespace ttv::racket {
namespace {

using Eigen::Matrix3d;
using Eigen::Vector2d;
using Eigen::Vector3d;

constexpr double kPi = std::numbers::pi;
constexpr int kParams = 8;  // position 3, rotation 3 (right-multiplied), scale 1, aspect 1

Matrix3d Skew(const Vector3d& v) {
  Matrix3d m;
  m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return m;
}

Matrix3d Exp(const Vector3d& w) {
  const double angle = w.norm();
  if (angle < 1e-12) return Matrix3d::Identity() + Skew(w);
  return Eigen::AngleAxisd(angle, w / angle).toRotationMatrix();
}

// A rotation whose z axis is `normal`.
Matrix3d FrameWithNormal(const Vector3d& normal) {
  const Vector3d z = normal.normalized();
  const Vector3d helper = std::abs(z.z()) < 0.9 ? Vector3d::UnitZ() : Vector3d::UnitX();
  const Vector3d x = (helper - helper.dot(z) * z).normalized();
  Matrix3d r;
  r << x, z.cross(x), z;
  return r;
}

// The point nearest two rays (origin, unit direction), midpoint of the common perpendicular.
std::optional<Vector3d> Midpoint(const Vector3d& o1,
                                 const Vector3d& d1,
                                 const Vector3d& o2,
                                 const Vector3d& d2) {
  const Vector3d w = o1 - o2;
  const double b = d1.dot(d2), d = d1.dot(w), e = d2.dot(w);
  const double denom = 1.0 - b * b;
  if (denom < 1e-9) return std::nullopt;
  const double s = (b * e - d) / denom, t = (e - b * d) / denom;
  if (s <= 0.0 || t <= 0.0) return std::nullopt;
  return 0.5 * (o1 + s * d1 + o2 + t * d2);
}

struct Pose {
  Vector3d p = Vector3d::Zero();
  Matrix3d r = Matrix3d::Identity();
  double s = 1.0;
  double e = 0.0;  // aspect: the semi-axes are s (1 + e) along and s (1 - e) across
};

Pose Apply(const Pose& base, const Eigen::Matrix<double, kParams, 1>& dx) {
  Pose out;
  out.p = base.p + dx.head<3>();
  out.r = base.r * Exp(dx.segment<3>(3));
  out.s = base.s + dx[6];
  out.e = base.e + dx[7];
  return out;
}

struct Motion {
  Vector3d velocity = Vector3d::Zero(), acceleration = Vector3d::Zero(), angular = Vector3d::Zero();
};

struct ViewData {
  size_t index = 0;  // into the views given
  const CameraModel* camera = nullptr;
  Matrix3d rotation;     // cam_from_table
  Vector3d translation;  // cam_from_table
  Vector3d centre;       // optical centre in the table frame
  double focal = 1.0;
  double dt_s = 0.0;             // mid-exposure minus the fit's instant
  std::vector<Vector2d> points;  // ideal normalised coordinates of the edge points
};

class ModelFit {
 public:
  ModelFit(const RacketPoseOptions& o, std::vector<ViewData> views, const Motion& motion)
      : o_(o), views_(std::move(views)), motion_(motion) {
    for (const ViewData& v : views_) count_ += v.points.size();
  }

  size_t count() const { return count_; }
  const std::vector<ViewData>& views() const { return views_; }

  // Sampson distances (pixels) of every edge point to the model's conic in its view.
  void Residuals(const Pose& pose, Eigen::VectorXd* out) const {
    out->resize(static_cast<Eigen::Index>(count_));
    Eigen::Index k = 0;
    const double angular = motion_.angular.norm();
    for (const ViewData& v : views_) {
      const Vector3d p =
          pose.p + motion_.velocity * v.dt_s + 0.5 * motion_.acceleration * v.dt_s * v.dt_s;
      const Matrix3d r =
          angular > 1e-9
              ? Matrix3d(Eigen::AngleAxisd(angular * v.dt_s, motion_.angular / angular) * pose.r)
              : pose.r;
      Matrix3d h;
      h.col(0) = v.rotation * r.col(0) * (pose.s * (1.0 + pose.e) * o_.rubber_semi_along_m);
      h.col(1) = v.rotation * r.col(1) * (pose.s * (1.0 - pose.e) * o_.rubber_semi_across_m);
      h.col(2) = v.rotation * p + v.translation;
      const Eigen::FullPivLU<Matrix3d> lu(h);
      if (!lu.isInvertible()) {
        for (size_t i = 0; i < v.points.size(); ++i) (*out)[k++] = 1e3;
        continue;
      }
      const Matrix3d hinv = lu.inverse();
      const Matrix3d c = hinv.transpose() * Eigen::Vector3d(1.0, 1.0, -1.0).asDiagonal() * hinv;
      for (const Vector2d& m : v.points) {
        const Vector3d mh(m.x(), m.y(), 1.0);
        const Vector3d cm = c * mh;
        const double g = mh.dot(cm);
        const double grad = 2.0 * cm.head<2>().norm();
        (*out)[k++] = grad > 1e-15 ? v.focal * g / grad : 1e3;
      }
    }
  }

  double Cost(const Pose& pose, Eigen::VectorXd* r) const {
    Residuals(pose, r);
    double cost = 0.0;
    for (Eigen::Index i = 0; i < r->size(); ++i) {
      const double a = std::abs((*r)[i]);
      cost += a <= o_.huber_px ? 0.5 * a * a : o_.huber_px * (a - 0.5 * o_.huber_px);
    }
    const double ds = (pose.s - o_.scale_prior) / o_.scale_prior_sigma;
    const double de = (pose.e - o_.aspect_prior) / o_.aspect_prior_sigma;
    return cost + 0.5 * ds * ds + 0.5 * de * de;
  }

  // Levenberg-Marquardt on the Huber cost (IRLS weights); returns the final cost.
  double Refine(Pose* pose, Eigen::Matrix<double, kParams, kParams>* information) const {
    Eigen::VectorXd r0, r1;
    double cost = Cost(*pose, &r0);
    double lambda = 1e-3;
    const Eigen::Index n = static_cast<Eigen::Index>(count_);
    Eigen::MatrixXd jac(n, kParams);
    Eigen::VectorXd w(n);
    for (int iteration = 0; iteration < o_.refine_iterations; ++iteration) {
      for (Eigen::Index i = 0; i < n; ++i) {
        const double a = std::abs(r0[i]);
        w[i] = a <= o_.huber_px ? 1.0 : o_.huber_px / a;
      }
      for (int j = 0; j < kParams; ++j) {
        Eigen::Matrix<double, kParams, 1> dx = Eigen::Matrix<double, kParams, 1>::Zero();
        constexpr double h = 1e-6;  // m for the position, rad for the rotation, 1 for the scale
        dx[j] = h;
        Residuals(Apply(*pose, dx), &r1);
        jac.col(j) = (r1 - r0) / h;
      }
      Eigen::Matrix<double, kParams, kParams> a = jac.transpose() * w.asDiagonal() * jac;
      Eigen::Matrix<double, kParams, 1> b = -(jac.transpose() * (w.array() * r0.array()).matrix());
      a(6, 6) += 1.0 / (o_.scale_prior_sigma * o_.scale_prior_sigma);
      b[6] -= (pose->s - o_.scale_prior) / (o_.scale_prior_sigma * o_.scale_prior_sigma);
      a(7, 7) += 1.0 / (o_.aspect_prior_sigma * o_.aspect_prior_sigma);
      b[7] -= (pose->e - o_.aspect_prior) / (o_.aspect_prior_sigma * o_.aspect_prior_sigma);
      *information = a;
      bool improved = false;
      for (int attempt = 0; attempt < 6; ++attempt) {
        Eigen::Matrix<double, kParams, kParams> damped = a;
        damped.diagonal() *= 1.0 + lambda;
        const Eigen::Matrix<double, kParams, 1> dx = damped.ldlt().solve(b);
        if (!dx.allFinite()) break;
        const Pose trial = Apply(*pose, dx);
        const double c = Cost(trial, &r1);
        if (c < cost) {
          const bool small = dx.head<3>().norm() < 1e-7 && dx.segment<3>(3).norm() < 1e-6;
          *pose = trial;
          cost = c;
          r0 = r1;
          lambda = std::max(1e-7, lambda / 3.0);
          improved = true;
          if (small) return cost;
          break;
        }
        lambda *= 5.0;
      }
      if (!improved) break;
    }
    return cost;
  }

 private:
  const RacketPoseOptions& o_;
  std::vector<ViewData> views_;
  Motion motion_;
  size_t count_ = 0;
};

// Fraction of samples along the handle segment (from the centre, beyond the rim along
// -`axis`) that look like the handle or the hand: foreground, warm, not red.
double HandleEvidence(const RacketPoseOptions& o,
                      std::span<const RacketView> views,
                      const Vector3d& centre,
                      const Vector3d& axis,
                      const Vector3d& across) {
  int samples = 0, hits = 0;
  for (const RacketView& view : views) {
    if (view.image == nullptr || view.detector == nullptr) continue;
    const CameraModel& m = *view.camera;
    for (int i = 0; i < 8; ++i) {
      const double along = o.handle_from_m + (o.handle_to_m - o.handle_from_m) * i / 7.0;
      for (const double side : {-0.006, 0.0, 0.006}) {
        const std::optional<Vector2d> px = m.Project(centre - along * axis + side * across);
        if (!px || !m.InImage(*px)) continue;
        const int x = static_cast<int>(std::lround(px->x())),
                  y = static_cast<int>(std::lround(px->y()));
        ++samples;
        if (!view.detector->Foreground(*view.image, x, y)) continue;
        const std::array<int, 3> c = SampleBgr(*view.image, view.format, x, y);
        const int hi = std::max({c[0], c[1], c[2]}), lo = std::min({c[0], c[1], c[2]});
        if (hi < 30 || hi == lo || hi != c[2]) continue;
        const double hue = 60.0 * (c[1] - c[0]) / (hi - lo);
        const double sat = static_cast<double>(hi - lo) / hi;
        if (hue >= o.handle_hue_min_deg && hue <= o.handle_hue_max_deg &&
            sat >= o.handle_saturation_min)
          ++hits;
      }
    }
  }
  return samples > 0 ? static_cast<double>(hits) / samples : 0.0;
}

}  // namespace

Status RacketPoseOptions::Check() const {
  TTV_OPTION_GT(rubber_semi_along_m, 0.0);
  TTV_OPTION_GT(rubber_semi_across_m, 0.0);
  TTV_OPTION_GT(size_min_m, 0.0);
  TTV_OPTION_GT(size_max_m, size_min_m);
  TTV_OPTION_GT(ransac_threshold_px, 0.0);
  TTV_OPTION_GE(min_pairs, 4);
  TTV_OPTION_GE(min_edge_points, 6);
  TTV_OPTION_GE(refine_iterations, 1);
  TTV_OPTION_GT(huber_px, 0.0);
  TTV_OPTION_GT(scale_prior_sigma, 0.0);
  TTV_OPTION_GT(pixel_sigma, 0.0);
  TTV_OPTION_GT(max_rms_px, 0.0);
  TTV_OPTION_GT(max_scale_error, 0.0);
  TTV_OPTION_GT(aspect_prior_sigma, 0.0);
  TTV_OPTION_GT(max_aspect_error, 0.0);
  TTV_OPTION_GT(scale_prior, 0.0);
  TTV_OPTION_GT(aspect_prior, -1.0);
  TTV_OPTION_LT(aspect_prior, 1.0);
  TTV_OPTION_GE(shape_min_poses, 1);
  TTV_OPTION_GT(shape_max_rms_px, 0.0);
  TTV_OPTION_GT(shape_max_speed_mps, 0.0);
  TTV_OPTION_GE(shape_memory, 1);
  TTV_OPTION_GE(paper_fallback_min_inliers, 4);
  TTV_OPTION_GT(paper_fallback_max_jump_m, 0.0);
  TTV_OPTION_GT(paper_fallback_max_jump_deg, 0.0);
  TTV_OPTION_GT(paper_fallback_sigma_m, 0.0);
  TTV_OPTION_GT(paper_fallback_sigma_deg, 0.0);
  TTV_OPTION_GT(paper_fallback_confidence, 0.f);
  TTV_OPTION_LE(paper_fallback_confidence, 1.f);
  TTV_OPTION_GE(min_coverage, 0.0);
  TTV_OPTION_LE(min_coverage, 1.0);
  TTV_OPTION_GT(handle_to_m, handle_from_m);
  TTV_OPTION_GE(handle_margin, 0.0);
  TTV_OPTION_GT(black_confidence, 0.0);
  TTV_OPTION_LE(black_confidence, 1.0);
  return Status::Ok();
}

PaperMatch MatchPaper(const RacketPoseOptions& o,
                      const RacketView& first,
                      const RacketView& second,
                      const Vector3d& centre) {
  PaperMatch match;
  const CameraModel& left = *first.camera;
  const CameraModel& right = *second.camera;
  // X_right = r X_left + t; the essential matrix maps a left ideal point to its epipolar line.
  const Matrix3d r = right.rotation_cam_from_table * left.rotation_cam_from_table.transpose();
  const Vector3d t = right.translation_cam_from_table - r * left.translation_cam_from_table;
  const Matrix3d essential = Skew(t) * r;
  const Vector3d left_centre = left.CenterInTable(), right_centre = right.CenterInTable();

  std::vector<Vector3d> outline;  // right outline, ideal normalised (homogeneous)
  std::vector<Vector2d> outline_px;
  for (const Eigen::Vector2f& p : second.detection->contour) {
    const std::optional<Vector2d> u = right.Undistort(p.cast<double>());
    if (!u) continue;
    outline.emplace_back(u->x(), u->y(), 1.0);
    outline_px.push_back(p.cast<double>());
  }
  if (outline.size() < 6) return match;
  const double mean_size = 0.5 * (o.rubber_semi_along_m + o.rubber_semi_across_m);
  std::vector<cv::Point2f> from, to;
  std::vector<Vector3d> points;
  match.feature_points = static_cast<int>(first.detection->feature_points.size());
  for (const Vector2d& f : first.detection->feature_points) {
    const std::optional<Vector2d> u = left.Undistort(f);
    const std::optional<Vector3d> ray_left = left.RayInTable(f);
    if (!u || !ray_left) continue;
    const Vector3d line = essential * Vector3d(u->x(), u->y(), 1.0);
    double best_cost = 1e9;
    Vector2d best_px;
    Vector3d best_point;
    for (size_t i = 0; i < outline.size(); ++i) {
      const size_t j = (i + 1) % outline.size();
      const double si = line.dot(outline[i]), sj = line.dot(outline[j]);
      if (!(si * sj < 0.0)) continue;
      const double alpha = si / (si - sj);
      const Vector2d q = outline_px[i] + alpha * (outline_px[j] - outline_px[i]);
      const std::optional<Vector3d> ray_right = right.RayInTable(q);
      if (!ray_right) continue;
      const std::optional<Vector3d> p =
          Midpoint(left_centre, *ray_left, right_centre, *ray_right);  // eqs. (8)-(9)
      if (!p) continue;
      const double d = (*p - centre).norm();
      if (d < o.size_min_m || d > o.size_max_m) continue;  // eq. (10)
      const double cost = std::abs(d - mean_size);
      if (cost < best_cost) {
        best_cost = cost;
        best_px = q;
        best_point = *p;
      }
    }
    if (best_cost > 1e8) continue;
    const std::optional<Vector2d> a = left.UndistortPixel(f), b = right.UndistortPixel(best_px);
    if (!a || !b) continue;
    from.emplace_back(static_cast<float>(a->x()), static_cast<float>(a->y()));
    to.emplace_back(static_cast<float>(b->x()), static_cast<float>(b->y()));
    points.push_back(best_point);
  }
  match.pairs = static_cast<int>(points.size());
  if (match.pairs < std::max(4, o.min_pairs)) return match;
  std::vector<uchar> inlier;
  const cv::Mat h =
      cv::findHomography(from, to, cv::RANSAC, o.ransac_threshold_px, inlier, 2000, 0.995);
  if (h.empty()) return match;
  std::vector<Vector3d> kept;
  for (size_t i = 0; i < points.size(); ++i) {
    if (inlier[i] != 0) kept.push_back(points[i]);
  }
  match.inliers = static_cast<int>(kept.size());
  if (match.inliers < 4) return match;
  const std::optional<PlaneFit> plane = FitPlane(kept);
  if (!plane) return match;
  Vector3d normal = plane->normal;
  if (normal.dot(left_centre - plane->centroid) < 0.0) normal = -normal;  // out of the red face
  match.normal = normal;
  match.position = centre - (centre - plane->centroid).dot(normal) * normal;
  match.ok = true;
  return match;
}

// The paper's pose when the model fit was rejected (RacketPoseOptions::paper_fallback).
std::optional<RacketPoseEstimate> PaperFallback(const RacketPoseOptions& o,
                                                const PaperMatch& paper,
                                                std::span<const RacketView> views,
                                                size_t first,
                                                size_t second,
                                                const std::optional<RacketPrior>& prior,
                                                bool black,
                                                int64_t t_ref) {
  if (!o.paper_fallback || !paper.ok || black) return std::nullopt;
  if (prior) {
    if (paper.inliers < o.paper_fallback_min_inliers) return std::nullopt;
    if ((paper.position - prior->position).norm() > o.paper_fallback_max_jump_m) return std::nullopt;
    const double cos_angle = std::clamp(paper.normal.dot(prior->normal.normalized()), -1.0, 1.0);
    if (std::acos(cos_angle) > o.paper_fallback_max_jump_deg * kPi / 180.0) return std::nullopt;
  } else if (paper.inliers < 2 * o.paper_fallback_min_inliers) {
    return std::nullopt;
  }
  RacketPoseEstimate e;
  e.paper = paper;
  e.method = RacketPoseMethod::kPaperMatching;
  e.timestamp_ns = t_ref;
  e.position = paper.position;
  e.normal = paper.normal;
  e.axis = FrameWithNormal(paper.normal).col(0);
  e.position_covariance = Eigen::Matrix3d::Identity() * (o.paper_fallback_sigma_m * o.paper_fallback_sigma_m);
  e.normal_sigma_rad = o.paper_fallback_sigma_deg * kPi / 180.0;
  e.num_cameras = 2;
  e.edge_points = paper.inliers;
  e.used.assign(views.size(), false);
  e.used[first] = e.used[second] = true;
  e.confidence = o.paper_fallback_confidence;
  return e;
}

std::optional<RacketPoseEstimate> EstimateRacketPose(const RacketPoseOptions& o,
                                                     std::span<const RacketView> views,
                                                     const std::optional<RacketPrior>& prior,
                                                     bool black) {
  // Views with enough of an outline.
  std::vector<size_t> usable;
  for (size_t i = 0; i < views.size(); ++i) {
    const RacketView& v = views[i];
    if (v.camera != nullptr && v.detection != nullptr &&
        static_cast<int>(v.detection->edge_points.size()) >= o.min_edge_points) {
      usable.push_back(i);
    }
  }
  if (usable.size() < 2) return std::nullopt;
  int64_t t_ref = views[usable[0]].timestamp_ns;
  for (size_t i : usable) t_ref = std::max(t_ref, views[i].timestamp_ns);

  // The centre: the ellipses' centres triangulated.
  std::vector<ViewObservation> centres;
  for (size_t i : usable) centres.push_back({views[i].camera, views[i].detection->centre_px});
  TriangulationOptions topt;
  const Result<Triangulation> centre = Triangulate(topt, centres);
  if (!centre.ok()) return std::nullopt;

  // The paper's matching on the two views with the most edge points.
  std::vector<size_t> order = usable;
  std::sort(order.begin(), order.end(), [&](size_t a, size_t b) {
    return views[a].detection->edge_points.size() > views[b].detection->edge_points.size();
  });
  RacketPoseEstimate estimate;
  estimate.paper = MatchPaper(o, views[order[0]], views[order[1]], centre->point_in_table);

  Motion motion;
  if (prior) {
    motion.velocity = prior->velocity;
    motion.acceleration = prior->acceleration;
    motion.angular = prior->angular_velocity;
  }
  std::vector<ViewData> data;
  for (size_t i : usable) {
    const RacketView& v = views[i];
    ViewData d;
    d.index = i;
    d.camera = v.camera;
    d.rotation = v.camera->rotation_cam_from_table;
    d.translation = v.camera->translation_cam_from_table;
    d.centre = v.camera->CenterInTable();
    d.focal = 0.5 * (v.camera->fx + v.camera->fy);
    d.dt_s = 1e-9 * static_cast<double>(v.timestamp_ns - t_ref) - 0.5 * v.exposure_s;
    for (const Vector2d& p : v.detection->edge_points) {
      if (const std::optional<Vector2d> u = v.camera->Undistort(p)) d.points.push_back(*u);
    }
    data.push_back(std::move(d));
  }
  const ModelFit fit(o, std::move(data), motion);

  // Start: the paper's pose, else the prior, else the centre facing the cameras.
  Pose start;
  start.s = o.scale_prior;
  start.e = o.aspect_prior;
  std::optional<Vector3d> start_axis;
  if (estimate.paper.ok) {
    start.p = estimate.paper.position;
    start.r = FrameWithNormal(estimate.paper.normal);
  } else if (prior && (prior->position - centre->point_in_table).norm() < 0.1) {
    start.p = prior->position;
    start.r = FrameWithNormal(prior->normal);
  } else {
    Vector3d towards = Vector3d::Zero();
    for (const ViewData& d : fit.views())
      towards += (d.centre - centre->point_in_table).normalized();
    start.p = centre->point_in_table;
    start.r = FrameWithNormal(towards);
  }
  if (prior && prior->tip && (prior->position - start.p).norm() < 0.1) {
    const Vector3d n = start.r.col(2);
    const Vector3d x = *prior->tip - prior->tip->dot(n) * n;
    if (x.norm() > 0.3) start_axis = x.normalized();
  }
  Eigen::VectorXd residuals;
  if (start_axis) {
    // The track's axis, unless the outline prefers the blade turned by 90 degrees: a fit that
    // once took the axes for each other must not hand that on to every later frame.
    const Vector3d n = start.r.col(2);
    start.r << *start_axis, n.cross(*start_axis), n;
    Pose turned = start;
    turned.r = start.r * Eigen::AngleAxisd(kPi / 2.0, Vector3d::UnitZ()).toRotationMatrix();
    if (fit.Cost(turned, &residuals) < fit.Cost(start, &residuals)) start = turned;
  } else {
    // Coarse search of the in-plane angle (the model's ellipse is symmetric under 180 degrees).
    const Matrix3d base = start.r;
    double best = 1e300;
    for (int k = 0; k < 12; ++k) {
      Pose trial = start;
      trial.r = base * Eigen::AngleAxisd(kPi * k / 12.0, Vector3d::UnitZ()).toRotationMatrix();
      const double c = fit.Cost(trial, &residuals);
      if (c < best) {
        best = c;
        start = trial;
      }
    }
  }
  Pose pose = start;
  Eigen::Matrix<double, kParams, kParams> information =
      Eigen::Matrix<double, kParams, kParams>::Identity();
  if (o.refine) fit.Refine(&pose, &information);
  fit.Residuals(pose, &residuals);
  double sum2 = 0.0;
  int inliers = 0;
  for (Eigen::Index i = 0; i < residuals.size(); ++i) {
    if (std::abs(residuals[i]) <= 3.0 * o.huber_px) {
      sum2 += residuals[i] * residuals[i];
      ++inliers;
    }
  }
  const size_t first = order[0], second = order[1];
  auto fallback = [&]() { return PaperFallback(o, estimate.paper, views, first, second, prior, black, t_ref); };
  if (inliers < o.min_edge_points * 2 || inliers < 0.5 * static_cast<double>(residuals.size()))
    return fallback();
  estimate.rms_px = std::sqrt(sum2 / inliers);
  if (estimate.rms_px > o.max_rms_px) return fallback();
  if (std::abs(pose.s - 1.0) > o.max_scale_error) return fallback();
  if (std::abs(pose.e) > o.max_aspect_error) return fallback();

  // Coverage: the share of the rim (16 sectors of the model's ellipse) that each view's inlier
  // edge points support. A view whose outline is mostly an occluder's (the player's body in
  // front of the blade) does not hold the pose; without it the others are fitted again.
  std::vector<RacketView> covered;
  {
    Eigen::Index k = 0;
    const Vector3d n = pose.r.col(2), x = pose.r.col(0), y = pose.r.col(1);
    for (const ViewData& d : fit.views()) {
      std::array<bool, 16> sectors{};
      for (const Vector2d& m : d.points) {
        const double r = residuals[k++];
        if (std::abs(r) > 3.0 * o.huber_px) continue;
        const Vector3d ray = d.rotation.transpose() * Vector3d(m.x(), m.y(), 1.0);
        const double denom = ray.dot(n);
        if (std::abs(denom) < 1e-9) continue;
        const Vector3d q = d.centre + ((pose.p - d.centre).dot(n) / denom) * ray - pose.p;
        const double angle = std::atan2(q.dot(y) / o.rubber_semi_across_m, q.dot(x) / o.rubber_semi_along_m);
        sectors[static_cast<size_t>(std::clamp((angle + kPi) / (2.0 * kPi) * 16.0, 0.0, 15.0))] = true;
      }
      if (std::count(sectors.begin(), sectors.end(), true) >= o.min_coverage * 16.0) covered.push_back(views[d.index]);
    }
  }
  if (covered.size() < usable.size()) {
    if (covered.size() < 2) return std::nullopt;
    std::optional<RacketPoseEstimate> again = EstimateRacketPose(o, covered, prior, black);
    if (!again) return std::nullopt;
    std::vector<bool> used(views.size(), false);
    for (size_t i = 0, j = 0; i < views.size() && j < covered.size(); ++i) {
      if (views[i].detection == covered[j].detection) {
        used[i] = again->used[j];
        ++j;
      }
    }
    again->used = std::move(used);
    return again;
  }

  // Out of the red face: towards the cameras that see it.
  int facing = 0;
    for (const ViewData& d : fit.views()) facing += pose.r.col(2).dot(d.centre - pose.p) > 0.0 ? 1 : -1;
  if (black) facing = -facing;  // the black side faces them
  if (facing < 0) pose.r = pose.r * Eigen::Vector3d(1.0, -1.0, -1.0).asDiagonal();

  // Which end holds the handle.
  Vector3d axis = pose.r.col(0);
  bool tip_known = false;
  if (o.find_handle) {
    const double plus = HandleEvidence(o, views, pose.p, axis, pose.r.col(1));
    const double minus = HandleEvidence(o, views, pose.p, -axis, pose.r.col(1));
    if (std::abs(plus - minus) >= o.handle_margin) {
      tip_known = true;
      if (minus > plus) axis = -axis;
    }
  }
  if (!tip_known && prior && prior->tip && (prior->position - pose.p).norm() < 0.1) {
    tip_known = true;
    if (axis.dot(*prior->tip) < 0.0) axis = -axis;
  }

  estimate.timestamp_ns = t_ref;
  estimate.position = pose.p;
  estimate.normal = pose.r.col(2);
  estimate.axis = axis;
  estimate.tip_known = tip_known;
  estimate.scale = pose.s;
  estimate.aspect = pose.e;
  const double sigma = std::max(o.pixel_sigma, estimate.rms_px);
  const Eigen::Matrix<double, kParams, kParams> covariance = information.inverse() * sigma * sigma;
  estimate.position_covariance = covariance.topLeftCorner<3, 3>();
  estimate.normal_sigma_rad =
      std::sqrt(std::max(1e-12, 0.5 * (covariance(3, 3) + covariance(4, 4))));
  estimate.num_cameras = static_cast<int>(usable.size());
  estimate.edge_points = inliers;
  estimate.used.assign(views.size(), false);
  for (size_t i : usable) estimate.used[i] = true;
  const double quality = std::exp(-std::pow(estimate.rms_px / o.max_rms_px, 2));
  estimate.confidence =
      static_cast<float>(quality * (tip_known ? 1.0 : 0.85) * (black ? o.black_confidence : 1.0));
  estimate.black = black;
  return estimate;
}

void RacketShapeLearner::Add(const RacketPoseEstimate& e, double speed_mps) {
  if (!options_.learn_shape || e.method != RacketPoseMethod::kModelFit || e.black || e.num_cameras < 2) return;
  if (e.rms_px > options_.shape_max_rms_px || !(speed_mps <= options_.shape_max_speed_mps)) return;
  const size_t memory = static_cast<size_t>(std::max(1, options_.shape_memory));
  if (scales_.size() < memory) {
    scales_.push_back(e.scale);
    aspects_.push_back(e.aspect);
  } else {
    scales_[static_cast<size_t>(poses_) % memory] = e.scale;
    aspects_[static_cast<size_t>(poses_) % memory] = e.aspect;
  }
  ++poses_;
  // The medians, not the means: a fit that took the blade's axes for each other (its aspect
  // near -0.2, the same outline turned by 90 degrees) must not pull the prior towards a round
  // blade, where the next fits would turn the tip more easily.
  const auto median = [this](const std::vector<double>& values) {
    scratch_.assign(values.begin(), values.end());  // no allocation once the memory is full
    auto mid = scratch_.begin() + static_cast<std::ptrdiff_t>(scratch_.size() / 2);
    std::nth_element(scratch_.begin(), mid, scratch_.end());
    return *mid;
  };
  scale_ = median(scales_);
  aspect_ = median(aspects_);
}

RacketPoseOptions RacketShapeLearner::Apply(const RacketPoseOptions& options) const {
  RacketPoseOptions out = options;
  if (!learnt()) return out;
  out.scale_prior = scale_;
  out.aspect_prior = aspect_;
  return out;
}

}  // namespace ttv::racket
