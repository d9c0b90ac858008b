// Pipeline results to score: the ball, racket and stroke payloads of a JSONL file of
// ttvision.v1.Envelope messages (what `ttvision process --out` writes), one per line.
#pragma once

#include <Eigen/Core>
#include <cstdint>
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
  int stroke_type = 0;                // stroke only: ttvision.v1.StrokeType value, 0..5
  std::vector<double> probabilities;  // stroke only: [i] belongs to StrokeType i + 1
  int line = 0;                       // line in the results file (0 when built in code)
};

// Parses JSONL text; blank lines are skipped and payloads other than ball, racket and stroke
// (prediction, status, ...) are ignored. `name` stands for the file in errors, which name the
// line: "results.jsonl:4: not a ttvision.v1.Envelope: ...".
Result<std::vector<ResultRecord>> ParseResults(std::string_view text, const std::string& name);
// Reads and parses a results file.
Result<std::vector<ResultRecord>> ReadResults(const std::string& path);

}  // namespace ttv
