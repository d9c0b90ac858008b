// `ttvision process` end to end: the real binary on a simulated dataset, scored by `ttvision
// eval`; determinism; bad datasets and options.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "calib/table_corners.h"
#include "cli_harness.h"
#include "sim/rig_presets.h"

namespace {

namespace fs = std::filesystem;

using ttv::testing::Lines;
using ttv::testing::RunResult;
using ttv::testing::Slurp;

RunResult Ttvision(const fs::path& dir, const std::string& args) { return ttv::testing::RunTtvision(dir, args); }

// One dataset for the suite, made once for all its tests (SharedFixture) and only read: 2.5 s of
// the robot's balls at 640x512 (sensor noise, drift, distractors, unsynchronised cameras as the
// scenario has them), at dir_/ds.
class Process : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = fs::temp_directory_path() / ("ttv_process_test_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
    const std::string simulate = "simulate --scenario ball_flights --duration 2.5 --size 640x512 --out ";
    std::string error;
    const fs::path shared = ttv::testing::SharedFixture("process_ball_flights", simulate, [&](const fs::path& out) {
      const RunResult run = Ttvision(dir_, simulate + (out / "ds").string());
      error = run.err;
      return run.exit_code == 0;
    });
    ASSERT_FALSE(shared.empty()) << error;
    fs::create_directory_symlink(shared / "ds", dir_ / "ds");
  }
  static void TearDownTestSuite() { fs::remove_all(dir_); }
  static fs::path dir_;
};
fs::path Process::dir_;

// `simulate --truth-only`, `process` and `eval` of one scenario (`scenario`: its options) in
// `dir`, files named after `name`: eval's output, empty after a failure (reported).
std::string ScoreScenario(const fs::path& dir, const std::string& scenario, const std::string& name,
                          const fs::path& results) {
  const fs::path truth = dir / (name + "_truth");
  RunResult run = Ttvision(dir, "simulate" + scenario + " --truth-only --out " + truth.string());
  if (run.exit_code != 0) return ADD_FAILURE() << "simulate: " << run.err, "";
  run = Ttvision(dir, "process" + scenario + " --no-observations --out " + results.string());
  if (run.exit_code != 0) return ADD_FAILURE() << "process: " << run.err, "";
  run = Ttvision(dir, "eval " + truth.string() + " --results " + results.string());
  if (run.exit_code != 0) return ADD_FAILURE() << "eval: " << run.err, "";
  return run.out;
}

TEST_F(Process, FindsTheBallAccuratelyAndIsDeterministic) {
  const fs::path a = dir_ / "a.jsonl", b = dir_ / "b.jsonl";
  RunResult run = Ttvision(dir_, "process " + (dir_ / "ds").string() + " --out " + a.string());
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_TRUE(run.err.empty()) << "quiet when piped: " << run.err;
  EXPECT_NE(run.out.find("processed"), std::string::npos);
  ASSERT_EQ(Ttvision(dir_, "process " + (dir_ / "ds").string() + " --out " + b.string()).exit_code, 0);
  EXPECT_EQ(Slurp(a), Slurp(b)) << "process must be deterministic";

  // Every line is an Envelope with a payload; observations name the rig's cameras.
  std::ifstream in(a);
  std::string line;
  size_t balls = 0, predictions = 0, observations = 0, racket_observations = 0;
  while (std::getline(in, line)) {
    const YAML::Node e = YAML::Load(line);
    if (e["ball"]) ++balls;
    if (e["prediction"]) {
      ++predictions;
      EXPECT_GE(e["prediction"]["path"].size(), 50u);
    }
    if (e["observations"]) {
      ++observations;
      const std::string camera = e["observations"]["camera"].as<std::string>();
      if (camera == "cam2" || camera == "cam3") {
        ++racket_observations;  // the racket cameras report no balls
        EXPECT_EQ(e["observations"]["balls"].size(), 0u) << line;
      } else {
        EXPECT_TRUE(camera == "cam0" || camera == "cam1") << camera;
      }
    }
  }
  EXPECT_GT(balls, 50u);
  EXPECT_GT(predictions, 30u);
  EXPECT_GT(observations, 500u);
  EXPECT_GT(racket_observations, 300u);

  // Floors well below what the pipeline measures (README figures), to catch regressions.
  run = Ttvision(dir_, "eval " + (dir_ / "ds").string() + " --results " + a.string());
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const YAML::Node report = YAML::Load(run.out);
  EXPECT_GT(report["ball"]["frames_visible"].as<int>(), 40);
  EXPECT_GE(report["ball"]["recall"].as<double>(), 0.9) << run.out;
  EXPECT_LE(report["ball"]["false_positives"].as<int>(), 2) << run.out;
  EXPECT_LE(report["ball"]["error_m"]["median"].as<double>(), 0.004) << run.out;
}

TEST_F(Process, OptionsSelectTheEllipseFitsAndShadowCorrection) {
  for (const char* options : {"--centre-method seed_lsq", "--centre-method fit_ellipse",
                              "--centre-method ams", "--centre-method direct",
                              "--no-shadow-correction --no-roi"}) {
    const fs::path out = dir_ / "opt.jsonl";
    const RunResult run = Ttvision(dir_, "process " + (dir_ / "ds").string() + " --frames 60 --out " +
                                             out.string() + " " + options);
    EXPECT_EQ(run.exit_code, 0) << options << ": " << run.err;
    EXPECT_GT(Lines(Slurp(out)), 60u) << options;
  }
}

TEST_F(Process, BadInputGivesOneLineNamingTheProblem) {
  RunResult run = Ttvision(dir_, "process " + (dir_ / "nowhere").string() + " --out " + (dir_ / "x.jsonl").string());
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_EQ(Lines(run.err), 1u) << run.err;
  EXPECT_NE(run.err.find("not a dataset folder"), std::string::npos) << run.err;

  run = Ttvision(dir_, "process " + (dir_ / "ds").string());
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("--out"), std::string::npos) << run.err;

  run = Ttvision(dir_, "process " + (dir_ / "ds").string() + " --centre-method hough --out " +
                           (dir_ / "x.jsonl").string());
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("hough"), std::string::npos) << run.err;

  // A broken frames.csv names its file and line; nothing is written.
  const fs::path broken = dir_ / "broken";
  fs::create_directories(broken);
  fs::copy_file(dir_ / "ds" / "rig.yaml", broken / "rig.yaml");
  std::ofstream(broken / "frames.csv") << "frame,cam0_ns,cam1_ns,cam2_ns,cam3_ns\n0,1,2,3,4\n1,5,x,7,8\n";
  run = Ttvision(dir_, "process " + broken.string() + " --out " + (dir_ / "y.jsonl").string());
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_EQ(Lines(run.err), 1u) << run.err;
  EXPECT_NE(run.err.find("frames.csv:3: timestamp 'x' of cam1"), std::string::npos) << run.err;
  EXPECT_FALSE(fs::exists(dir_ / "y.jsonl"));

  // A missing image is a failure naming the file; no half-written results.
  std::ofstream(broken / "frames.csv") << "frame,cam0_ns,cam1_ns,cam2_ns,cam3_ns\n0,1,2,3,4\n";
  run = Ttvision(dir_, "process " + broken.string() + " --out " + (dir_ / "y.jsonl").string());
  EXPECT_EQ(run.exit_code, 1);
  EXPECT_NE(run.err.find("cam0/000000.png"), std::string::npos) << run.err;
  EXPECT_FALSE(fs::exists(dir_ / "y.jsonl"));

  // A config with a bad ball section is refused with file, line and key.
  const fs::path config = dir_ / "bad.yaml";
  std::ofstream(config) << "ball:\n  detector:\n    centre_method: hough\n";
  run = Ttvision(dir_, "process " + (dir_ / "ds").string() + " --config " + config.string() + " --out " +
                           (dir_ / "z.jsonl").string());
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("bad.yaml:3: ball.detector.centre_method"), std::string::npos) << run.err;

  std::ofstream(config) << "racket:\n  pose:\n    max_rms_px: -1\n";
  run = Ttvision(dir_, "process " + (dir_ / "ds").string() + " --config " + config.string() + " --out " +
                           (dir_ / "z.jsonl").string());
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("racket.pose.max_rms_px"), std::string::npos) << run.err;

  run = Ttvision(dir_, "process " + (dir_ / "ds").string() + " --racket-fit hough --out " + (dir_ / "z.jsonl").string());
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("hough"), std::string::npos) << run.err;

  run = Ttvision(dir_, "process " + (dir_ / "ds").string() + " --scenario strokes --out " + (dir_ / "z.jsonl").string());
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("one of them"), std::string::npos) << run.err;
  run = Ttvision(dir_, "process --scenario no_such_scenario --out " + (dir_ / "z.jsonl").string());
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("no_such_scenario"), std::string::npos) << run.err;
  EXPECT_FALSE(fs::exists(dir_ / "z.jsonl"));
}

// The racket: the scenario rendered in memory is the dataset `simulate` writes, frame for frame.
TEST_F(Process, ScenarioInMemoryEqualsItsDataset) {
  const std::string scenario = " --scenario racket_poses --duration 0.4 --size 640x512";
  ASSERT_EQ(Ttvision(dir_, "simulate" + scenario + " --out " + (dir_ / "rp").string()).exit_code, 0);
  const fs::path a = dir_ / "rp_a.jsonl", b = dir_ / "rp_b.jsonl";
  RunResult run = Ttvision(dir_, "process " + (dir_ / "rp").string() + " --out " + a.string());
  ASSERT_EQ(run.exit_code, 0) << run.err;
  run = Ttvision(dir_, "process" + scenario + " --out " + b.string());
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_EQ(Slurp(a), Slurp(b));
  EXPECT_NE(Slurp(a).find("\"racket\""), std::string::npos);
}

// Floors well below the README's racket figures (which are at 1280x1024; here 640x512, where a
// pixel is twice as many millimetres).
TEST_F(Process, RacketPosesAreAccurate) {
  const std::string scenario = " --scenario racket_poses --duration 2 --size 640x512";
  ASSERT_EQ(Ttvision(dir_, "simulate" + scenario + " --truth-only --out " + (dir_ / "rp_truth").string()).exit_code, 0);
  EXPECT_FALSE(fs::exists(dir_ / "rp_truth" / "cam0"));  // no images
  const fs::path out = dir_ / "rp.jsonl";
  RunResult run = Ttvision(dir_, "process" + scenario + " --no-observations --compare-ellipse-fits --out " + out.string());
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_NE(run.out.find("overlap degree D"), std::string::npos) << run.out;
  run = Ttvision(dir_, "eval " + (dir_ / "rp_truth").string() + " --results " + out.string());
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const YAML::Node racket = YAML::Load(run.out)["racket"];
  EXPECT_GT(racket["frames_visible"].as<int>(), 250) << run.out;
  EXPECT_GE(racket["recall"].as<double>(), 0.97) << run.out;
  EXPECT_LE(racket["false_positives"].as<int>(), 2) << run.out;
  EXPECT_LE(racket["position_error_m"]["mean"].as<double>(), 0.003) << run.out;
  EXPECT_LE(racket["position_error_m"]["max"].as<double>(), 0.015) << run.out;
  EXPECT_LE(racket["normal_error_deg"]["mean"].as<double>(), 2.5) << run.out;
  EXPECT_GT(racket["orientation_results"].as<int>(), 200) << run.out;
  EXPECT_LE(racket["tip_error_deg"]["mean"].as<double>(), 5.0) << run.out;
}

// Issue 26's unusual rackets at a small size: coloured rubbers found with the default config (the
// red prior; the colour learnt), a small blade, under- and overexposure, side light and a glossy
// rubber, each pose with the next look. eval reports each look.
TEST_F(Process, UnusualRacketsAndLearntRubberColours) {
  const fs::path scenario = dir_ / "looks.yaml";
  std::ofstream(scenario) << "type: racket_poses\nracket_poses: 14\npose_hold_s: 0.1\nseed: 26\n"
                             "racket_looks: [blue, underexposed, violet, blade_small, green, glossy, light_side]\n"
                             "rig:\n  preset: corners4\n  image_width: 640\n  image_height: 512\n  frame_rate: 150\n";
  const fs::path out = dir_ / "lk.jsonl";
  const std::string eval = ScoreScenario(dir_, " --scenario " + scenario.string(), "lk", out);
  ASSERT_FALSE(eval.empty());
  const YAML::Node racket = YAML::Load(eval)["racket"];
  EXPECT_GE(racket["recall"].as<double>(), 0.95) << eval;
  EXPECT_EQ(racket["false_positives"].as<int>(), 0) << eval;
  EXPECT_LE(racket["position_error_m"]["max"].as<double>(), 0.01) << eval;
  const YAML::Node by_look = racket["by_look"];
  for (const char* look : {"blue", "underexposed", "violet", "blade_small", "green", "glossy", "light_side"}) {
    ASSERT_TRUE(by_look[look]) << look << "\n" << eval;
    EXPECT_GE(by_look[look]["recall"].as<double>(), 0.9) << look << "\n" << eval;
  }
  // The poses name the colour the cameras found.
  const std::string results = Slurp(out);
  for (const char* colour : {"\"rubberColour\":\"blue\"", "\"rubberColour\":\"violet\"", "\"rubberColour\":\"green\"",
                             "\"rubberColour\":\"red\""}) {
    EXPECT_NE(results.find(colour), std::string::npos) << colour;
  }
}

TEST_F(Process, RacketDuringStrokesIsTrackedBySpeed) {
  const fs::path out = dir_ / "st.jsonl";
  const std::string eval = ScoreScenario(dir_, " --scenario strokes --duration 4 --size 640x512", "st", out);
  ASSERT_FALSE(eval.empty());
  const YAML::Node racket = YAML::Load(eval)["racket"];
  EXPECT_GE(racket["recall"].as<double>(), 0.95) << eval;
  EXPECT_LE(racket["position_error_m"]["mean"].as<double>(), 0.012) << eval;
  EXPECT_LE(racket["normal_error_deg"]["mean"].as<double>(), 6.0) << eval;
  EXPECT_LE(racket["below_3_mps"]["position_error_m"]["mean"].as<double>(), 0.006) << eval;
  ASSERT_EQ(racket["by_speed"].size(), 5u) << eval;
  EXPECT_GT(racket["by_speed"][0]["frames_visible"].as<int>() + racket["by_speed"][1]["frames_visible"].as<int>(), 100);
  // The pipeline classifies the strokes online (no ball: at the swing's peak speed).
  const YAML::Node strokes = YAML::Load(eval)["strokes"];
  ASSERT_GE(strokes["truth"].as<int>(), 2) << eval;
  EXPECT_GE(strokes["matched"].as<int>(), strokes["truth"].as<int>() - 1) << eval;
  EXPECT_EQ(strokes["duplicates"].as<int>(), 0) << eval;
  EXPECT_NE(Slurp(out).find("STROKE_TRIGGER_PEAK_SPEED"), std::string::npos);
}

}  // namespace

namespace {

// A folder of plain numbered images (a phone's frames, say): a white ball's streak crossing a grey
// floor past a still white logo. `process --camera-only` reads it as one camera and `eval
// --labels` scores the 2D marks against the streaks' middles.
TEST(ProcessCameraOnly, ImageFolderGivesTheBallsTwoDimensionalTrack) {
  const fs::path dir = fs::temp_directory_path() / ("ttv_camera_only_" + std::to_string(::getpid()));
  const fs::path frames = dir / "frames" / "clip";
  fs::create_directories(frames);
  std::ostringstream labels;
  labels << "clip,frame_file,visible,u,v,radius_px\n";
  auto at = [](double t) { return cv::Point2d(30.0 + 16.0 * t, 80.0 + 3.0 * t + 0.3 * t * t); };
  for (int k = 0; k < 16; ++k) {
    cv::Mat image(240, 320, CV_8UC3, cv::Scalar(60, 60, 60));
    cv::rectangle(image, cv::Rect(240, 30, 40, 14), cv::Scalar(240, 240, 240), cv::FILLED);
    const cv::Point2d a = at(k), b = at(k + 0.5);
    cv::line(image, cv::Point(static_cast<int>(a.x * 16), static_cast<int>(a.y * 16)),
             cv::Point(static_cast<int>(b.x * 16), static_cast<int>(b.y * 16)), cv::Scalar(235, 235, 235), 5,
             cv::LINE_AA, 4);
    char name[16];
    std::snprintf(name, sizeof(name), "%04d.png", k);
    ASSERT_TRUE(cv::imwrite((frames / name).string(), image));
    const cv::Point2d mid = 0.5 * (a + b);
    labels << "clip,frames/clip/" << name << ",1," << mid.x << "," << mid.y << ",2.5\n";
  }
  std::ofstream(dir / "labels.csv") << labels.str();
  const RunResult run = Ttvision(dir, "process " + frames.string() + " --camera-only --colour white "
                                      "--no-shadow-correction --fps 60 --out " + (dir / "out.jsonl").string());
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const RunResult scored = Ttvision(dir, "eval " + frames.string() + " --labels " + (dir / "labels.csv").string() +
                                         " --results " + (dir / "out.jsonl").string());
  ASSERT_EQ(scored.exit_code, 0) << scored.err;
  const YAML::Node report = YAML::Load(scored.out);
  // Frames 0-1 fill the three-frame difference; the track is marked from its third blob and then
  // names the two before it.
  EXPECT_GE(report["overall"]["recall_3px"].as<double>(), 0.8) << scored.out;
  EXPECT_EQ(report["overall"]["false_positives"].as<int>(), 0) << scored.out;
  EXPECT_LT(report["overall"]["median_err_px"].as<double>(), 1.0) << scored.out;
  EXPECT_EQ(report["cameras"]["cam0"]["visible_frames"].as<int>(), 16);
  // A folder whose first image is not numbered 0 is refused, naming it.
  fs::rename(frames / "0000.png", dir / "0000.png");
  const RunResult bad = Ttvision(dir, "process " + frames.string() + " --camera-only --out " + (dir / "x.jsonl").string());
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.err.find("0001.png"), std::string::npos) << bad.err;
  fs::remove_all(dir);
}


// The broadcast hard case end to end: one H.264 camera, a white ball about 5 px across, white
// clothes; its 2D track scored against the simulator's 2D labels and its monocular bounces
// against the truth; then the same video as a coach's plain phone file, registered to the table
// by its corners.
TEST(ProcessCameraOnly, BroadcastRallyGivesTheTrackAndMonocularBounces) {
  const fs::path dir = fs::temp_directory_path() / ("ttv_broadcast_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string ds = (dir / "ds").string();
  const RunResult simulated = Ttvision(dir, "simulate --scenario ball_broadcast --duration 6 --out " + ds);
  ASSERT_EQ(simulated.exit_code, 0) << simulated.err;
  ASSERT_TRUE(fs::exists(dir / "ds" / "cam0.mkv"));
  const std::string out = (dir / "out.jsonl").string();
  const RunResult run = Ttvision(dir, "process " + ds + " --camera-only --colour white --no-shadow-correction --out " + out);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const RunResult scored = Ttvision(dir, "eval " + ds + " --labels " + ds + "/labels_2d.csv --results " + out);
  ASSERT_EQ(scored.exit_code, 0) << scored.err;
  const YAML::Node report = YAML::Load(scored.out);
  EXPECT_GE(report["overall"]["recall_6px"].as<double>(), 0.75) << scored.out;
  EXPECT_LE(report["overall"]["fp_per_frame"].as<double>(), 0.1) << scored.out;
  const RunResult bounces = Ttvision(dir, "eval " + ds + " --results " + out);
  ASSERT_EQ(bounces.exit_code, 0) << bounces.err;
  const YAML::Node b = YAML::Load(bounces.out)["bounces"];
  ASSERT_TRUE(b.IsDefined()) << bounces.out;
  EXPECT_GE(b["matched"].as<int>(), 3) << bounces.out;
  EXPECT_LE(b["false_bounces"].as<int>(), 0) << bounces.out;
  EXPECT_LT(b["position_error_m"]["median"].as<double>(), 0.05) << bounces.out;
  EXPECT_LT(b["speed_in_error"]["median"].as<double>(), 0.1) << bounces.out;

  // The video alone: no rig.yaml, the focal length and pose from the table's corners.
  fs::create_directories(dir / "phone");
  fs::copy_file(dir / "ds" / "cam0.mkv", dir / "phone" / "rally.mkv");
  ttv::sim::RigPresetOptions preset;
  preset.name = "broadcast1";
  preset.image_width = 1280;
  preset.image_height = 720;
  preset.frame_rate = 25.0;
  preset.exposure_s = 0.02;
  const ttv::CameraModel camera = ttv::sim::MakePresetRig(preset).value().cameras[0].model;
  std::string corners;
  for (const Eigen::Vector3d& c : ttv::calib::TableCornersInTable()) {
    const Eigen::Vector2d p = *camera.Project(c);
    corners += (corners.empty() ? "" : ",") + std::to_string(p.x()) + "," + std::to_string(p.y());
  }
  const std::string phone_out = (dir / "phone.jsonl").string();
  const RunResult phone = Ttvision(dir, "process " + (dir / "phone" / "rally.mkv").string() +
                                            " --camera-only --colour white --no-shadow-correction --table-corners " +
                                            corners + " --out " + phone_out);
  ASSERT_EQ(phone.exit_code, 0) << phone.err;
  EXPECT_NE(phone.err.find("registered cam0 to the table"), std::string::npos) << phone.err;
  std::ifstream lines(phone_out);
  std::string line;
  int published = 0;
  while (std::getline(lines, line)) {
    if (line.find("\"bounce\"") == std::string::npos) continue;
    const YAML::Node e = YAML::Load(line)["bounce"];
    EXPECT_TRUE(e["monocular"].as<bool>()) << line;
    EXPECT_LE(std::abs(e["position"]["x"].as<double>()), 1.40) << line;
    EXPECT_GT(e["speedInMps"].as<double>(), 1.0) << line;
    EXPECT_GT(e["positionSigmaXM"].as<double>(), 0.0) << line;
    ++published;
  }
  EXPECT_GE(published, 3);
  // Corners that are not four points are refused, saying why.
  const RunResult bad = Ttvision(dir, "process " + (dir / "phone" / "rally.mkv").string() +
                                          " --camera-only --table-corners 10,10,20,20 --out " + phone_out);
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.err.find("expected 8 numbers"), std::string::npos) << bad.err;
  fs::remove_all(dir);
}

}  // namespace
