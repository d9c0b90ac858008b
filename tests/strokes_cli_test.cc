// `ttvision strokes dataset|train|test` and `ttvision classify` end to end: windows from rendered
// strokes through the racket pipeline, a model and a gate trained and tested on them, the shipped
// models classifying a pose sequence scored by `ttvision eval`, and bad input.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <vector>

#include "cli_harness.h"

namespace {

namespace fs = std::filesystem;
using ttv::testing::Lines;
using ttv::testing::RunTtvision;
using ttv::testing::Slurp;

class Strokes : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = fs::temp_directory_path() / ("ttv_strokes_test_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
    // Made once for all the suite's tests (SharedFixture) and only read.
    const std::string dataset = "strokes dataset --seeds 3-4 --duration 10 --size 640x512";
    std::string error;
    const fs::path shared = ttv::testing::SharedFixture("strokes_windows", dataset, [&](const fs::path& out) {
      const auto run = RunTtvision(dir_, dataset + " --out " + (out / "windows.csv").string() + " --poses-out " +
                                             (out / "poses").string());
      error = run.err + run.out;
      return run.exit_code == 0 && run.out.find("wrote") != std::string::npos;
    });
    ASSERT_FALSE(shared.empty()) << error;
    fs::create_symlink(shared / "windows.csv", dir_ / "windows.csv");
    fs::create_directory_symlink(shared / "poses", dir_ / "poses");
  }
  static void TearDownTestSuite() { fs::remove_all(dir_); }
  static fs::path dir_;
};
fs::path Strokes::dir_;

TEST_F(Strokes, DatasetTrainTest) {
  const std::string csv = Slurp(dir_ / "windows.csv");
  ASSERT_GE(Lines(csv), 8u) << "a header and a window per stroke";
  EXPECT_EQ(csv.rfind("seed,stroke,type,player,kind,v0,", 0), 0u);
  EXPECT_NE(csv.find(",contact,"), std::string::npos);
  EXPECT_NE(csv.find(",peak,"), std::string::npos);
  const std::string model = (dir_ / "model.bin").string();
  auto run = RunTtvision(dir_, "strokes train --data " + (dir_ / "windows.csv").string() + " --epochs 5 --out " + model);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_NE(run.out.find("trained 10-128-5"), std::string::npos) << run.out;  // the contact's quantities
  EXPECT_NE(run.out.find("confusion"), std::string::npos) << run.out;
  run = RunTtvision(dir_, "strokes test --data " + (dir_ / "windows.csv").string() + " --model " + model);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_NE(run.out.find("accuracy"), std::string::npos) << run.out;
  EXPECT_NE(run.out.find("by style"), std::string::npos) << run.out;
  EXPECT_NE(run.out.find("club"), std::string::npos) << run.out;
  // Deterministic: the same command, the same model file, byte for byte.
  const std::string first = Slurp(model);
  ASSERT_EQ(RunTtvision(dir_, "strokes train --data " + (dir_ / "windows.csv").string() + " --epochs 5 --out " + model).exit_code, 0);
  EXPECT_TRUE(Slurp(model) == first);
  // A position-only model has 90 inputs: testing it on 6D windows is refused with the shapes.
  const std::string position = (dir_ / "position.bin").string();
  ASSERT_EQ(RunTtvision(dir_, "strokes train --features position --epochs 2 --data " + (dir_ / "windows.csv").string() +
                                  " --out " + position).exit_code, 0);
  run = RunTtvision(dir_, "strokes test --data " + (dir_ / "windows.csv").string() + " --model " + position);
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("model has 90-128-5, expected 180-*-5"), std::string::npos) << run.err;
}

// Styles we did not render (issue 27): windows from the true poses of two widened styles, each
// stroke labelled by the definitions, the contact's quantities per type, leave-one-style-out.
TEST_F(Strokes, LeaveOneStyleOutOnTruePoses) {
  const std::string csv = (dir_ / "styles.csv").string();
  auto run = RunTtvision(dir_, "strokes dataset --truth --player junior,lefty --seeds 1-2 --duration 20 --out " + csv);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_NE(run.out.find("the contact's quantities per type"), std::string::npos) << run.out;
  EXPECT_NE(run.out.find("elevation deg"), std::string::npos) << run.out;
  const std::string rows = Slurp(csv);
  EXPECT_NE(rows.find(",junior,contact,"), std::string::npos);
  EXPECT_NE(rows.find(",lefty,contact,"), std::string::npos);
  EXPECT_NE(rows.find(",c9\n"), std::string::npos) << "the contact's ten quantities";
  run = RunTtvision(dir_, "strokes loso --data " + csv + " --epochs 20");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_NE(run.out.find("leave one style out"), std::string::npos) << run.out;
  for (const char* style : {"junior ", "lefty ", "all "}) EXPECT_NE(run.out.find(style), std::string::npos) << run.out;
  // The held-out style's accuracy, from the rule-aligned quantities: far above chance even here.
  const size_t junior = run.out.find("\njunior");
  ASSERT_NE(junior, std::string::npos) << run.out;
  std::istringstream row(run.out.substr(junior + 1));
  std::string name;
  int windows = 0;
  double accuracy = 0.0;
  row >> name >> windows >> accuracy;
  EXPECT_GE(windows, 20) << run.out;
  EXPECT_GE(accuracy, 80.0) << run.out;
  // One style only: nothing to leave out, said so.
  run = RunTtvision(dir_, "strokes loso --data " + (dir_ / "windows.csv").string());
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("one style"), std::string::npos) << run.err;
  // Old files without the contact's columns are refused for contact features, with the reason.
  std::ofstream(dir_ / "old.csv") << "seed,stroke,type,player,kind,v0\n";
  run = RunTtvision(dir_, "strokes train --data " + (dir_ / "old.csv").string() + " --out " + (dir_ / "x.bin").string());
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("no contact columns"), std::string::npos) << run.err;
  run = RunTtvision(dir_, "strokes dataset --truth --player nobody --seeds 1 --out " + csv);
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("unknown player profile"), std::string::npos) << run.err;
}

TEST_F(Strokes, TheGateTrainsOnTheSwingPeaks) {
  const std::string gate = (dir_ / "gate.bin").string();
  auto run = RunTtvision(dir_, "strokes train --gate --epochs 5 --data " + (dir_ / "windows.csv").string() + " --out " + gate);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_NE(run.out.find("trained 180-32-2"), std::string::npos) << run.out;
  EXPECT_NE(run.out.find("NO_STROKE"), std::string::npos) << run.out;
  // The poses written by --poses-out (rounded to the micrometre) give the same windows without
  // rendering: the same rows, labels and kinds.
  run = RunTtvision(dir_, "strokes dataset --seeds 3-4 --duration 10 --size 640x512 --poses-in " + (dir_ / "poses").string() +
                              " --out " + (dir_ / "again.csv").string());
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const auto labels = [](const std::string& csv) {
    std::vector<std::string> rows;
    std::istringstream in(csv);
    for (std::string line; std::getline(in, line);) {
      size_t end = 0;
      for (int comma = 0; comma < 5 && end != std::string::npos; ++comma) end = line.find(',', end + 1);
      rows.push_back(line.substr(0, end));
    }
    return rows;
  };
  EXPECT_EQ(labels(Slurp(dir_ / "again.csv")), labels(Slurp(dir_ / "windows.csv")));
}

// The shipped model and gate on the racket pipeline's poses of a scene they were not trained on
// (seed 3 is a training seed at 1280x1024; here 640x512, 10 s), scored by `ttvision eval`
// against the scene's truth.
TEST_F(Strokes, ClassifyFindsTheStrokesOfAPoseSequence) {
  const std::string out = (dir_ / "strokes.jsonl").string();
  auto run = RunTtvision(dir_, "classify --poses " + (dir_ / "poses" / "seed_4.csv").string() + " --out " + out);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const std::string jsonl = Slurp(out);
  ASSERT_GE(Lines(jsonl), 3u) << jsonl;
  EXPECT_NE(jsonl.find("\"stroke\":"), std::string::npos);
  EXPECT_NE(jsonl.find("\"trigger\":\"STROKE_TRIGGER_PEAK_SPEED\""), std::string::npos) << jsonl;
  EXPECT_NE(jsonl.find("\"probabilities\":["), std::string::npos) << jsonl;
  EXPECT_NE(jsonl.find("\"contact\":{\"speed\":"), std::string::npos) << jsonl;
  EXPECT_NE(jsonl.find("\"directionElevationDeg\":"), std::string::npos) << jsonl;
  const fs::path truth = dir_ / "truth";
  ASSERT_EQ(RunTtvision(dir_, "simulate --scenario strokes --seed 4 --duration 10 --size 640x512 --truth-only --out " +
                                  truth.string()).exit_code, 0);
  run = RunTtvision(dir_, "eval " + truth.string() + " --results " + out);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const size_t strokes = run.out.find("\"strokes\"");
  ASSERT_NE(strokes, std::string::npos) << run.out;
  const std::string section = run.out.substr(strokes);
  EXPECT_NE(section.find("\"duplicates\": 0"), std::string::npos) << section;
  // A floor far below what the shipped models score at 1280x1024 (README).
  const size_t accuracy = section.find("\"accuracy\": ");
  ASSERT_NE(accuracy, std::string::npos) << section;
  EXPECT_GE(std::stod(section.substr(accuracy + 12)), 0.6) << section;
}

TEST_F(Strokes, ClassifyRefusesBadInput) {
  const fs::path poses = dir_ / "bad_poses.csv";
  // Each pose CSV is refused (exit 2) with an error that contains the message.
  const std::pair<const char*, const char*> cases[] = {
      {"t,x,y,z,nx,ny,nz\n1.0,0,0,0,1,0,0\n1.1,0,0,0,abc,0,0\n", "bad_poses.csv:3: nx: not a number"},
      {"t,x,y,z,nx,ny,nz\n1.0,0,0,0,1,0,0\n0.9,0,0,0,1,0,0\n", "bad_poses.csv:3: t = 0.9 is not after"},
      {"t,x,y,z,nx,ny,nz\n1750000000000000000,0,0,0,1,0,0\n",
       "bad_poses.csv:2: t: 1750000000000000000 is too large (t is in seconds)"},
      {"t,x,y,z,nx,ny\n", "expected the header t,x,y,z,nx,ny,nz"},
      {"t,x,y,z,nx,ny,nz\n1.0,0,0,0,0.1,0,0\n", "unit vector"},
  };
  for (const auto& [csv, message] : cases) {
    std::ofstream(poses, std::ios::trunc) << csv;
    const auto run = RunTtvision(dir_, "classify --poses " + poses.string() + " --out " + (dir_ / "c.jsonl").string());
    EXPECT_EQ(run.exit_code, 2) << csv;
    EXPECT_NE(run.err.find(message), std::string::npos) << run.err;
  }
  // A classifier given as the gate: the shape is named.
  const auto run = RunTtvision(dir_, "classify --poses " + (dir_ / "poses" / "seed_4.csv").string() +
                              " --gate config/models/strokes_pose.bin --out " + (dir_ / "c.jsonl").string());
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("expected 2 classes and inputs 180 (pose)"), std::string::npos) << run.err;
  EXPECT_FALSE(fs::exists(dir_ / "c.jsonl"));
}

TEST_F(Strokes, BadInputNamesTheProblem) {
  // A row with a bad value names its line.
  const fs::path bad = dir_ / "bad.csv";
  std::string csv = Slurp(dir_ / "windows.csv");
  const size_t second = csv.find('\n', csv.find('\n') + 1);
  std::ofstream(bad) << csv.substr(0, second + 1) << "3,9,2,club,contact,x\n";
  auto run = RunTtvision(dir_, "strokes train --data " + bad.string() + " --out " + (dir_ / "m.bin").string());
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_EQ(Lines(run.err), 1u) << run.err;
  EXPECT_NE(run.err.find("bad.csv:3:"), std::string::npos) << run.err;
  EXPECT_FALSE(fs::exists(dir_ / "m.bin"));
  // A truncated model file.
  const std::string model = (dir_ / "t.bin").string();
  ASSERT_EQ(RunTtvision(dir_, "strokes train --epochs 1 --data " + (dir_ / "windows.csv").string() + " --out " + model).exit_code, 0);
  const std::string bytes = Slurp(model);
  std::ofstream(model, std::ios::binary | std::ios::trunc) << bytes.substr(0, bytes.size() / 2);
  run = RunTtvision(dir_, "strokes test --data " + (dir_ / "windows.csv").string() + " --model " + model);
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("truncated"), std::string::npos) << run.err;
  run = RunTtvision(dir_, "strokes dataset --seeds 5-2 --out " + (dir_ / "x.csv").string());
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("--seeds"), std::string::npos) << run.err;
  run = RunTtvision(dir_, "strokes fly");
  EXPECT_EQ(run.exit_code, 2);
}

}  // namespace
