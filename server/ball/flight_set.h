// Recorded ball flights with their located bounces and measured spin: the folder format of
// shared/data/real-flights (README there), read by `ttvision predict --flights DIR` and
// `ttvision fit-flight`.
//
//   DIR/index.json   {"trajectories": [{"name": "N", "spin": [wx, wy, wz] (rad/s, optional),
//                     "bounces": [{"t": s, "position": [x, y, z]}, ...]}, ...]}
//                    (other keys are informative and ignored)
//   DIR/N.csv        t,x,y,z per row (seconds, metres, table frame; the ball centre), in time
//                    order: the input format of `ttvision predict --observations`
//
// Errors name the file, the line and the key or value.
#pragma once

#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "core/status.h"

namespace ttv::ball {

struct RecordedBounce {
  double t = 0.0;                                      // s
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  // ball centre at the contact, m
};

struct RecordedFlight {
  std::string name;
  std::vector<double> t;                 // s, non-decreasing
  std::vector<Eigen::Vector3d> position;  // m, table frame
  std::optional<Eigen::Vector3d> spin;    // measured independently, rad/s, table frame
  std::vector<RecordedBounce> bounces;    // in time order
};

// One flight CSV (header t,x,y,z). A row that is not four finite numbers, or goes back in
// time, is an error naming its line.
Result<RecordedFlight> ReadFlightCsv(const std::string& path);
// Every flight of DIR/index.json, in its order.
Result<std::vector<RecordedFlight>> ReadFlightSet(const std::string& dir);

}  // namespace ttv::ball
