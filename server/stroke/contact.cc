#include "stroke/contact.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <numbers>

namespace ttv::stroke {
namespace {

constexpr double kDeg = 180.0 / std::numbers::pi;

}  // namespace

ContactQuantities ContactFromMotion(const Eigen::Vector3d& velocity,
                                    const Eigen::Vector3d& normal,
                                    const Eigen::Vector3d& normal_rate) {
  ContactQuantities q;
  q.velocity = velocity;
  q.normal = normal.norm() > 1e-12 ? normal.normalized() : Eigen::Vector3d::UnitX();
  q.speed_mps = velocity.norm();
  q.forward_mps = velocity.x();
  q.lateral_mps = velocity.y();
  q.vertical_mps = velocity.z();
  q.direction_azimuth_deg = std::atan2(velocity.y(), velocity.x()) * kDeg;
  q.direction_elevation_deg = q.speed_mps > 1e-12 ? std::asin(std::clamp(velocity.z() / q.speed_mps, -1.0, 1.0)) * kDeg : 0.0;
  q.face_angle_deg = std::asin(std::clamp(q.normal.z(), -1.0, 1.0)) * kDeg;
  q.face_azimuth_deg = std::atan2(q.normal.y(), q.normal.x()) * kDeg;
  // The part of the rate that turns the normal (perpendicular to it).
  const Eigen::Vector3d turning = normal_rate - normal_rate.dot(q.normal) * q.normal;
  q.face_turn_rate_dps = turning.norm() * kDeg;
  if (q.speed_mps > 1e-12) q.roll_rate_dps = q.normal.cross(turning).dot(velocity / q.speed_mps) * kDeg;
  return q;
}

std::optional<ContactQuantities> MeasureContact(const ContactOptions& options,
                                                std::span<const PoseSample> poses,
                                                int64_t t_ns) {
  const double half_ns = options.half_width_s * 1e9;
  std::vector<const PoseSample*> near;
  for (const PoseSample& p : poses) {
    if (std::abs(static_cast<double>(p.timestamp_ns - t_ns)) <= half_ns) near.push_back(&p);
  }
  if (static_cast<int>(near.size()) < std::max(3, options.min_poses)) return std::nullopt;
  // Least squares of a + b tau + c tau^2 (tau in s from the instant), for positions and normals.
  Eigen::MatrixXd a(static_cast<Eigen::Index>(near.size()), 3);
  Eigen::MatrixXd y(static_cast<Eigen::Index>(near.size()), 6);
  for (size_t i = 0; i < near.size(); ++i) {
    const double tau = 1e-9 * static_cast<double>(near[i]->timestamp_ns - t_ns);
    const Eigen::Index r = static_cast<Eigen::Index>(i);
    a.row(r) << 1.0, tau, tau * tau;
    y.row(r).head<3>() = near[i]->position.transpose();
    y.row(r).tail<3>() = near[i]->normal.transpose();
  }
  const Eigen::MatrixXd coefficients = a.colPivHouseholderQr().solve(y);  // 3 x 6
  const Eigen::Vector3d velocity = coefficients.row(1).head<3>().transpose();
  const Eigen::Vector3d normal = coefficients.row(0).tail<3>().transpose();
  if (normal.norm() < 1e-6 || !velocity.allFinite()) return std::nullopt;
  const Eigen::Vector3d normal_rate = coefficients.row(1).tail<3>().transpose() / normal.norm();
  return ContactFromMotion(velocity, normal, normal_rate);
}

int DefinedStrokeType(const ContactOptions& options, const Eigen::Vector3d& velocity) {
  const double speed = velocity.norm();
  if (speed <= 1e-12) return 0;
  const Eigen::Vector3d d = velocity / speed;
  if (std::abs(d.y()) >= std::max(std::abs(d.x()), std::abs(d.z()))) return d.y() > 0.0 ? 2 : 3;
  if (d.x() <= 0.0) return 0;
  const double elevation = std::atan2(d.z(), d.x()) * kDeg;
  if (elevation >= options.top_min_elevation_deg) return 4;
  if (elevation <= options.back_max_elevation_deg) return 5;
  return 1;
}

std::array<float, kContactFeatures> ContactFeatures(const ContactQuantities& q) {
  const Eigen::Vector3d d = q.speed_mps > 1e-12 ? Eigen::Vector3d(q.velocity / q.speed_mps) : Eigen::Vector3d::Zero();
  // The rule's own axes: the elevation in the forward-vertical plane and how far the lateral
  // part leads the others, so that the definitions' boundaries are thresholds on one input each.
  const double elevation = std::atan2(d.z(), std::max(1e-6, d.x()));
  const double lateral_lead = std::abs(d.y()) - std::max(std::abs(d.x()), std::abs(d.z()));
  return {static_cast<float>(d.x()),        static_cast<float>(d.y()),        static_cast<float>(d.z()),
          static_cast<float>(q.speed_mps),  static_cast<float>(q.normal.x()), static_cast<float>(q.normal.y()),
          static_cast<float>(q.normal.z()), static_cast<float>(q.face_turn_rate_dps / kDeg),
          static_cast<float>(elevation),    static_cast<float>(lateral_lead)};
}

}  // namespace ttv::stroke
