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

}  // namespace ttv::ball
