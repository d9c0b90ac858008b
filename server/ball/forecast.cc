#include "ball/forecast.h"

#include <algorithm>
#include <cmath>

namespace ttv::ball {

Status ForecastOptions::Check() const {
  TTV_OPTION_GT(path_step_s, 0.0);
  TTV_OPTION_LE(path_step_s, 0.1);
  TTV_OPTION_GE(path_horizon_s, 0.5);
  TTV_OPTION_LE(path_horizon_s, 10.0);
  TTV_OPTION_GE(hitting_plane_horizon_s, 0.0);
  TTV_OPTION_LE(hitting_plane_horizon_s, 10.0);
  TTV_OPTION_GE(bounce_horizon_s, 0.0);
  TTV_OPTION_LE(bounce_horizon_s, 10.0);
  if (!std::isfinite(hitting_plane_x)) {
    return Status::BadField("hitting_plane_x", "must be a finite number");
  }
  // Beyond the robot's end of the table (x = 1.37 m) and no farther than a robot reaches.
  TTV_OPTION_GE(hitting_plane_x, -5.0);
  TTV_OPTION_LE(hitting_plane_x, 5.0);
  return Status::Ok();
}

namespace {

int64_t ToNs(double seconds) { return static_cast<int64_t>(std::llround(seconds * 1e9)); }

bool TowardsPlane(double plane_x, double vx) {
  return plane_x > 0.0 ? vx > 0.0 : plane_x < 0.0 ? vx < 0.0 : vx != 0.0;
}

}  // namespace

BallForecast ForecastFlight(const FlightModel& model,
                            const ForecastOptions& options,
                            const BallState& start,
                            int64_t timestamp_ns) {
  BallForecast forecast;
  forecast.timestamp_ns = timestamp_ns;
  forecast.bounce_model = model.bounce_model;
  const double step = options.path_step_s;
  const double floor_z = kBallRadius - kTableHeight;
  const double plane = options.hitting_plane_x;
  const int path_points = static_cast<int>(std::ceil(options.path_horizon_s / step - 1e-9));
  const int bounce_steps = static_cast<int>(std::ceil(options.bounce_horizon_s / step - 1e-9));
  const int plane_steps =
      static_cast<int>(std::ceil(options.hitting_plane_horizon_s / step - 1e-9));
  forecast.path.reserve(static_cast<size_t>(path_points));

  BallState s = start;
  bool resting = false;
  for (int k = 1;; ++k) {
    const bool want_bounce = !forecast.next_bounce && k <= bounce_steps && !resting;
    const bool want_plane = !forecast.hitting_plane && k <= plane_steps && !resting;
    if (k > path_points && !want_bounce && !want_plane) break;
    const double t0 = (k - 1) * step;
    BallState e = s;
    if (!resting) {
      const PropagateResult moved = Propagate(model, s, step, 1);
      e = moved.state;
      if (moved.bounce_dt_s && !forecast.next_bounce && k <= bounce_steps) {
        forecast.next_bounce =
            TimedPosition{timestamp_ns + ToNs(t0 + *moved.bounce_dt_s), moved.at_bounce.position};
      }
      if (want_plane && (s.position.x() - plane) * (e.position.x() - plane) <= 0.0 &&
          s.position.x() != plane && TowardsPlane(plane, e.velocity.x())) {
        // Newton on x(tc) = plane from the step's start.
        double tc = step * (plane - s.position.x()) / (e.position.x() - s.position.x());
        BallState at = Propagate(model, s, tc, 1).state;
        for (int i = 0; i < 3 && std::abs(at.velocity.x()) > 1e-6; ++i) {
          tc = std::clamp(tc - (at.position.x() - plane) / at.velocity.x(), 0.0, step);
          at = Propagate(model, s, tc, 1).state;
        }
        forecast.hitting_plane =
            HitPlaneForecast{plane, timestamp_ns + ToNs(t0 + tc), at.position, at.velocity};
      }
      if (e.position.z() < floor_z) {
        const double f = (s.position.z() - floor_z) / (s.position.z() - e.position.z());
        e.position = s.position + std::clamp(f, 0.0, 1.0) * (e.position - s.position);
        e.position.z() = floor_z;
        e.velocity.setZero();
        e.spin.setZero();
        resting = true;
      }
    }
    if (k <= path_points) forecast.path.push_back({timestamp_ns + ToNs(k * step), e.position});
    s = e;
  }
  return forecast;
}

void ForecastCovariance(const FlightModel& model,
                        const ForecastOptions& options,
                        const BallState& start,
                        const ForecastUncertainty& uncertainty,
                        BallForecast* forecast) {
  if (!forecast->next_bounce && !forecast->hitting_plane) return;
  ForecastOptions only_events = options;
  only_events.path_horizon_s = 0.0;
  // The bounce's (x, y, t) and the crossing's (y, z, t), each relative to the nominal.
  using Vector3 = Eigen::Vector3d;
  Eigen::Matrix<double, 3, 9> bounce_jacobian = Eigen::Matrix<double, 3, 9>::Zero();
  Eigen::Matrix<double, 3, 9> plane_jacobian = Eigen::Matrix<double, 3, 9>::Zero();
  const double steps[3] = {1e-4, 1e-3, 1.0};  // m, m/s, rad/s
  for (int k = 0; k < 9; ++k) {
    BallState moved = start;
    Eigen::Vector3d& part = k < 3 ? moved.position : k < 6 ? moved.velocity : moved.spin;
    const double step = steps[k / 3];
    part[k % 3] += step;
    const BallForecast other = ForecastFlight(model, only_events, moved, forecast->timestamp_ns);
    if (forecast->next_bounce && other.next_bounce) {
      const TimedPosition& a = *forecast->next_bounce;
      const TimedPosition& b = *other.next_bounce;
      bounce_jacobian.col(k) =
          Vector3(b.position.x() - a.position.x(), b.position.y() - a.position.y(),
                  static_cast<double>(b.timestamp_ns - a.timestamp_ns) * 1e-9) /
          step;
    }
    if (forecast->hitting_plane && other.hitting_plane) {
      const HitPlaneForecast& a = *forecast->hitting_plane;
      const HitPlaneForecast& b = *other.hitting_plane;
      plane_jacobian.col(k) =
          Vector3(b.position.y() - a.position.y(), b.position.z() - a.position.z(),
                  static_cast<double>(b.timestamp_ns - a.timestamp_ns) * 1e-9) /
          step;
    }
  }
  const Eigen::Matrix<double, 9, 9>& p = uncertainty.state_covariance;
  const double a = uncertainty.model_acceleration_sigma;
  // The model's error after `t` s: 0.5 a t^2 on each coordinate, and in time that error across
  // the event's surface over the speed through it (vertical for a bounce, along x for the plane).
  const auto model_error = [a](double t, double speed_through) {
    const double sigma = 0.5 * a * t * t;
    const double speed = std::max(std::abs(speed_through), 0.5);
    Eigen::Matrix3d m = Eigen::Matrix3d::Identity() * sigma * sigma;
    m(2, 2) = (sigma / speed) * (sigma / speed);
    return m;
  };
  if (forecast->next_bounce) {
    const double t = static_cast<double>(forecast->next_bounce->timestamp_ns -
                                         forecast->timestamp_ns) * 1e-9;
    const BallState at = Propagate(model, start, std::max(t - 1e-4, 0.0), 0).state;
    forecast->next_bounce_covariance = bounce_jacobian * p * bounce_jacobian.transpose() +
                                       model_error(t, at.velocity.z());
  }
  if (forecast->hitting_plane) {
    const double t = static_cast<double>(forecast->hitting_plane->timestamp_ns -
                                         forecast->timestamp_ns) * 1e-9;
    forecast->hitting_plane->covariance = plane_jacobian * p * plane_jacobian.transpose() +
                                          model_error(t, forecast->hitting_plane->velocity.x());
  }
}

}  // namespace ttv::ball
