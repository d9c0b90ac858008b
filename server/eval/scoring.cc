#include "eval/scoring.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>
#include <numeric>
#include <tuple>

#include "ttvision/v1/stroke.pb.h"

namespace ttv {
namespace {

using Json = nlohmann::ordered_json;

std::optional<double> Ratio(size_t numerator, size_t denominator) {
  if (denominator == 0) return std::nullopt;
  return static_cast<double>(numerator) / static_cast<double>(denominator);
}

double AngleDeg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b)) * 180.0 / M_PI;
}

// The measured results of one kind: matched in time to the nearest truth frame, then a true
// positive when that frame is visible and `truth_at` (which records the errors) accepts it.
template <typename TruthAt, typename Score>
void ScoreDetections(const Truth& truth,
                     const std::vector<ResultRecord>& results,
                     ResultKind kind,
                     bool (*visible)(const Truth&, const TruthFrame&),
                     const TruthAt& truth_at,
                     Score* score) {
  const double period_ns = truth.FramePeriodNs();
  for (const TruthFrame& frame : truth.frames) {
    if (visible(truth, frame)) ++score->frames_visible;
  }
  std::vector<bool> measured(truth.frames.size(), false);
  for (const ResultRecord& result : results) {
    if (result.kind != kind || !result.measured) continue;
    ++score->results;
    const std::optional<size_t> nearest = NearestFrame(truth, result.timestamp_ns, period_ns);
    if (!nearest) {
      ++score->unmatched;
      continue;
    }
    if (!visible(truth, truth.frames[*nearest]) || !truth_at(result, score)) {
      ++score->false_positives;
      continue;
    }
    measured[*nearest] = true;
  }
  score->frames_measured = static_cast<size_t>(std::count(measured.begin(), measured.end(), true));
  score->recall = Ratio(score->frames_measured, score->frames_visible);
  score->position_error_m = ComputeStats(score->position_errors_m);
}

void ScoreStrokes(const Truth& truth,
                  const std::vector<ResultRecord>& results,
                  double window_frames,
                  StrokeScore* score) {
  score->window_frames = window_frames;
  struct Hit {
    int64_t timestamp_ns;
    int type;
    int64_t start_ns, end_ns;  // the run of frames with this stroke under way
  };
  std::vector<Hit> hits;
  for (size_t i = 0; i < truth.frames.size(); ++i) {
    const TruthFrame& frame = truth.frames[i];
    if (!frame.stroke || !frame.stroke->hit) continue;
    size_t first = i, last = i;
    while (first > 0 && truth.frames[first - 1].stroke && truth.frames[first - 1].stroke->type == frame.stroke->type &&
           !truth.frames[first - 1].stroke->hit) {
      --first;
    }
    while (last + 1 < truth.frames.size() && truth.frames[last + 1].stroke &&
           truth.frames[last + 1].stroke->type == frame.stroke->type && !truth.frames[last + 1].stroke->hit) {
      ++last;
    }
    hits.push_back({frame.timestamp_ns, frame.stroke->type, truth.frames[first].timestamp_ns,
                    truth.frames[last].timestamp_ns});
  }
  std::vector<const ResultRecord*> detections;
  for (const ResultRecord& result : results) {
    if (result.kind == ResultKind::kStroke) detections.push_back(&result);
  }
  score->truth = hits.size();
  score->detected = detections.size();

  const double window_ns = window_frames * truth.FramePeriodNs();
  std::vector<std::tuple<double, size_t, size_t>> pairs;  // |dt|, detection, hit
  for (size_t d = 0; d < detections.size(); ++d) {
    for (size_t h = 0; h < hits.size(); ++h) {
      const double dt =
          std::abs(static_cast<double>(detections[d]->timestamp_ns - hits[h].timestamp_ns));
      if (dt <= window_ns) pairs.emplace_back(dt, d, h);
    }
  }
  std::sort(pairs.begin(), pairs.end());
  std::vector<bool> detection_used(detections.size(), false);
  std::vector<bool> hit_used(hits.size(), false);
  size_t correct = 0;
  for (const auto& [dt, d, h] : pairs) {
    if (detection_used[d] || hit_used[h]) continue;
    detection_used[d] = hit_used[h] = true;
    ++score->matched;
    score->time_errors_ms.push_back(dt * 1e-6);
    if (detections[d]->publish_time_ns > 0) {
      score->delays_ms.push_back(static_cast<double>(detections[d]->publish_time_ns - hits[h].timestamp_ns) * 1e-6);
    }
    const int truth_type = hits[h].type;
    const int detected_type = detections[d]->stroke_type;
    if (detected_type == truth_type) ++correct;
    if (detected_type == 0) ++score->abstained;
    if (truth_type >= 1 && truth_type <= StrokeScore::kTypes && detected_type >= 1 &&
        detected_type <= StrokeScore::kTypes) {
      ++score->confusion[static_cast<size_t>(truth_type - 1)]
                        [static_cast<size_t>(detected_type - 1)];
    }
  }
  for (size_t d = 0; d < detections.size(); ++d) {
    if (detection_used[d]) continue;
    for (size_t h = 0; h < hits.size(); ++h) {
      if (hit_used[h] && detections[d]->timestamp_ns >= hits[h].start_ns && detections[d]->timestamp_ns <= hits[h].end_ns) {
        ++score->duplicates;
        break;
      }
    }
  }
  score->missed = score->truth - score->matched;
  score->extra = score->detected - score->matched;
  score->accuracy = Ratio(correct, score->truth);
  score->time_error_ms = ComputeStats(score->time_errors_ms);
  score->delay_ms = ComputeStats(score->delays_ms);
}

// The path at `timestamp_ns`, linearly interpolated; nullopt outside it.
std::optional<Eigen::Vector3d> PathAt(const PredictionRecord& prediction, int64_t timestamp_ns) {
  const std::vector<PredictionRecord::Point>& path = prediction.path;
  for (size_t i = 0; i + 1 < path.size(); ++i) {
    const int64_t t0 = path[i].timestamp_ns, t1 = path[i + 1].timestamp_ns;
    if (timestamp_ns < t0 || timestamp_ns > t1 || t1 <= t0) continue;
    const double f = static_cast<double>(timestamp_ns - t0) / static_cast<double>(t1 - t0);
    return path[i].position + f * (path[i + 1].position - path[i].position);
  }
  if (!path.empty() && path.back().timestamp_ns == timestamp_ns) return path.back().position;
  return std::nullopt;
}

void ScorePredictions(const EvalOptions& options,
                      const Truth& truth,
                      const std::vector<ResultRecord>& results,
                      const std::vector<PredictionRecord>& predictions,
                      PredictionScore* score) {
  score->lead_s = options.prediction_lead_s;
  score->path_after_s = options.prediction_path_after_s;
  score->predictions = predictions.size();
  const double period_ns = truth.FramePeriodNs();
  const int64_t lead_ns = static_cast<int64_t>(std::llround(options.prediction_lead_s * 1e9));
  const int64_t after_ns =
      static_cast<int64_t>(std::llround(options.prediction_path_after_s * 1e9));
  for (const TruthFrame& frame : truth.frames) {
    for (const TruthEvent& event : frame.events) {
      if (event.type != TruthEventType::kBounce || !event.position) continue;
      ++score->bounces;
      // The track following the ball at the bounce: the nearest ball result's.
      std::optional<uint32_t> track;
      double track_dt = period_ns;
      for (const ResultRecord& result : results) {
        if (result.kind != ResultKind::kBall) continue;
        const double dt = std::abs(static_cast<double>(result.timestamp_ns - event.timestamp_ns));
        if (dt <= track_dt) {
          track_dt = dt;
          track = result.track_id;
        }
      }
      const int64_t target = event.timestamp_ns - lead_ns;
      const PredictionRecord* best = nullptr;
      double best_dt = period_ns;
      for (const PredictionRecord& prediction : predictions) {
        if (track && prediction.track_id != *track) continue;
        const double dt = std::abs(static_cast<double>(prediction.timestamp_ns - target));
        if (dt <= best_dt) {
          best_dt = dt;
          best = &prediction;
        }
      }
      if (best == nullptr) continue;
      ++score->scored;
      if (best->next_bounce) {
        score->landing_errors_m.push_back(
            (best->next_bounce->position.head<2>() - event.position->head<2>()).norm());
        score->bounce_time_errors_ms.push_back(
            std::abs(static_cast<double>(best->next_bounce->timestamp_ns - event.timestamp_ns)) *
            1e-6);
      } else {
        ++score->no_next_bounce;
      }
      const int64_t later = event.timestamp_ns + after_ns;
      const std::optional<Eigen::Vector3d> predicted = PathAt(*best, later);
      const std::optional<Eigen::Vector3d> actual = BallPositionAt(truth, later);
      if (!predicted) {
        ++score->path_too_short;
      } else if (actual) {
        score->path_errors_m.push_back((*predicted - *actual).norm());
      }
    }
  }
  score->landing_error_m = ComputeStats(score->landing_errors_m);
  score->bounce_time_error_ms = ComputeStats(score->bounce_time_errors_ms);
  score->path_error_m = ComputeStats(score->path_errors_m);
}

Json OptionalNumber(const std::optional<double>& value) {
  return value ? Json(*value) : Json(nullptr);
}

Json StatsJson(const ErrorStats& stats) {
  Json json;
  json["count"] = stats.count;
  json["mean"] = OptionalNumber(stats.mean);
  json["median"] = OptionalNumber(stats.median);
  json["p95"] = OptionalNumber(stats.p95);
  json["max"] = OptionalNumber(stats.max);
  return json;
}

Json DetectionJson(const DetectionScore& score, const char* error_key) {
  Json json;
  json["frames_visible"] = score.frames_visible;
  json["frames_measured"] = score.frames_measured;
  json["recall"] = OptionalNumber(score.recall);
  json["false_positives"] = score.false_positives;
  json[error_key] = StatsJson(score.position_error_m);
  return json;
}

void AddCounts(const DetectionScore& score, Json* json) {
  (*json)["results"] = score.results;
  (*json)["unmatched"] = score.unmatched;
  (*json)["gate_m"] = score.gate_m;
}

// Like dump(2), but an array of numbers or strings stays on one line ("confusion" reads as a
// matrix).
void AppendPretty(const Json& value, int indent, std::string* out) {
  const std::string pad(static_cast<size_t>(indent) + 2, ' ');
  if (value.is_object() && !value.empty()) {
    *out += "{\n";
    size_t i = 0;
    for (const auto& [key, item] : value.items()) {
      *out += pad + Json(key).dump() + ": ";
      AppendPretty(item, indent + 2, out);
      *out += ++i < value.size() ? ",\n" : "\n";
    }
    *out += std::string(static_cast<size_t>(indent), ' ') + "}";
    return;
  }
  if (value.is_array() && !value.empty()) {
    const bool flat = std::all_of(value.begin(), value.end(),
                                  [](const Json& item) { return item.is_primitive(); });
    *out += flat ? "[" : "[\n";
    for (size_t i = 0; i < value.size(); ++i) {
      if (!flat) *out += pad;
      AppendPretty(value[i], indent + 2, out);
      if (i + 1 < value.size()) *out += flat ? ", " : ",\n";
    }
    *out += flat ? "]" : "\n" + std::string(static_cast<size_t>(indent), ' ') + "]";
    return;
  }
  *out += value.dump();
}

}  // namespace

Status EvalOptions::Check() const {
  TTV_OPTION_GT(ball_gate_m, 0.0);
  TTV_OPTION_GT(racket_gate_m, 0.0);
  TTV_OPTION_GE(stroke_window_frames, 0.0);
  TTV_OPTION_GT(prediction_lead_s, 0.0);
  TTV_OPTION_GE(prediction_path_after_s, 0.0);
  return Status::Ok();
}

double Quantile(const std::vector<double>& sorted, double q) {
  const double rank = q * static_cast<double>(sorted.size() - 1);
  const size_t below = static_cast<size_t>(std::floor(rank));
  const size_t above = std::min(below + 1, sorted.size() - 1);
  const double fraction = rank - static_cast<double>(below);
  return sorted[below] + fraction * (sorted[above] - sorted[below]);
}

ErrorStats ComputeStats(std::vector<double> samples) {
  ErrorStats stats;
  stats.count = samples.size();
  if (samples.empty()) return stats;
  std::sort(samples.begin(), samples.end());
  stats.mean =
      std::accumulate(samples.begin(), samples.end(), 0.0) / static_cast<double>(samples.size());
  stats.median = Quantile(samples, 0.5);
  stats.p95 = Quantile(samples, 0.95);
  stats.max = samples.back();
  return stats;
}

std::string StrokeTypeLabel(int type) {
  return ttvision::v1::StrokeType_IsValid(type)
             ? ttvision::v1::StrokeType_Name(static_cast<ttvision::v1::StrokeType>(type))
             : StrCat("STROKE_TYPE_", type);
}

namespace {

constexpr double kInPlaySpeed = 1.5;  // m/s, horizontal, before a bounce

void ScoreBounces(const Truth& truth, const std::vector<BounceRecord>& results, BounceScore* score) {
  score->results = results.size();
  const int64_t gate_ns = static_cast<int64_t>(std::llround(score->gate_s * 1e9));
  std::vector<const TruthEvent*> table_bounces;
  for (const TruthFrame& frame : truth.frames) {
    for (const TruthEvent& event : frame.events) {
      if (event.type == TruthEventType::kBounce) table_bounces.push_back(&event);
    }
  }
  std::vector<bool> used(results.size(), false);
  size_t within1 = 0, within2 = 0;
  for (const TruthEvent* bounce : table_bounces) {
    const TruthEvent& event = *bounce;
    if (!event.position) continue;
    if (event.velocity_in && event.velocity_in->head<2>().norm() < kInPlaySpeed) continue;
    ++score->bounces;
    int best = -1;
    for (size_t k = 0; k < results.size(); ++k) {
      const int64_t dt = std::abs(results[k].timestamp_ns - event.timestamp_ns);
      if (used[k] || dt > gate_ns) continue;
      if (best < 0 || dt < std::abs(results[static_cast<size_t>(best)].timestamp_ns - event.timestamp_ns)) {
        best = static_cast<int>(k);
      }
    }
    if (best < 0) continue;
    const BounceRecord& r = results[static_cast<size_t>(best)];
    used[static_cast<size_t>(best)] = true;
    ++score->matched;
    const double error = (r.position.head<2>() - event.position->head<2>()).norm();
    score->position_errors_m.push_back(error);
    const double sigma = r.position_sigma_m.maxCoeff();
    within1 += error <= sigma ? 1 : 0;
    within2 += error <= 2.0 * sigma ? 1 : 0;
    if (event.velocity_in) {
      const double v = event.velocity_in->head<2>().norm();
      score->speed_in_errors.push_back(std::abs(r.speed_in_mps - v) / v);
    }
    if (event.velocity_out && event.velocity_out->head<2>().norm() > 0.1) {
      const double v = event.velocity_out->head<2>().norm();
      score->speed_out_errors.push_back(std::abs(r.speed_out_mps - v) / v);
    }
  }
  // A result matching no bounce in play is false, unless it matches a dead ball's bounce (not
  // scored either way).
  for (size_t k = 0; k < results.size(); ++k) {
    if (used[k]) continue;
    const bool dead_ball = std::any_of(table_bounces.begin(), table_bounces.end(), [&](const TruthEvent* e) {
      return std::abs(results[k].timestamp_ns - e->timestamp_ns) <= gate_ns;
    });
    score->false_bounces += dead_ball ? 0 : 1;
  }
  score->recall = Ratio(score->matched, score->bounces);
  score->within_1_sigma = Ratio(within1, score->matched);
  score->within_2_sigma = Ratio(within2, score->matched);
  score->position_error_m = ComputeStats(score->position_errors_m);
  score->speed_in_error = ComputeStats(score->speed_in_errors);
  score->speed_out_error = ComputeStats(score->speed_out_errors);
}

}  // namespace

Result<EvalReport> Evaluate(const EvalOptions& options,
                            const Truth& truth,
                            const std::vector<ResultRecord>& results,
                            const std::vector<PredictionRecord>& predictions,
                            const std::vector<BounceRecord>& bounces) {
  TTV_RETURN_IF_ERROR(options.Check());
  if (!(truth.rig.frame_rate > 0.0)) {
    return Status::BadField("frame_rate", StrCat("must be > 0, got ", truth.rig.frame_rate));
  }
  EvalReport report;
  report.frames = truth.frames.size();
  report.frame_rate = truth.rig.frame_rate;

  report.ball.gate_m = options.ball_gate_m;
  const auto ball_at = [&](const ResultRecord& result, DetectionScore* score) {
    const std::optional<Eigen::Vector3d> ball = BallPositionAt(truth, result.timestamp_ns);
    if (!ball) return false;
    const double error = (result.position - *ball).norm();
    if (!(error <= options.ball_gate_m)) return false;
    score->position_errors_m.push_back(error);
    return true;
  };
  ScoreDetections(truth, results, ResultKind::kBall, &BallVisible, ball_at, &report.ball);

  report.racket.gate_m = options.racket_gate_m;
  RacketScore& racket = report.racket;
  for (const auto& [lo, hi] : std::vector<std::pair<double, double>>{
           {0.0, 1.0}, {1.0, 3.0}, {3.0, 5.0}, {5.0, 7.0}, {7.0, std::numeric_limits<double>::infinity()}}) {
    RacketSpeedBin bin;
    bin.min_mps = lo;
    bin.max_mps = hi;
    racket.by_speed.push_back(bin);
  }
  racket.below_3_mps.min_mps = 0.0;
  racket.below_3_mps.max_mps = 3.0;
  const auto bins_of = [&](const TruthFrame& frame) {
    std::vector<RacketSpeedBin*> bins;
    if (frame.racket && !frame.racket->look.empty()) bins.push_back(&racket.by_look[frame.racket->look]);
    if (!frame.racket || !frame.racket->speed) return bins;
    const double v = *frame.racket->speed;
    for (RacketSpeedBin& bin : racket.by_speed) {
      if (v >= bin.min_mps && v < bin.max_mps) bins.push_back(&bin);
    }
    if (v < 3.0) bins.push_back(&racket.below_3_mps);
    return bins;
  };
  std::vector<bool> racket_measured(truth.frames.size(), false);
  const auto racket_at = [&](const ResultRecord& result, RacketScore* score) {
    const std::optional<RacketPoseTruth> pose = RacketPoseAt(truth, result.timestamp_ns);
    if (!pose) return false;
    const double error = (result.position - pose->position).norm();
    if (!(error <= options.racket_gate_m)) return false;
    score->position_errors_m.push_back(error);
    const std::optional<size_t> nearest = NearestFrame(truth, result.timestamp_ns, truth.FramePeriodNs());
    const std::vector<RacketSpeedBin*> bins = nearest ? bins_of(truth.frames[*nearest]) : std::vector<RacketSpeedBin*>{};
    if (nearest) racket_measured[*nearest] = true;
    for (RacketSpeedBin* bin : bins) bin->position_errors_m.push_back(error);
    if (result.normal.norm() > 0.0) {
      const double normal_error = AngleDeg(result.normal, pose->normal);
      score->normal_errors_deg.push_back(normal_error);
      for (RacketSpeedBin* bin : bins) bin->normal_errors_deg.push_back(normal_error);
    }
    if (result.tip) {
      ++score->orientation_results;
      const TruthFrame* frame = nearest ? &truth.frames[*nearest] : nullptr;
      if (frame != nullptr && frame->racket && frame->racket->tip) {
        score->tip_errors_deg.push_back(AngleDeg(*result.tip, *frame->racket->tip));
      }
    }
    return true;
  };
  ScoreDetections(truth, results, ResultKind::kRacket, &RacketVisible, racket_at, &racket);
  racket.normal_error_deg = ComputeStats(racket.normal_errors_deg);
  racket.tip_error_deg = ComputeStats(racket.tip_errors_deg);
  for (size_t i = 0; i < truth.frames.size(); ++i) {
    if (!RacketVisible(truth, truth.frames[i])) continue;
    for (RacketSpeedBin* bin : bins_of(truth.frames[i])) {
      ++bin->frames_visible;
      if (racket_measured[i]) ++bin->frames_measured;
    }
  }
  for (RacketSpeedBin* bin : [&] {
         std::vector<RacketSpeedBin*> all;
         for (RacketSpeedBin& b : racket.by_speed) all.push_back(&b);
         all.push_back(&racket.below_3_mps);
         for (auto& [name, b] : racket.by_look) all.push_back(&b);
         return all;
       }()) {
    bin->recall = Ratio(bin->frames_measured, bin->frames_visible);
    bin->position_error_m = ComputeStats(bin->position_errors_m);
    bin->normal_error_deg = ComputeStats(bin->normal_errors_deg);
  }

  ScoreStrokes(truth, results, options.stroke_window_frames, &report.strokes);
  ScorePredictions(options, truth, results, predictions, &report.prediction);
  ScoreBounces(truth, bounces, &report.bounces);
  return report;
}

namespace {
Json PredictionJson(const PredictionScore& p);  // below
}  // namespace

std::string FormatReportJson(const EvalReport& report) {
  Json json;
  json["dataset"] = report.dataset;
  json["results"] = report.results;
  json["frames"] = report.frames;
  json["frame_rate"] = report.frame_rate;

  Json ball = DetectionJson(report.ball, "error_m");
  AddCounts(report.ball, &ball);
  json["ball"] = std::move(ball);

  Json racket = DetectionJson(report.racket, "position_error_m");
  racket["normal_error_deg"] = StatsJson(report.racket.normal_error_deg);
  racket["orientation_results"] = report.racket.orientation_results;
  racket["tip_error_deg"] = StatsJson(report.racket.tip_error_deg);
  const auto bin_json = [](const RacketSpeedBin& bin) {
    Json b;
    b["min_mps"] = bin.min_mps;
    b["max_mps"] = std::isfinite(bin.max_mps) ? Json(bin.max_mps) : Json(nullptr);
    b["frames_visible"] = bin.frames_visible;
    b["frames_measured"] = bin.frames_measured;
    b["recall"] = OptionalNumber(bin.recall);
    b["position_error_m"] = StatsJson(bin.position_error_m);
    b["normal_error_deg"] = StatsJson(bin.normal_error_deg);
    return b;
  };
  Json bins = Json::array();
  for (const RacketSpeedBin& bin : report.racket.by_speed) bins.push_back(bin_json(bin));
  racket["by_speed"] = std::move(bins);
  racket["below_3_mps"] = bin_json(report.racket.below_3_mps);
  if (!report.racket.by_look.empty()) {
    Json looks;
    for (const auto& [name, bin] : report.racket.by_look) {
      Json b = bin_json(bin);
      b.erase("min_mps");
      b.erase("max_mps");
      looks[name] = std::move(b);
    }
    racket["by_look"] = std::move(looks);
  }
  AddCounts(report.racket, &racket);
  json["racket"] = std::move(racket);

  const StrokeScore& s = report.strokes;
  Json strokes;
  strokes["truth"] = s.truth;
  strokes["detected"] = s.detected;
  strokes["matched"] = s.matched;
  strokes["missed"] = s.missed;
  strokes["extra"] = s.extra;
  strokes["duplicates"] = s.duplicates;
  strokes["abstained"] = s.abstained;
  strokes["accuracy"] = OptionalNumber(s.accuracy);
  Json labels = Json::array();
  for (int type = 1; type <= StrokeScore::kTypes; ++type) labels.push_back(StrokeTypeLabel(type));
  strokes["labels"] = std::move(labels);
  Json confusion = Json::array();
  for (const auto& row : s.confusion) confusion.push_back(row);
  strokes["confusion"] = std::move(confusion);
  strokes["time_error_ms"] = StatsJson(s.time_error_ms);
  strokes["delay_ms"] = StatsJson(s.delay_ms);
  strokes["window_frames"] = s.window_frames;
  json["strokes"] = std::move(strokes);

  // The prediction object only when the results hold predictions (older readers' key order).
  const PredictionScore& p = report.prediction;
  if (p.predictions > 0) json["prediction"] = PredictionJson(p);
  const BounceScore& b = report.bounces;
  if (b.results > 0) {
    Json bounces;
    bounces["results"] = b.results;
    bounces["bounces"] = b.bounces;
    bounces["matched"] = b.matched;
    bounces["false_bounces"] = b.false_bounces;
    bounces["recall"] = b.recall ? Json(*b.recall) : Json();
    bounces["gate_s"] = b.gate_s;
    bounces["position_error_m"] = StatsJson(b.position_error_m);
    bounces["speed_in_error"] = StatsJson(b.speed_in_error);
    bounces["speed_out_error"] = StatsJson(b.speed_out_error);
    bounces["within_1_sigma"] = b.within_1_sigma ? Json(*b.within_1_sigma) : Json();
    bounces["within_2_sigma"] = b.within_2_sigma ? Json(*b.within_2_sigma) : Json();
    json["bounces"] = std::move(bounces);
  }
  std::string text;
  AppendPretty(json, 0, &text);
  return text + "\n";
}

namespace {
Json PredictionJson(const PredictionScore& p) {
  Json prediction;
  prediction["predictions"] = p.predictions;
  prediction["bounces"] = p.bounces;
  prediction["scored"] = p.scored;
  prediction["no_next_bounce"] = p.no_next_bounce;
  prediction["path_too_short"] = p.path_too_short;
  prediction["lead_s"] = p.lead_s;
  prediction["path_after_s"] = p.path_after_s;
  prediction["landing_error_m"] = StatsJson(p.landing_error_m);
  prediction["bounce_time_error_ms"] = StatsJson(p.bounce_time_error_ms);
  prediction["path_error_m"] = StatsJson(p.path_error_m);
  return prediction;
}
}  // namespace

}  // namespace ttv
