// Runs the real ttvision binary and checks what a user sees: exit codes, one-line errors,
// help texts and files written.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "cli_harness.h"

namespace {

namespace fs = std::filesystem;

using ttv::testing::Lines;
using ttv::testing::RunResult;
using ttv::testing::Slurp;

class Cli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("ttv_cli_test_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  RunResult Ttvision(const std::string& args) { return ttv::testing::RunTtvision(dir_, args); }

  fs::path dir_;
};

TEST_F(Cli, HelpListsTheSubcommands) {
  const RunResult run = Ttvision("--help");
  EXPECT_EQ(run.exit_code, 0);
  for (const char* command : {"serve", "config", "rig", "version"}) {
    EXPECT_NE(run.out.find(std::string("  ") + command), std::string::npos) << command;
  }
  EXPECT_EQ(Ttvision("serve --help").exit_code, 0);
  EXPECT_NE(Ttvision("rig import-stereo-calib --help").out.find("--image-size"), std::string::npos);
}

TEST_F(Cli, BadUsageExitsTwoWithOneLine) {
  for (const char* args : {"", "frobnicate", "config check --config", "rig show",
                           "rig show --bogus x", "--log-level loud version",
                           "rig import-stereo-calib --image-size 12x"}) {
    const RunResult run = Ttvision(args);
    EXPECT_EQ(run.exit_code, 2) << args;
    if (std::string(args).empty()) continue;  // prints the usage
    EXPECT_EQ(Lines(run.err), 1u) << args << ": " << run.err;
  }
}

TEST_F(Cli, BadConfigsExitTwoNamingFileKeyAndReason) {
  int checked = 0;
  for (const fs::directory_entry& entry : fs::directory_iterator("tests/fixtures/config")) {
    const std::string path = entry.path().string();
    if (entry.path().filename().string().rfind("bad_", 0) != 0) continue;
    std::ifstream in(entry.path());
    std::string first_line;
    std::getline(in, first_line);
    const std::string expected = first_line.substr(10);
    for (const std::string command : {"config check --config ", "serve --config "}) {
      const RunResult run = Ttvision(command + path);
      EXPECT_EQ(run.exit_code, 2) << command << path;
      EXPECT_EQ(Lines(run.err), 1u) << run.err;
      EXPECT_NE(run.err.find(path), std::string::npos) << run.err;
      EXPECT_NE(run.err.find(expected), std::string::npos) << run.err << "want: " << expected;
    }
    ++checked;
  }
  EXPECT_GE(checked, 5);
}

TEST_F(Cli, ConfigCheckAndShow) {
  RunResult run = Ttvision("config check --config config/ttvision.yaml");
  EXPECT_EQ(run.exit_code, 0) << run.err;
  run = Ttvision("config show --config config/ttvision.yaml");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const YAML::Node shown = YAML::Load(run.out);
  EXPECT_EQ(shown["server"]["port"].as<int>(), 8080);
  EXPECT_EQ(shown["source"]["type"].as<std::string>(), "sim");
}

TEST_F(Cli, RigShowAndCameraInfo) {
  RunResult run = Ttvision("rig show tests/fixtures/rig/two_cameras.yaml");
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_NE(run.out.find("2 cameras"), std::string::npos) << run.out;
  EXPECT_NE(run.out.find("(4.370, 0.200, 0.500)"), std::string::npos) << run.out;
  const fs::path out = dir_ / "right.yaml";
  run = Ttvision("rig camera-info tests/fixtures/rig/two_cameras.yaml --camera right --out " +
                 out.string());
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const YAML::Node info = YAML::LoadFile(out.string());
  EXPECT_EQ(info["camera_name"].as<std::string>(), "right");
  EXPECT_EQ(info["camera_matrix"]["data"][0].as<double>(), 1200.0);
  run = Ttvision("rig camera-info tests/fixtures/rig/two_cameras.yaml --camera middle");
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("no camera named \"middle\""), std::string::npos) << run.err;
}

TEST_F(Cli, KalibrImportAndExport) {
  const fs::path rig = dir_ / "rig.yaml";
  RunResult run = Ttvision("rig import-kalibr tests/fixtures/kalibr/camchain-stereo.yaml --names left,right --out " +
                           rig.string());
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_NE(run.out.find("2 cameras"), std::string::npos) << run.out;
  run = Ttvision("rig show " + rig.string());
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_NE(run.out.find("left"), std::string::npos) << run.out;
  EXPECT_NE(run.out.find("874.78"), std::string::npos) << run.out;
  const fs::path chain = dir_ / "camchain.yaml";
  run = Ttvision("rig export-kalibr " + rig.string() + " --out " + chain.string());
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const YAML::Node a = YAML::LoadFile("tests/fixtures/kalibr/camchain-stereo.yaml");
  const YAML::Node b = YAML::LoadFile(chain.string());
  EXPECT_EQ(b["cam1"]["rostopic"].as<std::string>(), "/right/image_raw");
  for (int row = 0; row < 3; ++row) {
    for (int col = 0; col < 4; ++col) {
      EXPECT_EQ(a["cam1"]["T_cn_cnm1"][row][col].as<double>(), b["cam1"]["T_cn_cnm1"][row][col].as<double>());
    }
  }
  // Standard output when there is no --out; the refused cases name the problem.
  run = Ttvision("rig export-kalibr " + rig.string());
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_EQ(run.out.rfind("cam0:\n", 0), 0u) << run.out;
  run = Ttvision("rig import-kalibr tests/fixtures/kalibr/camchain-imucam-equidistant.yaml --out " +
                 (dir_ / "fisheye.yaml").string());
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("\"equidistant\" is not supported"), std::string::npos) << run.err;
  EXPECT_FALSE(fs::exists(dir_ / "fisheye.yaml"));
  run = Ttvision("rig import-kalibr tests/fixtures/kalibr/camchain-stereo.yaml --names a --out " +
                 (dir_ / "x.yaml").string());
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("2 cameras, but 1 names"), std::string::npos) << run.err;
}

TEST_F(Cli, ImportStereoCalibNeverLeavesAHalfWrittenFile) {
  const fs::path out = dir_ / "rig.yaml";
  const RunResult run = Ttvision("rig import-stereo-calib --intrinsics " + (dir_ / "none.yml").string() +
                           " --extrinsics " + (dir_ / "none.yml").string() +
                           " --image-size 1280x1024 --out " + out.string());
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_FALSE(fs::exists(out));
  for (const fs::directory_entry& entry : fs::directory_iterator(dir_)) {
    EXPECT_EQ(entry.path().filename().string().find(".tmp"), std::string::npos);
  }
}

TEST_F(Cli, VersionNamesTheSchema) {
  const RunResult run = Ttvision("version");
  EXPECT_EQ(run.exit_code, 0);
  EXPECT_NE(run.out.find("ttvision.v1"), std::string::npos);
}

}  // namespace

namespace {

TEST_F(Cli, SimulateThenEvalATinyDataset) {
  const fs::path out = dir_ / "ds";
  RunResult run = Ttvision("simulate --scenario rally --duration 1.6 --size 320x256 --out " +
                           out.string());
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_TRUE(run.err.empty()) << "quiet when piped: " << run.err;
  for (const char* file : {"rig.yaml", "frames.csv", "truth.jsonl", "cam0/000000.png",
                           "cam3/000000.png"}) {
    EXPECT_TRUE(fs::exists(out / file)) << file;
  }
  EXPECT_TRUE(Ttvision("rig show " + (out / "rig.yaml").string()).exit_code == 0);
  // No results at all: eval still scores (zero recall) and prints its JSON.
  const fs::path results = dir_ / "empty.jsonl";
  std::ofstream(results).close();
  run = Ttvision("eval " + out.string() + " --results " + results.string());
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const YAML::Node report = YAML::Load(run.out);  // JSON is YAML
  EXPECT_GT(report["frames"].as<int>(), 200);
  EXPECT_GT(report["ball"]["frames_visible"].as<int>(), 0);
  EXPECT_EQ(report["ball"]["frames_measured"].as<int>(), 0);
  // Writing into the same, now non-empty, folder is refused as bad input.
  EXPECT_EQ(Ttvision("simulate --scenario rally --duration 0.5 --size 320x256 --out " +
                     out.string()).exit_code, 2);
}

TEST_F(Cli, BadScenarioFileGivesOneLine) {
  const fs::path bad = dir_ / "bad.yaml";
  std::ofstream(bad) << "type: rally\nrender:\n  motion_samples: 0\n";
  RunResult run = Ttvision("simulate --scenario " + bad.string() + " --out " +
                           (dir_ / "x").string());
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_EQ(Lines(run.err), 1u) << run.err;
  EXPECT_NE(run.err.find("bad.yaml:3: render.motion_samples: must be >= 1, got 0"),
            std::string::npos) << run.err;
  std::ofstream(bad) << "type: tennis\n";
  run = Ttvision("simulate --scenario " + bad.string() + " --out " + (dir_ / "x").string());
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("type: unknown value \"tennis\""), std::string::npos) << run.err;
  run = Ttvision("simulate --scenario squash --out " + (dir_ / "x").string());
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.err.find("unknown scenario \"squash\""), std::string::npos) << run.err;
  EXPECT_FALSE(fs::exists(dir_ / "x"));
}

}  // namespace
