// `ttvision strokes dataset|train|test` end to end: windows from rendered strokes through the
// racket pipeline, a model trained and tested on them, and bad input.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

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
    const auto run = RunTtvision(dir_, "strokes dataset --seeds 3-4 --duration 10 --size 640x512 --out " +
                                           (dir_ / "windows.csv").string());
    ASSERT_EQ(run.exit_code, 0) << run.err;
    ASSERT_NE(run.out.find("wrote"), std::string::npos) << run.out;
  }
  static void TearDownTestSuite() { fs::remove_all(dir_); }
  static fs::path dir_;
};
fs::path Strokes::dir_;

TEST_F(Strokes, DatasetTrainTest) {
  const std::string csv = Slurp(dir_ / "windows.csv");
  ASSERT_GE(Lines(csv), 8u) << "a header and a window per stroke";
  EXPECT_EQ(csv.rfind("seed,stroke,type,player,v0,", 0), 0u);
  const std::string model = (dir_ / "model.bin").string();
  auto run = RunTtvision(dir_, "strokes train --data " + (dir_ / "windows.csv").string() + " --epochs 5 --out " + model);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_NE(run.out.find("trained 180-128-5"), std::string::npos) << run.out;
  EXPECT_NE(run.out.find("confusion"), std::string::npos) << run.out;
  run = RunTtvision(dir_, "strokes test --data " + (dir_ / "windows.csv").string() + " --model " + model);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_NE(run.out.find("accuracy"), std::string::npos) << run.out;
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
  EXPECT_NE(run.err.find("90-128-5"), std::string::npos) << run.err;
}

TEST_F(Strokes, BadInputNamesTheProblem) {
  // A row with a bad value names its line.
  const fs::path bad = dir_ / "bad.csv";
  std::string csv = Slurp(dir_ / "windows.csv");
  const size_t second = csv.find('\n', csv.find('\n') + 1);
  std::ofstream(bad) << csv.substr(0, second + 1) << "3,9,2,club,x\n";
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
