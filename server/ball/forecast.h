// The predicted future of a tracked ball (ttvision.v1.BallPrediction, CONTRACTS.md): the next
// table bounce, the path every `path_step_s` for `path_horizon_s` (bounces included) and the
// crossing of the robot's hitting plane x = const. Integrates the flight model of
// ball/flight_model.h from one state; the net is not modelled. A ball that reaches the floor
// (kBallRadius - kTableHeight) stays there, as in the simulator.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <vector>

#include "ball/flight_model.h"
#include "core/status.h"

namespace ttv::ball {

struct ForecastOptions {
  double path_step_s = 0.01;    // spacing of the path points, s
  double path_horizon_s = 1.0;  // path length, s (CONTRACTS: at least 0.5 s)
  // The robot's hitting plane x = hitting_plane_x (m, table frame). Only a crossing towards the
  // plane's end of the table counts: moving +x for a plane at x > 0, -x for x < 0 (any direction
  // for x = 0).
  double hitting_plane_x = 1.5;
  double hitting_plane_horizon_s = 1.5;  // how far ahead to look for the crossing, s
  double bounce_horizon_s = 1.5;         // how far ahead to look for the next bounce, s

  Status Check() const;
};

struct TimedPosition {
  int64_t timestamp_ns = 0;
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  // ball centre, m, table frame
};

struct HitPlaneForecast {
  double x = 0.0;                                      // the plane, m
  int64_t timestamp_ns = 0;                            // crossing instant
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  // ball centre at the crossing, m
  Eigen::Vector3d velocity = Eigen::Vector3d::Zero();  // m/s
  // Of (position y, position z, instant) at the crossing: m^2, m s, s^2 (ForecastCovariance).
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
};

// Mirrors ttvision.v1.BallPrediction.
struct BallForecast {
  uint64_t frame = 0;
  int64_t timestamp_ns = 0;  // instant of the state the forecast starts from
  uint32_t track_id = 0;
  std::optional<TimedPosition> next_bounce;  // absent when the ball will not land on the table
  // Of (position x, position y, instant) of next_bounce: m^2, m s, s^2 (ForecastCovariance).
  Eigen::Matrix3d next_bounce_covariance = Eigen::Matrix3d::Zero();
  // From the first few observations of a track (right after a hit): velocity and spin barely
  // known.
  bool low_confidence = false;
  std::vector<TimedPosition> path;           // from timestamp_ns + path_step_s on
  std::optional<HitPlaneForecast> hitting_plane;
  BounceModel bounce_model = BounceModel::kPhysical;
};

// How sure the forecast is: the start state's covariance, and the model's own error.
struct ForecastUncertainty {
  // Of (position, velocity, spin) at the start: m, m/s, rad/s.
  Eigen::Matrix<double, 9, 9> state_covariance = Eigen::Matrix<double, 9, 9>::Zero();
  // The flight model's error as a random acceleration: sigma(t) = 0.5 a t^2 on each position
  // coordinate, t ahead of the start, and its timing through the vertical speed (m/s^2).
  double model_acceleration_sigma = 0.0;
};

// Forecast from `start` (spin included) at `timestamp_ns`; frame and track_id are left 0.
BallForecast ForecastFlight(const FlightModel& model,
                            const ForecastOptions& options,
                            const BallState& start,
                            int64_t timestamp_ns);

// Fills the covariances of forecast->next_bounce and forecast->hitting_plane: the start
// covariance through the Jacobian of the bounce's and the crossing's (position, instant) with
// respect to the start (forward differences of the flight model), plus the model's error.
void ForecastCovariance(const FlightModel& model,
                        const ForecastOptions& options,
                        const BallState& start,
                        const ForecastUncertainty& uncertainty,
                        BallForecast* forecast);

}  // namespace ttv::ball
