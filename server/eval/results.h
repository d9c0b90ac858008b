// Pipeline results to score: the ball, racket and stroke payloads of a JSONL file of
// ttvision.v1.Envelope messages (what `ttvision process --out` writes), one per line.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/status.h"

namespace ttv {

enum class ResultKind { kBall, kRacket, kStroke };

struct ResultRecord {
  ResultKind kind = ResultKind::kBall;
  int64_t timestamp_ns = 0;  // the instant the estimate refers to (stroke: the contact)
  uint64_t frame = 0;
  bool measured = false;  // ball, racket: false when predicted only; stroke: always true
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  // ball centre or racket, metres, table
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();    // racket only: out of the red face
  std::optional<Eigen::Vector3d> tip;  // racket only: handle -> tip, when orientation_valid
  int stroke_type = 0;                // stroke only: ttvision.v1.StrokeType value, 0..5
  std::vector<double> probabilities;  // stroke only: [i] belongs to StrokeType i + 1
  int line = 0;                       // line in the results file (0 when built in code)
  uint32_t track_id = 0;              // ball only
  int64_t publish_time_ns = 0;        // stroke only: the Envelope's publish_time_ns (when it was
                                      // classified); 0 when absent
};

// A `prediction` payload (ttvision.v1.BallPrediction), for the prediction scores.
struct PredictionRecord {
  struct Point {
    int64_t timestamp_ns = 0;
    Eigen::Vector3d position = Eigen::Vector3d::Zero();  // ball centre, metres, table frame
  };
  int64_t timestamp_ns = 0;  // instant of the state the prediction starts from
  uint64_t frame = 0;
  uint32_t track_id = 0;
  std::optional<Point> next_bounce;  // absent: the ball will not land on the table
  std::vector<Point> path;
  int line = 0;
};

// A `bounce` payload (ttvision.v1.Bounce): a measured bounce on the table.
struct BounceRecord {
  int64_t timestamp_ns = 0;  // the contact
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
  Eigen::Vector2d position_sigma_m = Eigen::Vector2d::Zero();
  double speed_in_mps = 0.0, speed_out_mps = 0.0;
  double speed_in_sigma_mps = 0.0, speed_out_sigma_mps = 0.0;
  bool monocular = false;
  std::string camera;
  int line = 0;
};

// Parses JSONL text; blank lines are skipped and payloads other than ball, racket and stroke
// (prediction, status, ...) are not returned as records; `prediction` payloads go to
// `predictions` and `bounce` payloads to `bounces` when they are given. `name` stands for the file in errors, which name the line:
// "results.jsonl:4: not a ttvision.v1.Envelope: ...".
Result<std::vector<ResultRecord>> ParseResults(
    std::string_view text,
    const std::string& name,
    std::vector<PredictionRecord>* predictions = nullptr,
    std::vector<BounceRecord>* bounces = nullptr);
// Reads and parses a results file.
Result<std::vector<ResultRecord>> ReadResults(const std::string& path,
                                              std::vector<PredictionRecord>* predictions = nullptr,
                                              std::vector<BounceRecord>* bounces = nullptr);

}  // namespace ttv
