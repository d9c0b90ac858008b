#include <gtest/gtest.h>
#include <unistd.h>

#include <Eigen/Geometry>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "core/file_util.h"
#include "eval/plots.h"
#include "eval/results.h"
#include "eval/scoring.h"
#include "eval/scoring_2d.h"
#include "eval/truth.h"
#include "msg/json.h"
#include "ttvision/v1/envelope.pb.h"

namespace ttv {
namespace {

namespace fs = std::filesystem;
using Eigen::Vector3d;
using nlohmann::json;

constexpr int64_t kStart = 1'700'000'000'000'000'000;  // ns
constexpr double kRate = 100.0;                        // fps: a 10 ms period
constexpr int64_t kPeriod = 10'000'000;                // ns

Rig MakeRig(std::vector<CameraRole> roles = {CameraRole::kBoth, CameraRole::kBoth,
                                             CameraRole::kBoth}) {
  Rig rig;
  rig.frame_rate = kRate;
  for (size_t i = 0; i < roles.size(); ++i) {
    RigCamera camera;
    camera.model.name = "cam" + std::to_string(i);
    camera.model.image_width = 1280;
    camera.model.image_height = 1024;
    camera.model.fx = camera.model.fy = 1200.0;
    camera.model.cx = 640.0;
    camera.model.cy = 512.0;
    camera.model.translation_cam_from_table = Vector3d(0.2 * static_cast<double>(i), 0.0, 3.0);
    camera.role = roles[i];
    rig.cameras.push_back(camera);
  }
  return rig;
}

int64_t FrameTime(int frame) { return kStart + frame * kPeriod; }
double Seconds(int64_t t) { return static_cast<double>(t - kStart) * 1e-9; }

// A ball thrown from `p0` with `v0` under constant acceleration `a`, seen by cam0 and cam1.
struct Throw {
  Vector3d p0{-1.2, 0.1, 0.3};
  Vector3d v0{6.0, -0.5, 1.5};
  Vector3d a = Vector3d::Zero();
  Vector3d At(double t) const { return p0 + v0 * t + 0.5 * a * t * t; }
  Vector3d VelocityAt(double t) const { return v0 + a * t; }
};

Truth MakeBallTruth(const Throw& flight, int frames, bool with_velocity = true) {
  Truth truth;
  truth.rig = MakeRig();
  for (int i = 0; i < frames; ++i) {
    TruthFrame frame;
    frame.frame = i;
    frame.timestamp_ns = FrameTime(i);
    TruthBall ball;
    ball.position = flight.At(Seconds(frame.timestamp_ns));
    if (with_velocity) ball.velocity = flight.VelocityAt(Seconds(frame.timestamp_ns));
    ball.visible_in = {"cam0", "cam1"};
    frame.ball = ball;
    truth.frames.push_back(frame);
  }
  return truth;
}

ResultRecord BallResult(int64_t t, const Vector3d& position, bool measured = true) {
  ResultRecord result;
  result.kind = ResultKind::kBall;
  result.timestamp_ns = t;
  result.position = position;
  result.measured = measured;
  return result;
}

ResultRecord StrokeResult(int64_t t, int type) {
  ResultRecord result;
  result.kind = ResultKind::kStroke;
  result.timestamp_ns = t;
  result.stroke_type = type;
  result.measured = true;
  return result;
}

EvalReport MustEvaluate(const Truth& truth,
                        const std::vector<ResultRecord>& results,
                        const EvalOptions& options = {},
                        const std::vector<PredictionRecord>& predictions = {}) {
  Result<EvalReport> report = Evaluate(options, truth, results, predictions);
  EXPECT_TRUE(report.ok()) << report.status().ToString();
  return report.ok() ? std::move(report).value() : EvalReport{};
}

class TempDir {
 public:
  TempDir() {
    path_ = fs::temp_directory_path() / ("ttv_eval_test_" + std::to_string(::getpid()));
    fs::create_directories(path_);
  }
  ~TempDir() { fs::remove_all(path_); }
  std::string File(const std::string& name) const { return (path_ / name).string(); }
  std::string path() const { return path_.string(); }

 private:
  fs::path path_;
};

void WriteText(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
}

TEST(Eval, ResultsOffsetByOneCentimetreHaveExactlyThatError) {
  const Throw flight;
  const Truth truth = MakeBallTruth(flight, 20);
  std::vector<ResultRecord> results;
  for (const TruthFrame& frame : truth.frames) {
    results.push_back(BallResult(frame.timestamp_ns, frame.ball->position + Vector3d(0.01, 0, 0)));
  }
  const EvalReport report = MustEvaluate(truth, results);
  const DetectionScore& ball = report.ball;
  EXPECT_EQ(ball.results, 20u);
  EXPECT_EQ(ball.frames_visible, 20u);
  EXPECT_EQ(ball.frames_measured, 20u);
  EXPECT_EQ(ball.false_positives, 0u);
  EXPECT_EQ(ball.unmatched, 0u);
  ASSERT_TRUE(ball.recall.has_value());
  EXPECT_EQ(*ball.recall, 1.0);
  ASSERT_EQ(ball.position_error_m.count, 20u);
  EXPECT_NEAR(*ball.position_error_m.mean, 0.01, 1e-12);
  EXPECT_NEAR(*ball.position_error_m.median, 0.01, 1e-12);
  EXPECT_NEAR(*ball.position_error_m.p95, 0.01, 1e-12);
  EXPECT_NEAR(*ball.position_error_m.max, 0.01, 1e-12);
  EXPECT_EQ(report.frames, 20u);
  EXPECT_EQ(report.frame_rate, kRate);
}

TEST(Eval, ResultsBetweenFramesAreComparedWithTheTruthAtTheirInstant) {
  // Constant velocity (cubic Hermite and linear both exact) and gravity (Hermite exact).
  Throw constant;
  Throw gravity;
  gravity.a = Vector3d(0.0, 0.0, -9.81);
  for (const auto& [flight, with_velocity] :
       {std::pair{constant, true}, std::pair{constant, false}, std::pair{gravity, true}}) {
    const Truth truth = MakeBallTruth(flight, 10, with_velocity);
    std::vector<ResultRecord> results;
    for (int i = 0; i + 1 < 10; ++i) {
      for (int64_t offset : {kPeriod / 2, kPeriod / 5, 9 * kPeriod / 10}) {
        const int64_t t = FrameTime(i) + offset;
        results.push_back(BallResult(t, flight.At(Seconds(t))));
      }
    }
    const EvalReport report = MustEvaluate(truth, results);
    EXPECT_EQ(report.ball.false_positives, 0u);
    EXPECT_EQ(report.ball.frames_measured, 10u);
    ASSERT_EQ(report.ball.position_error_m.count, results.size());
    EXPECT_LT(*report.ball.position_error_m.max, 1e-9) << "with velocity " << with_velocity;
  }
  // Linear interpolation of a parabola is not exact: the fallback is really linear.
  const Truth no_velocity = MakeBallTruth(gravity, 3, false);
  const int64_t t = FrameTime(0) + kPeriod / 2;
  const std::optional<Vector3d> p = BallPositionAt(no_velocity, t);
  ASSERT_TRUE(p.has_value());
  EXPECT_NEAR(p->z(), 0.5 * (gravity.At(0.0).z() + gravity.At(0.01).z()), 1e-12);
}

TEST(Eval, DoesNotInterpolateAcrossABounce) {
  // Straight flight into the table, reflected at t_b, 3 ms after frame 4.
  const int64_t t_bounce = FrameTime(4) + 3'000'000;
  const Vector3d at_bounce(0.5, 0.1, 0.02);
  const Vector3d v_in(5.0, 0.2, -3.0);
  const Vector3d v_out(4.5, 0.2, 2.4);
  const auto ball_at = [&](int64_t t) -> std::pair<Vector3d, Vector3d> {
    const double dt = static_cast<double>(t - t_bounce) * 1e-9;
    return t < t_bounce ? std::pair{at_bounce + v_in * dt, v_in}
                        : std::pair{at_bounce + v_out * dt, v_out};
  };
  Truth truth;
  truth.rig = MakeRig();
  for (int i = 0; i < 10; ++i) {
    TruthFrame frame;
    frame.frame = i;
    frame.timestamp_ns = FrameTime(i);
    TruthBall ball;
    std::tie(ball.position, ball.velocity) = ball_at(frame.timestamp_ns);
    ball.visible_in = {"cam1", "cam2"};
    frame.ball = ball;
    if (i == 5) frame.events.push_back({TruthEventType::kBounce, t_bounce, at_bounce, {}, {}});
    truth.frames.push_back(frame);
  }
  // Both sides of the bounce; 1 ms after it is nearer frame 4 but must come from frame 5.
  for (int64_t t : {t_bounce - 1'000'000, t_bounce + 1'000'000, t_bounce - 2'500'000,
                    t_bounce + 5'000'000, t_bounce}) {
    const std::optional<Vector3d> p = BallPositionAt(truth, t);
    ASSERT_TRUE(p.has_value());
    EXPECT_LT((*p - ball_at(t).first).norm(), 1e-12) << "t - t_bounce = " << t - t_bounce;
  }
  // Without the event, the Hermite curve through the corner is off by millimetres.
  Truth no_event = truth;
  no_event.frames[5].events.clear();
  const int64_t t = t_bounce + 1'000'000;
  EXPECT_GT((*BallPositionAt(no_event, t) - ball_at(t).first).norm(), 1e-3);
}

TEST(Eval, FalsePositivesUnmatchedAndVisibility) {
  Throw flight;
  Truth truth = MakeBallTruth(flight, 10);
  truth.rig = MakeRig({CameraRole::kBall, CameraRole::kBall, CameraRole::kRacket});
  truth.frames[2].ball->visible_in = {"cam0"};          // one camera
  truth.frames[3].ball->visible_in = {"cam0", "cam2"};  // cam2 sees only the racket
  truth.frames[4].ball->visible_in = {"cam0", "cam0"};  // the same camera twice
  truth.frames[5].ball.reset();                         // out of view
  const auto at = [&](int frame, const Vector3d& offset = Vector3d::Zero()) {
    const TruthFrame& truth_frame = truth.frames[static_cast<size_t>(frame)];
    return BallResult(truth_frame.timestamp_ns,
                      truth_frame.ball ? Vector3d(truth_frame.ball->position + offset) : offset);
  };
  std::vector<ResultRecord> results = {
      at(0),                           // true positive
      at(1, Vector3d(0.0, 0.2, 0.0)),  // beyond the 0.10 m gate
      at(2),
      at(3),
      at(4),
      at(5),                            // no visible truth ball
      at(6, Vector3d(0.0, 0.0, 0.05)),  // true positive
      at(6),                            // a second one for the same frame
      BallResult(FrameTime(7), flight.At(Seconds(FrameTime(7))), false),  // predicted only
      BallResult(FrameTime(9) + kPeriod + 1, Vector3d::Zero()),           // after the truth
      BallResult(FrameTime(0) - kPeriod, flight.At(Seconds(FrameTime(0) - kPeriod))),  // edge
  };
  EvalReport report = MustEvaluate(truth, results);
  EXPECT_EQ(report.ball.results, 10u);
  EXPECT_EQ(report.ball.unmatched, 1u);
  EXPECT_EQ(report.ball.frames_visible, 6u);   // 0, 1, 6, 7, 8, 9
  EXPECT_EQ(report.ball.frames_measured, 2u);  // 0 (twice, with the edge one) and 6
  EXPECT_EQ(report.ball.false_positives, 5u);
  EXPECT_NEAR(*report.ball.recall, 2.0 / 6.0, 1e-15);
  ASSERT_EQ(report.ball.position_error_m.count, 4u);
  EXPECT_NEAR(*report.ball.position_error_m.max, 0.05, 1e-12);
  EXPECT_NEAR(*report.ball.position_error_m.mean, 0.0125, 1e-12);

  EvalOptions wide;
  wide.ball_gate_m = 0.3;
  report = MustEvaluate(truth, results, wide);
  EXPECT_EQ(report.ball.false_positives, 4u);
  EXPECT_EQ(report.ball.frames_measured, 3u);
}

TEST(Eval, RacketPositionAndNormalErrors) {
  Truth truth;
  truth.rig = MakeRig();
  const auto normal_at = [](double degrees) {
    return Vector3d(Eigen::AngleAxisd(degrees * M_PI / 180.0, Vector3d::UnitX()) *
                    Vector3d::UnitZ());
  };
  for (int i = 0; i < 6; ++i) {
    TruthFrame frame;
    frame.frame = i;
    frame.timestamp_ns = FrameTime(i);
    TruthRacket racket;
    racket.position = Vector3d(-1.4 + 0.02 * i, 0.1, 0.2);
    racket.normal = normal_at(10.0 * i);
    racket.visible_in = {"cam0", "cam1"};
    frame.racket = racket;
    truth.frames.push_back(frame);
  }
  std::vector<ResultRecord> results;
  for (int i = 0; i + 1 < 6; ++i) {
    ResultRecord result;
    result.kind = ResultKind::kRacket;
    result.measured = true;
    result.timestamp_ns = FrameTime(i) + kPeriod / 2;
    result.position = Vector3d(-1.4 + 0.02 * (i + 0.5), 0.1, 0.2 + 0.02);
    result.normal = 2.0 * normal_at(10.0 * (i + 0.5) + 3.0);  // length does not matter
    results.push_back(result);
  }
  const EvalReport report = MustEvaluate(truth, results);
  const RacketScore& racket = report.racket;
  EXPECT_EQ(racket.frames_visible, 6u);
  EXPECT_EQ(racket.frames_measured, 5u);  // the earlier frame on each tie
  EXPECT_EQ(racket.false_positives, 0u);
  ASSERT_EQ(racket.position_error_m.count, 5u);
  EXPECT_NEAR(*racket.position_error_m.mean, 0.02, 1e-12);
  EXPECT_NEAR(*racket.position_error_m.max, 0.02, 1e-12);
  ASSERT_EQ(racket.normal_error_deg.count, 5u);
  EXPECT_NEAR(*racket.normal_error_deg.mean, 3.0, 1e-9);
  EXPECT_NEAR(*racket.normal_error_deg.max, 3.0, 1e-9);
  EXPECT_EQ(report.ball.position_error_m.count, 0u);
}

TEST(Eval, StrokeMatchingAndConfusion) {
  using ttvision::v1::StrokeType;
  Truth truth;
  truth.rig = MakeRig();
  const std::map<int, StrokeType> hits = {{10, ttvision::v1::STROKE_TYPE_TOP_SPIN},
                                          {30, ttvision::v1::STROKE_TYPE_BACK_SPIN},
                                          {50, ttvision::v1::STROKE_TYPE_COUNTER_HIT},
                                          {70, ttvision::v1::STROKE_TYPE_LEFT_SPIN}};
  for (int i = 0; i < 100; ++i) {
    TruthFrame frame;
    frame.frame = i;
    frame.timestamp_ns = FrameTime(i);
    for (const auto& [hit_frame, type] : hits) {
      if (std::abs(i - hit_frame) <= 4) frame.stroke = TruthStroke{type, i == hit_frame};
    }
    truth.frames.push_back(frame);
  }
  std::vector<ResultRecord> results = {
      StrokeResult(FrameTime(12), ttvision::v1::STROKE_TYPE_TOP_SPIN),    // right, 20 ms late
      StrokeResult(FrameTime(29), ttvision::v1::STROKE_TYPE_BACK_SPIN),   // right, 10 ms early
      StrokeResult(FrameTime(33), ttvision::v1::STROKE_TYPE_BACK_SPIN),   // second: extra
      StrokeResult(FrameTime(50), ttvision::v1::STROKE_TYPE_LEFT_SPIN),   // wrong label
      StrokeResult(FrameTime(76), ttvision::v1::STROKE_TYPE_LEFT_SPIN),   // 6 frames: extra
      StrokeResult(FrameTime(90), ttvision::v1::STROKE_TYPE_RIGHT_SPIN),  // no stroke: extra
  };
  for (ResultRecord& r : results) r.publish_time_ns = r.timestamp_ns + 2 * (FrameTime(1) - FrameTime(0));
  const EvalReport report = MustEvaluate(truth, results);
  const StrokeScore& strokes = report.strokes;
  EXPECT_EQ(strokes.truth, 4u);
  EXPECT_EQ(strokes.detected, 6u);
  EXPECT_EQ(strokes.matched, 3u);
  EXPECT_EQ(strokes.missed, 1u);
  EXPECT_EQ(strokes.extra, 3u);
  EXPECT_EQ(strokes.duplicates, 1u);  // the second back spin, during the matched one's stroke
  // Each classified two frames after its own instant: 4 (top spin, 2 late), 1, 2 frames of 10 ms.
  ASSERT_EQ(strokes.delays_ms.size(), 3u);
  EXPECT_NEAR(*strokes.delay_ms.max, 40.0, 1e-6);
  EXPECT_NEAR(*strokes.delay_ms.median, 20.0, 1e-6);
  ASSERT_TRUE(strokes.accuracy.has_value());
  EXPECT_EQ(*strokes.accuracy, 0.5);
  std::array<std::array<size_t, 5>, 5> expected{};
  expected[3][3] = 1;  // top spin
  expected[4][4] = 1;  // back spin
  expected[0][1] = 1;  // counter hit taken for left spin
  EXPECT_EQ(strokes.confusion, expected);
  EXPECT_NEAR(*strokes.time_error_ms.max, 20.0, 1e-9);
  EXPECT_NEAR(*strokes.time_error_ms.mean, 10.0, 1e-9);

  EvalOptions wide;
  wide.stroke_window_frames = 6.0;
  EXPECT_EQ(MustEvaluate(truth, results, wide).strokes.matched, 4u);
}

TEST(Eval, StatsInterpolateBetweenOrderStatistics) {
  std::vector<double> samples;
  for (int i = 20; i >= 0; --i) samples.push_back(0.1 * i);  // 0 .. 2, unsorted
  const ErrorStats stats = ComputeStats(samples);
  EXPECT_EQ(stats.count, 21u);
  EXPECT_NEAR(*stats.mean, 1.0, 1e-12);
  EXPECT_NEAR(*stats.median, 1.0, 1e-12);
  EXPECT_NEAR(*stats.p95, 1.9, 1e-12);
  EXPECT_NEAR(*stats.max, 2.0, 1e-12);
  const ErrorStats empty = ComputeStats({});
  EXPECT_EQ(empty.count, 0u);
  EXPECT_FALSE(empty.mean || empty.median || empty.p95 || empty.max);
}

TEST(Eval, OptionsCheckNamesTheField) {
  EvalOptions options;
  EXPECT_TRUE(options.Check().ok());
  options.racket_gate_m = 0.0;
  const Status status = options.Check();
  EXPECT_EQ(status.field(), "racket_gate_m");
  Truth truth;
  truth.rig = MakeRig();
  EXPECT_FALSE(Evaluate(options, truth, {}).ok());
  truth.rig.frame_rate = 0.0;
  EXPECT_FALSE(Evaluate(EvalOptions{}, truth, {}).ok());
}

TEST(Eval, JsonHasTheDocumentedShapeAndNullsForEmptyStats) {
  Truth truth = MakeBallTruth(Throw{}, 3);
  EvalReport report = MustEvaluate(truth, {});
  report.dataset = "data/rally";
  report.results = "out.jsonl";
  const std::string text = FormatReportJson(report);
  ASSERT_FALSE(text.empty());
  EXPECT_EQ(text.back(), '\n');
  EXPECT_NE(text.find("\n      [0, 0, 0, 0, 0],\n"), std::string::npos) << text;  // a matrix
  std::vector<std::string> keys;
  const nlohmann::ordered_json ordered = nlohmann::ordered_json::parse(text);
  for (const auto& item : ordered.items()) keys.push_back(item.key());
  EXPECT_EQ(keys, (std::vector<std::string>{"dataset", "results", "frames", "frame_rate", "ball",
                                            "racket", "strokes"}));
  const json parsed = json::parse(text);
  EXPECT_EQ(parsed["dataset"], "data/rally");
  EXPECT_EQ(parsed["frames"], 3);
  EXPECT_EQ(parsed["ball"]["frames_visible"], 3);
  EXPECT_EQ(parsed["ball"]["recall"], 0.0);
  EXPECT_EQ(parsed["ball"]["error_m"]["count"], 0);
  for (const char* key : {"mean", "median", "p95", "max"}) {
    EXPECT_TRUE(parsed["ball"]["error_m"][key].is_null()) << key;
    EXPECT_TRUE(parsed["racket"]["position_error_m"][key].is_null()) << key;
    EXPECT_TRUE(parsed["racket"]["normal_error_deg"][key].is_null()) << key;
  }
  EXPECT_TRUE(parsed["racket"]["recall"].is_null());
  EXPECT_TRUE(parsed["strokes"]["accuracy"].is_null());
  EXPECT_EQ(parsed["strokes"]["labels"],
            (json{"STROKE_TYPE_COUNTER_HIT", "STROKE_TYPE_LEFT_SPIN", "STROKE_TYPE_RIGHT_SPIN",
                  "STROKE_TYPE_TOP_SPIN", "STROKE_TYPE_BACK_SPIN"}));
  ASSERT_EQ(parsed["strokes"]["confusion"].size(), 5u);
  for (const json& row : parsed["strokes"]["confusion"]) EXPECT_EQ(row, json({0, 0, 0, 0, 0}));
}

TEST(Truth, ParsesTheContractExample) {
  const std::string text =
      R"({"frame": 0, "timestamp_ns": 0,)"
      R"( "ball": {"position": [1, 2, 3], "velocity": [4, 5, 6], "spin": [7, 8, 9],)"
      R"( "visible_in": ["cam0", "cam2"]},)"
      R"( "racket": {"position": [0.1, 0.2, 0.3], "normal": [0, 0, 2], "speed": 1.2,)"
      R"( "visible_in": ["cam0", "cam1"]},)"
      R"( "stroke": {"type": "STROKE_TYPE_TOP_SPIN", "hit": false},)"
      R"( "events": [{"type": "bounce", "timestamp_ns": 0, "position": [1, 2, 0.02]}]})"
      "\n\n"
      R"({"frame": 1, "timestamp_ns": "1700000000006666667", "ball": {"position": [1, 2, 3],)"
      R"( "visible_in": []}, "racket": null, "stroke": null, "events": [], "future_key": 1})"
      "\r\n";
  const Result<std::vector<TruthFrame>> frames = ParseTruthFrames(text, "truth.jsonl", MakeRig());
  ASSERT_TRUE(frames.ok()) << frames.status().ToString();
  ASSERT_EQ(frames->size(), 2u);
  const TruthFrame& first = (*frames)[0];
  EXPECT_EQ(first.line, 1);
  EXPECT_EQ(first.ball->position, Vector3d(1, 2, 3));
  EXPECT_EQ(*first.ball->velocity, Vector3d(4, 5, 6));
  EXPECT_EQ(*first.ball->spin, Vector3d(7, 8, 9));
  EXPECT_EQ(first.ball->visible_in, (std::vector<std::string>{"cam0", "cam2"}));
  EXPECT_EQ(first.racket->normal, Vector3d(0, 0, 1));
  EXPECT_EQ(*first.racket->speed, 1.2);
  EXPECT_EQ(first.stroke->type, ttvision::v1::STROKE_TYPE_TOP_SPIN);
  EXPECT_FALSE(first.stroke->hit);
  ASSERT_EQ(first.events.size(), 1u);
  EXPECT_EQ(first.events[0].type, TruthEventType::kBounce);
  const TruthFrame& second = (*frames)[1];
  EXPECT_EQ(second.line, 3);
  EXPECT_EQ(second.timestamp_ns, 1'700'000'000'006'666'667);
  EXPECT_FALSE(second.ball->velocity.has_value());
  EXPECT_FALSE(second.racket || second.stroke);
}

TEST(Truth, MalformedLinesNameTheFileLineAndKey) {
  const std::string good = R"({"frame": 0, "timestamp_ns": 0, "ball": null})";
  const std::vector<std::pair<std::string, std::string>> cases = {
      {R"({"frame": 1, "timestamp_ns": 10, "ball": {"position": [1, 2]}})",
       "truth.jsonl:3: ball.position: expected an array of 3 numbers"},
      {R"({"frame": 1, "timestamp_ns": 10)", "truth.jsonl:3: not JSON"},
      {R"({"frame": 1})", "truth.jsonl:3: timestamp_ns: missing"},
      {R"({"frame": 1, "timestamp_ns": "12x"})", "truth.jsonl:3: timestamp_ns: expected"},
      {R"({"frame": 1, "timestamp_ns": 0})", "truth.jsonl:3: timestamp_ns: must increase"},
      {R"({"frame": 1, "timestamp_ns": 10, "ball": {"position": [1, 2, 3],)"
       R"( "visible_in": ["cam9"]}})",
       "truth.jsonl:3: ball.visible_in: no camera named \"cam9\""},
      {R"({"frame": 1, "timestamp_ns": 10, "ball": {"position": [1, 2, 3]}})",
       "truth.jsonl:3: ball.visible_in: missing"},
      {R"({"frame": 1, "timestamp_ns": 10, "stroke": {"type": "STROKE_TYPE_LOB"}})",
       "truth.jsonl:3: stroke.type: expected"},
      {R"({"frame": 1, "timestamp_ns": 10, "events": [{"type": "edge", "timestamp_ns": 5}]})",
       "truth.jsonl:3: events[0].type: expected bounce | net | hit"},
      {R"({"frame": 1, "timestamp_ns": 10, "racket": {"position": [0, 0, 0],)"
       R"( "normal": [0, 0, 0], "visible_in": []}})",
       "truth.jsonl:3: racket.normal: zero vector"},
      {"[1, 2]", "truth.jsonl:3: expected a JSON object"},
  };
  for (const auto& [line, expected] : cases) {
    const Result<std::vector<TruthFrame>> frames =
        ParseTruthFrames(good + "\n\n" + line + "\n", "truth.jsonl", MakeRig());
    ASSERT_FALSE(frames.ok()) << line;
    EXPECT_EQ(frames.status().message().rfind(expected, 0), 0u)
        << "got: " << frames.status().message();
  }
}

TEST(Results, ParsesEnvelopesSkipsBlankLinesAndOtherPayloads) {
  ttvision::v1::Envelope ball;
  ball.set_seq(1);
  ball.mutable_ball()->set_frame(12);
  ball.mutable_ball()->set_timestamp_ns(1'700'000'000'000'000'123ULL);
  ball.mutable_ball()->set_measured(true);
  ball.mutable_ball()->mutable_position()->set_x(0.25);
  ttvision::v1::Envelope prediction;
  prediction.mutable_prediction()->set_frame(12);
  ttvision::v1::Envelope racket;
  racket.mutable_racket()->set_timestamp_ns(5);
  racket.mutable_racket()->mutable_normal()->set_z(1.0);
  ttvision::v1::Envelope stroke;
  stroke.mutable_stroke()->set_type(ttvision::v1::STROKE_TYPE_BACK_SPIN);
  stroke.mutable_stroke()->add_probabilities(0.5f);
  const std::string text = EnvelopeToJson(ball) + "\n\n" + EnvelopeToJson(prediction) + "\n" +
                           EnvelopeToJson(racket) + "\n   \n" + EnvelopeToJson(stroke);
  const Result<std::vector<ResultRecord>> records = ParseResults(text, "out.jsonl");
  ASSERT_TRUE(records.ok()) << records.status().ToString();
  ASSERT_EQ(records->size(), 3u);
  EXPECT_EQ((*records)[0].kind, ResultKind::kBall);
  EXPECT_EQ((*records)[0].timestamp_ns, 1'700'000'000'000'000'123);
  EXPECT_EQ((*records)[0].frame, 12u);
  EXPECT_TRUE((*records)[0].measured);
  EXPECT_EQ((*records)[0].position, Vector3d(0.25, 0, 0));
  EXPECT_EQ((*records)[1].kind, ResultKind::kRacket);
  EXPECT_EQ((*records)[1].line, 4);
  EXPECT_FALSE((*records)[1].measured);
  EXPECT_EQ((*records)[1].normal, Vector3d(0, 0, 1));
  EXPECT_EQ((*records)[2].kind, ResultKind::kStroke);
  EXPECT_EQ((*records)[2].stroke_type, ttvision::v1::STROKE_TYPE_BACK_SPIN);
  EXPECT_EQ((*records)[2].probabilities, std::vector<double>{0.5});

  const Result<std::vector<ResultRecord>> bad =
      ParseResults(EnvelopeToJson(ball) + "\n\n{\"ball\": {\"bogus\": 1}}\n", "out.jsonl");
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.status().message().rfind("out.jsonl:3: not a ttvision.v1.Envelope", 0), 0u)
      << bad.status().message();
  EXPECT_FALSE(ParseResults("not json\n", "out.jsonl").ok());
}

TEST(Eval, ScoresADatasetFolderAndWritesPlots) {
  TempDir dir;
  const Rig rig = MakeRig();
  ASSERT_TRUE(WriteRig(rig, dir.File("rig.yaml")).ok());
  Throw flight;
  flight.a = Vector3d(0.0, 0.0, -9.81);
  std::string truth_text;
  std::string results_text;
  for (int i = 0; i < 30; ++i) {
    const int64_t t = FrameTime(i);
    json frame = {{"frame", i}, {"timestamp_ns", std::to_string(t)}};
    const Vector3d p = flight.At(Seconds(t));
    const Vector3d v = flight.VelocityAt(Seconds(t));
    frame["ball"] = {{"position", {p.x(), p.y(), p.z()}},
                     {"velocity", {v.x(), v.y(), v.z()}},
                     {"visible_in", {"cam0", "cam1"}}};
    frame["racket"] = {{"position", {-1.3, 0.0, 0.1}},
                       {"normal", {1.0, 0.0, 0.0}},
                       {"speed", 0.5},
                       {"visible_in", {"cam1", "cam2"}}};
    frame["stroke"] = i == 15 ? json{{"type", "STROKE_TYPE_COUNTER_HIT"}, {"hit", true}} : json();
    frame["events"] = json::array();
    truth_text += frame.dump() + "\n";

    ttvision::v1::Envelope envelope;
    envelope.set_seq(static_cast<uint64_t>(2 * i));
    auto* ball = envelope.mutable_ball();
    // A camera 3 ms behind cam0 (ahead on the last frame, where the truth would extrapolate).
    const int64_t t_ball = i < 29 ? t + 3'000'000 : t - 3'000'000;
    const Vector3d q = flight.At(Seconds(t_ball)) + Vector3d(0.0, 0.003, 0.004);
    ball->set_timestamp_ns(static_cast<uint64_t>(t_ball));
    ball->set_measured(true);
    ball->mutable_position()->set_x(q.x());
    ball->mutable_position()->set_y(q.y());
    ball->mutable_position()->set_z(q.z());
    results_text += EnvelopeToJson(envelope) + "\n";
    ttvision::v1::Envelope racket;
    racket.set_seq(static_cast<uint64_t>(2 * i + 1));
    racket.mutable_racket()->set_timestamp_ns(static_cast<uint64_t>(t));
    racket.mutable_racket()->set_measured(i % 2 == 0);
    racket.mutable_racket()->mutable_position()->set_x(-1.3);
    racket.mutable_racket()->mutable_position()->set_z(0.11);
    racket.mutable_racket()->mutable_normal()->set_x(1.0);
    results_text += EnvelopeToJson(racket) + "\n";
  }
  ttvision::v1::Envelope stroke;
  stroke.mutable_stroke()->set_timestamp_ns(static_cast<uint64_t>(FrameTime(16)));
  stroke.mutable_stroke()->set_type(ttvision::v1::STROKE_TYPE_COUNTER_HIT);
  results_text += EnvelopeToJson(stroke) + "\n";
  WriteText(dir.File("truth.jsonl"), truth_text);
  WriteText(dir.File("results.jsonl"), results_text);

  const Result<Truth> truth = ReadTruth(dir.path());
  ASSERT_TRUE(truth.ok()) << truth.status().ToString();
  EXPECT_EQ(truth->frames.size(), 30u);
  EXPECT_EQ(truth->rig.frame_rate, kRate);
  const Result<std::vector<ResultRecord>> results = ReadResults(dir.File("results.jsonl"));
  ASSERT_TRUE(results.ok()) << results.status().ToString();
  EvalReport report = MustEvaluate(*truth, *results);
  report.dataset = dir.path();
  report.results = dir.File("results.jsonl");
  EXPECT_EQ(report.ball.frames_measured, 30u);
  EXPECT_NEAR(*report.ball.position_error_m.max, 0.005, 1e-9);
  EXPECT_NEAR(*report.ball.position_error_m.mean, 0.005, 1e-9);
  EXPECT_EQ(report.racket.results, 15u);
  EXPECT_EQ(report.racket.frames_measured, 15u);
  EXPECT_NEAR(*report.racket.recall, 0.5, 1e-15);
  EXPECT_NEAR(*report.racket.position_error_m.mean, 0.01, 1e-12);
  EXPECT_NEAR(*report.racket.normal_error_deg.max, 0.0, 1e-12);
  EXPECT_EQ(report.strokes.matched, 1u);
  EXPECT_EQ(*report.strokes.accuracy, 1.0);

  const json parsed = json::parse(FormatReportJson(report));
  EXPECT_EQ(parsed["results"], dir.File("results.jsonl"));
  EXPECT_EQ(parsed["strokes"]["confusion"][0][0], 1);

  const Result<std::vector<std::string>> plots = WritePlots(report, dir.File("plots"));
  ASSERT_TRUE(plots.ok()) << plots.status().ToString();
  ASSERT_EQ(plots->size(), 5u);
  EXPECT_NE(plots->back().find("racket_error_by_speed.png"), std::string::npos);
  size_t binned = 0;
  for (const RacketSpeedBin& bin : report.racket.by_speed) binned += bin.frames_measured;
  EXPECT_EQ(binned, report.racket.frames_measured);
  for (const std::string& path : *plots) {
    const Result<std::string> png = ReadFileToString(path);
    ASSERT_TRUE(png.ok()) << path;
    EXPECT_EQ(png->substr(0, 4), "\x89PNG") << path;
  }

  // A line of results.jsonl that is not an Envelope, a missing truth.jsonl, a missing rig.yaml.
  WriteText(dir.File("bad.jsonl"), results_text + "{\"seq\": \"x\"}\n");
  const Result<std::vector<ResultRecord>> bad = ReadResults(dir.File("bad.jsonl"));
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("bad.jsonl:62:"), std::string::npos)
      << bad.status().message();
  fs::remove(dir.File("truth.jsonl"));
  Result<Truth> missing = ReadTruth(dir.path());
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.status().message().find("truth.jsonl: missing"), std::string::npos);
  WriteText(dir.File("truth.jsonl"), truth_text);
  fs::remove(dir.File("rig.yaml"));
  missing = ReadTruth(dir.path());
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.status().message().find("rig.yaml: missing"), std::string::npos);
}

}  // namespace
}  // namespace ttv

namespace ttv {
namespace {

TEST(Eval, ScoresThePredictionIssuedBeforeEachBounce) {
  const int64_t t_bounce = FrameTime(25) + 3'000'000;
  const Vector3d at_bounce(-0.5, 0.1, 0.02);
  const Vector3d v_in(-5.0, 0.2, -3.0);
  const Vector3d v_out(-4.5, 0.2, 2.4);
  const auto ball_at = [&](int64_t t) {
    const double dt = static_cast<double>(t - t_bounce) * 1e-9;
    return t < t_bounce ? Vector3d(at_bounce + v_in * dt) : Vector3d(at_bounce + v_out * dt);
  };
  Truth truth;
  truth.rig = MakeRig();
  for (int i = 0; i < 70; ++i) {
    TruthFrame frame;
    frame.frame = i;
    frame.timestamp_ns = FrameTime(i);
    TruthBall ball;
    ball.position = ball_at(frame.timestamp_ns);
    ball.velocity = frame.timestamp_ns < t_bounce ? v_in : v_out;
    ball.visible_in = {"cam1", "cam2"};
    frame.ball = ball;
    if (i == 26) frame.events.push_back({TruthEventType::kBounce, t_bounce, at_bounce, {}, {}});
    truth.frames.push_back(frame);
  }
  std::vector<PredictionRecord> predictions;
  std::vector<ResultRecord> results;
  for (int i = 0; i < 30; ++i) {
    PredictionRecord prediction;
    prediction.timestamp_ns = FrameTime(i);
    prediction.track_id = 1;
    prediction.next_bounce =
        PredictionRecord::Point{t_bounce + 2'000'000, at_bounce + Vector3d(0.01, 0.005, 0.0)};
    for (int k = 1; k <= 60; ++k) {
      const int64_t t = FrameTime(i) + k * kPeriod;
      prediction.path.push_back({t, ball_at(t) + Vector3d(0.0, 0.0, 0.02)});
    }
    predictions.push_back(prediction);
    ResultRecord ball = BallResult(FrameTime(i), ball_at(FrameTime(i)));
    ball.track_id = 1;
    results.push_back(ball);
  }
  EvalReport report = MustEvaluate(truth, results, {}, predictions);
  PredictionScore& score = report.prediction;
  EXPECT_EQ(score.predictions, 30u);
  EXPECT_EQ(score.bounces, 1u);
  EXPECT_EQ(score.scored, 1u);
  ASSERT_EQ(score.landing_errors_m.size(), 1u);
  EXPECT_NEAR(score.landing_errors_m[0], std::hypot(0.01, 0.005), 1e-12);
  EXPECT_NEAR(score.bounce_time_errors_ms[0], 2.0, 1e-9);
  ASSERT_EQ(score.path_errors_m.size(), 1u);
  EXPECT_NEAR(score.path_errors_m[0], 0.02, 1e-9);  // 0.3 s after: interpolated between points
  EXPECT_NEAR(*score.landing_error_m.median, std::hypot(0.01, 0.005), 1e-12);
  const json parsed = json::parse(FormatReportJson(report));
  EXPECT_EQ(parsed["prediction"]["scored"], 1);
  EXPECT_NEAR(parsed["prediction"]["bounce_time_error_ms"]["median"].get<double>(), 2.0, 1e-9);

  // The ball at the bounce belongs to another track: that track made no prediction.
  for (ResultRecord& ball : results) ball.track_id = 2;
  ResultRecord at = BallResult(t_bounce, at_bounce);
  at.track_id = 2;
  results.push_back(at);
  EXPECT_EQ(MustEvaluate(truth, results, {}, predictions).prediction.scored, 0u);
  // No prediction within a frame period of 200 ms before.
  results.clear();
  predictions.erase(predictions.begin() + 3, predictions.begin() + 8);
  EXPECT_EQ(MustEvaluate(truth, results, {}, predictions).prediction.scored, 0u);
}

TEST(Results, CollectsPredictionsWhenAsked) {
  ttvision::v1::Envelope prediction;
  auto* p = prediction.mutable_prediction();
  p->set_frame(12);
  p->set_timestamp_ns(100);
  p->set_track_id(3);
  p->mutable_next_bounce()->set_timestamp_ns(150);
  p->mutable_next_bounce()->mutable_position()->set_x(0.5);
  p->add_path()->set_timestamp_ns(110);
  ttvision::v1::Envelope ball;
  ball.mutable_ball()->set_track_id(3);
  const std::string text = EnvelopeToJson(ball) + "\n" + EnvelopeToJson(prediction) + "\n";
  std::vector<PredictionRecord> predictions;
  const Result<std::vector<ResultRecord>> records = ParseResults(text, "out.jsonl", &predictions);
  ASSERT_TRUE(records.ok()) << records.status().ToString();
  ASSERT_EQ(records->size(), 1u);
  EXPECT_EQ((*records)[0].track_id, 3u);
  ASSERT_EQ(predictions.size(), 1u);
  EXPECT_EQ(predictions[0].line, 2);
  EXPECT_EQ(predictions[0].track_id, 3u);
  EXPECT_EQ(predictions[0].timestamp_ns, 100);
  ASSERT_TRUE(predictions[0].next_bounce.has_value());
  EXPECT_EQ(predictions[0].next_bounce->timestamp_ns, 150);
  EXPECT_EQ(predictions[0].next_bounce->position.x(), 0.5);
  ASSERT_EQ(predictions[0].path.size(), 1u);
}

}  // namespace
}  // namespace ttv

namespace ttv {
namespace {

// Labels of three frames of a one-camera folder, and marks: a hit at 2 px, one at 5 px that a
// later frame revised to 0.5 px, a mark on a frame without the ball (a false positive).
// Measured bounces against the truth's table bounces: in play only, nearest within the gate,
// position and speed errors, false bounces, and the parser of /bounce payloads.
TEST(EvalBounces, MatchesBouncesInPlayAndScoresPositionAndSpeed) {
  Truth truth;
  truth.rig = MakeRig();
  for (int k = 0; k < 100; ++k) {
    TruthFrame f;
    f.frame = k;
    f.timestamp_ns = FrameTime(k);
    truth.frames.push_back(f);
  }
  auto bounce = [&](int frame, Vector3d p, Vector3d vin, Vector3d vout) {
    TruthEvent e;
    e.type = TruthEventType::kBounce;
    e.timestamp_ns = FrameTime(frame) - kPeriod / 2;
    e.position = p;
    e.velocity_in = vin;
    e.velocity_out = vout;
    truth.frames[static_cast<size_t>(frame)].events.push_back(e);
    return e.timestamp_ns;
  };
  const int64_t t1 = bounce(10, {-0.6, 0.2, 0.02}, {-6.0, 0.0, -2.0}, {-5.0, 0.0, 1.8});
  const int64_t t2 = bounce(40, {0.8, -0.3, 0.02}, {4.0, 3.0, -2.5}, {3.2, 2.4, 2.2});  // 5 m/s in
  bounce(70, {0.1, 0.0, 0.02}, {0.3, 0.0, -0.5}, {0.25, 0.0, 0.4});                   // a dribble
  bounce(90, {-0.2, 0.1, 0.02}, {-3.0, 0.0, -2.0}, {-2.5, 0.0, 1.5});                 // missed
  // Two bounce results (one 2 cm off with the speeds 2 % and 4 % off, one exact), one on the
  // dribble (not scored), one where nothing bounced.
  std::string jsonl;
  auto add = [&](int64_t t, Vector3d p, double sin, double sout, double sigma) {
    ttvision::v1::Envelope e;
    ttvision::v1::Bounce* b = e.mutable_bounce();
    b->set_timestamp_ns(static_cast<uint64_t>(t));
    b->mutable_position()->set_x(p.x());
    b->mutable_position()->set_y(p.y());
    b->mutable_position()->set_z(p.z());
    b->set_position_sigma_x_m(sigma);
    b->set_position_sigma_y_m(sigma);
    b->set_speed_in_mps(sin);
    b->set_speed_out_mps(sout);
    b->set_monocular(true);
    b->set_camera("cam0");
    jsonl += EnvelopeToJson(e) + "\n";
  };
  add(t1 + 3'000'000, {-0.6, 0.22, 0.02}, 6.12, 4.8, 0.03);
  add(t2, {0.8, -0.3, 0.02}, 5.0, 4.0, 0.01);
  add(FrameTime(70), {0.1, 0.0, 0.02}, 0.3, 0.2, 0.01);
  add(FrameTime(55), {0.0, 0.0, 0.02}, 3.0, 3.0, 0.01);
  std::vector<PredictionRecord> predictions;
  std::vector<BounceRecord> bounces;
  const Result<std::vector<ResultRecord>> results = ParseResults(jsonl, "out.jsonl", &predictions, &bounces);
  ASSERT_TRUE(results.ok()) << results.status().ToString();
  ASSERT_EQ(bounces.size(), 4u);
  EXPECT_TRUE(bounces[0].monocular);
  EXPECT_EQ(bounces[0].camera, "cam0");
  const Result<EvalReport> report = Evaluate(EvalOptions(), truth, *results, predictions, bounces);
  ASSERT_TRUE(report.ok()) << report.status().ToString();
  const BounceScore& b = report->bounces;
  EXPECT_EQ(b.results, 4u);
  EXPECT_EQ(b.bounces, 3u);  // the dribble is not in play
  EXPECT_EQ(b.matched, 2u);
  EXPECT_EQ(b.false_bounces, 1u);
  EXPECT_NEAR(*b.recall, 2.0 / 3.0, 1e-12);
  EXPECT_NEAR(*b.position_error_m.max, 0.02, 1e-9);
  EXPECT_NEAR(*b.speed_in_error.max, 0.02, 1e-9);
  EXPECT_NEAR(*b.speed_out_error.max, 0.04, 1e-9);
  EXPECT_NEAR(*b.within_1_sigma, 1.0, 1e-12);
  const json formatted = json::parse(FormatReportJson(*report));
  EXPECT_EQ(formatted["bounces"]["matched"], 2);
  EXPECT_EQ(formatted["bounces"]["false_bounces"], 1);
}

TEST(Eval2d, ScoresMarksWithRevisionsLikeTheScorer) {
  TempDir dir;
  const fs::path images = fs::path(dir.path()) / "frames" / "clipA";
  fs::create_directories(images);
  const std::string labels = (fs::path(dir.path()) / "labels.csv").string();
  ASSERT_TRUE(WriteFileAtomically(labels,
                                  "clip,frame_file,visible,u,v,radius_px\n"
                                  "clipA,frames/clipA/0000.png,-1,,,\n"
                                  "clipA,frames/clipA/0001.png,1,100,50,3\n"
                                  "clipA,frames/clipA/0002.png,1,120,52,3\n"
                                  "clipA,frames/clipA/0003.png,0,,,\n").ok());
  auto line = [](uint64_t frame, double u, double v, std::optional<std::pair<uint64_t, double>> revision) {
    ttvision::v1::Envelope e;
    auto* o = e.mutable_observations();
    o->set_camera("cam0");
    o->set_frame(frame);
    auto* b = o->add_balls();
    b->mutable_center()->set_u(u);
    b->mutable_center()->set_v(v);
    b->set_is_ball(true);
    b->set_score(0.9);
    if (revision) {
      auto* r = o->add_revisions();
      r->set_frame(revision->first);
      r->mutable_ball()->mutable_center()->set_u(revision->second);
      r->mutable_ball()->mutable_center()->set_v(52.0);
      r->mutable_ball()->set_is_ball(true);
    }
    return EnvelopeToJson(e) + "\n";
  };
  const std::string results = (fs::path(dir.path()) / "out.jsonl").string();
  ASSERT_TRUE(WriteFileAtomically(results, line(1, 102, 50, std::nullopt) + line(2, 125, 52, std::nullopt) +
                                               line(3, 300, 40, std::make_pair(uint64_t{2}, 120.5)))
                  .ok());
  const Result<std::vector<Label2d>> read = ReadLabels2d(labels, images.string());
  ASSERT_TRUE(read.ok()) << read.status().ToString();
  ASSERT_EQ(read->size(), 4u);
  EXPECT_EQ((*read)[2].camera, "cam0");
  EXPECT_EQ((*read)[2].frame, 2u);
  for (const bool causal : {false, true}) {
    const auto marks = ReadMarks2d(results, causal);
    ASSERT_TRUE(marks.ok());
    const Report2d report = Score2dMarks(*read, *marks, 10.0, causal);
    const Score2d& s = report.overall;
    EXPECT_EQ(s.scored_frames, 3);
    EXPECT_EQ(s.visible_frames, 2);
    EXPECT_EQ(s.hit6, 2);
    EXPECT_EQ(s.hit3, causal ? 1 : 2);
    EXPECT_EQ(s.false_positives, 1);
    ASSERT_EQ(s.errors_px.size(), 2u);
    EXPECT_NEAR(s.errors_px[1], causal ? 5.0 : 0.5, 1e-9);
    EXPECT_EQ(report.clips.at("clipA").hit6, 2);
    EXPECT_NE(FormatReport2dJson(report).find("\"recall_6px\": 1"), std::string::npos);
  }
  const std::string csv = FormatDetectionsCsv(*read, *ReadMarks2d(results, false));
  EXPECT_NE(csv.find("clipA,frames/clipA/0002.png,120.5,52"), std::string::npos);
}

TEST(Eval2d, BadLabelsNameTheLine) {
  TempDir dir;
  const std::string labels = (fs::path(dir.path()) / "labels.csv").string();
  ASSERT_TRUE(WriteFileAtomically(labels, "clip,frame_file,visible,u,v\nc,a/0001.png,1,x,3\n").ok());
  const auto read = ReadLabels2d(labels, dir.path());
  ASSERT_FALSE(read.ok());
  EXPECT_NE(read.status().message().find("labels.csv:2"), std::string::npos);
}

}  // namespace
}  // namespace ttv
