// Recordings as outside tools see them: a recording made by the real Recorder is read by the MCAP
// project's own TypeScript readers (tests/mcap/read_mcap.mjs: McapIndexedReader and
// McapStreamReader must agree, every message decodes with its schema's FileDescriptorSet), and a
// damaged or unfinished one is refused by them.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <sstream>

#include "core/test_temp_dir.h"
#include "core/time.h"
#include "record/mcap_reader.h"
#include "record/recorder.h"
#include "ttvision/v1/envelope.pb.h"

namespace ttv {
namespace {

namespace fs = std::filesystem;

using nlohmann::json;

struct NodeRun {
  int exit_code = -1;
  std::string out, err;
};

std::string Slurp(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

fs::path TempDir(const std::string& name) {
  const fs::path dir = testing::ProcessTempDir("ttv_record_cli_test") / name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

// node tests/mcap/read_mcap.mjs FILE (the tests run in the source tree).
NodeRun ReadMcap(const fs::path& file, const fs::path& dir) {
  const fs::path out = dir / "stdout", err = dir / "stderr";
  const std::string command = "node tests/mcap/read_mcap.mjs '" + file.string() + "' >" +
                              out.string() + " 2>" + err.string() + " </dev/null";
  const int status = std::system(command.c_str());
  NodeRun run;
  run.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  run.out = Slurp(out);
  run.err = Slurp(err);
  return run;
}

Rig TwoCameras() {
  Rig rig;
  rig.frame_rate = 150.0;
  for (const char* name : {"cam0", "cam1"}) {
    RigCamera camera;
    camera.model.name = name;
    camera.model.image_width = 32;
    camera.model.image_height = 24;
    camera.model.fx = camera.model.fy = 800;
    camera.model.cx = 16;
    camera.model.cy = 12;
    camera.pixel_format = name[3] == '0' ? PixelFormat::kBgr8 : PixelFormat::kMono8;
    rig.cameras.push_back(camera);
  }
  return rig;
}

class RecordCli : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(fs::exists("tests/mcap/node_modules/@mcap/core"))
        << "tests/mcap has no node_modules: run scripts/setup.sh (npm ci in tests/mcap)";
  }
};

// Writes a lossless recording with every kind of stream message; returns its path.
std::string MakeRecording(const fs::path& dir, const McapWriterOptions& options = {}) {
  RecordingRequest request;
  request.images = RecordImages::kLossless;
  request.foxglove = false;  // our channels, counted below (serve_foxglove_e2e reads Foxglove's)
  auto recorder = Recorder::Start(dir.string(), "e2e", request, TwoCameras(), options);
  EXPECT_TRUE(recorder.ok()) << recorder.status().ToString();
  cv::Mat bgr(24, 32, CV_8UC3), grey(24, 32, CV_8UC1);
  cv::randu(bgr, 0, 256);
  cv::randu(grey, 0, 256);
  const uint64_t t0 = 1'750'000'000'000'000'000ull;
  for (int i = 0; i < 60; ++i) {
    const uint64_t t = t0 + i * 6'666'667ull;
    auto ball = std::make_shared<ttvision::v1::Envelope>();
    ball->mutable_ball()->set_frame(i);
    ball->mutable_ball()->set_timestamp_ns(t);
    ball->mutable_ball()->mutable_position()->set_x(-1.25 + 0.01 * i);
    ball->mutable_ball()->mutable_position()->set_y(0.5);
    ball->mutable_ball()->mutable_position()->set_z(0.25);
    ball->mutable_ball()->set_measured(i % 2 == 0);
    (*recorder)->Write(ball);
    auto observations = std::make_shared<ttvision::v1::Envelope>();
    observations->mutable_observations()->set_camera(i % 2 ? "cam1" : "cam0");
    observations->mutable_observations()->set_timestamp_ns(t);
    (*recorder)->Write(observations);
    (*recorder)->WriteFrameSet(i, {bgr, grey}, {int64_t(t), int64_t(t + 1000)}, int64_t(t + 2000));
  }
  auto racket = std::make_shared<ttvision::v1::Envelope>();
  racket->mutable_racket()->set_timestamp_ns(t0);
  racket->mutable_racket()->mutable_normal()->set_z(1.0);
  (*recorder)->Write(racket);
  auto stroke = std::make_shared<ttvision::v1::Envelope>();
  stroke->mutable_stroke()->set_timestamp_ns(t0 + 1);
  stroke->mutable_stroke()->set_type(ttvision::v1::STROKE_TYPE_BACK_SPIN);
  (*recorder)->Write(stroke);
  auto prediction = std::make_shared<ttvision::v1::Envelope>();
  prediction->mutable_prediction()->set_timestamp_ns(t0 + 2);
  prediction->mutable_prediction()->add_path()->mutable_position()->set_x(1.0);
  (*recorder)->Write(prediction);
  auto status = std::make_shared<ttvision::v1::Envelope>();
  status->mutable_status()->set_timestamp_ns(t0 + 3);
  status->mutable_status()->set_recording(true);
  (*recorder)->Write(status);
  EXPECT_TRUE((*recorder)->Stop().ok());
  return (*recorder)->path();
}

TEST_F(RecordCli, TheMcapProjectsReadersAgreeAndDecodeEverything) {
  const fs::path dir = TempDir("good");
  McapWriterOptions options;
  options.chunk_size = 16 << 10;  // many chunks
  const std::string path = MakeRecording(dir, options);
  const NodeRun run = ReadMcap(path, dir);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const json summary = json::parse(run.out);
  EXPECT_TRUE(summary["readers_agree"].get<bool>());
  // 60 x (ball, observations, frame set, 2 images) + racket, stroke, prediction, status.
  EXPECT_EQ(summary["messages"], 60 * 5 + 4);
  EXPECT_EQ(summary["decoded"], summary["messages"]);
  EXPECT_GT(summary["chunks"].get<int>(), 5);
  EXPECT_EQ(summary["header"]["profile"], "");
  EXPECT_EQ(summary["header"]["library"].get<std::string>().rfind("ttvision ", 0), 0u);

  const json& topics = summary["topics"];
  EXPECT_EQ(topics["/ball"]["count"], 60);
  EXPECT_EQ(topics["/ball"]["schema"], "ttvision.v1.BallState");
  EXPECT_EQ(topics["/ball"]["message_encoding"], "protobuf");
  EXPECT_EQ(topics["/cam0/observations"]["count"], 30);
  EXPECT_EQ(topics["/cam1/observations"]["schema"], "ttvision.v1.CameraObservations");
  EXPECT_EQ(topics["/frame_sets"]["count"], 60);
  EXPECT_EQ(topics["/frame_sets"]["schema"], "ttvision.v1.FrameSetRecord");
  EXPECT_EQ(topics["/cam0/image"]["count"], 60);
  EXPECT_EQ(topics["/cam1/image"]["schema"], "ttvision.v1.CameraImage");
  for (const char* topic : {"/racket", "/stroke", "/prediction", "/status"}) {
    EXPECT_EQ(topics[topic]["count"], 1) << topic;
  }
  // Decoded fields, canonical protobuf JSON with defaults printed.
  const json& first_ball = topics["/ball"]["first"];
  EXPECT_DOUBLE_EQ(first_ball["position"]["x"].get<double>(), -1.25);
  EXPECT_DOUBLE_EQ(first_ball["position"]["y"].get<double>(), 0.5);
  EXPECT_DOUBLE_EQ(first_ball["position"]["z"].get<double>(), 0.25);
  EXPECT_EQ(first_ball["measured"], true);
  EXPECT_EQ(topics["/ball"]["last"]["measured"], false);
  EXPECT_DOUBLE_EQ(topics["/ball"]["last"]["position"]["x"].get<double>(), -1.25 + 0.59);
  EXPECT_EQ(topics["/ball"]["first_publish_time"], "1750000000000000000");
  EXPECT_EQ(topics["/ball"]["first"]["timestampNs"], "1750000000000000000");
  EXPECT_EQ(topics["/stroke"]["first"]["type"], "STROKE_TYPE_BACK_SPIN");
  const json& image = topics["/cam0/image"]["first"];
  EXPECT_EQ(image["encoding"], "IMAGE_ENCODING_RAW");
  EXPECT_EQ(image["pixelFormat"], "bgr8");
  EXPECT_EQ(image["width"], 32);
  EXPECT_EQ(topics["/cam1/image"]["first"]["pixelFormat"], "mono8");
  EXPECT_EQ(topics["/frame_sets"]["last"]["cameras"], json::array({"cam0", "cam1"}));
  // log_time = receipt (this run), publish_time = the payload's timestamp.
  const uint64_t log_time = std::stoull(topics["/ball"]["first_log_time"].get<std::string>());
  EXPECT_LT(std::abs(static_cast<double>(log_time) - static_cast<double>(NowRealtimeNs())), 600e9);

  const json& stats = summary["statistics"];
  EXPECT_EQ(stats["message_count"], std::to_string(60 * 5 + 4));
  EXPECT_EQ(stats["attachment_count"], 1);
  EXPECT_EQ(stats["metadata_count"], 2);
  EXPECT_EQ(stats["channel_message_counts"]["/ball"], 60);
  ASSERT_EQ(summary["attachments"].size(), 1u);
  EXPECT_EQ(summary["attachments"][0]["name"], "rig.yaml");
  EXPECT_EQ(summary["attachments"][0]["media_type"], "application/yaml");
  EXPECT_EQ(summary["metadata"]["recording"]["id"], "e2e");
  EXPECT_EQ(summary["metadata"]["recording"]["images_mode"], "lossless");
  EXPECT_EQ(summary["metadata"]["recording_end"]["frame_sets"], "60");
}

TEST_F(RecordCli, UncompressedChunksToo) {
  const fs::path dir = TempDir("uncompressed");
  McapWriterOptions options;
  options.compression = "";
  const NodeRun run = ReadMcap(MakeRecording(dir, options), dir);
  ASSERT_EQ(run.exit_code, 0) << run.err;
  EXPECT_EQ(json::parse(run.out)["messages"], 60 * 5 + 4);
}

TEST_F(RecordCli, DamagedAndUnfinishedRecordingsAreRefused) {
  const fs::path dir = TempDir("bad");
  McapWriterOptions options;
  options.chunk_size = 16 << 10;
  const std::string path = MakeRecording(dir, options);
  auto reader = McapReader::Open(path);
  ASSERT_TRUE(reader.ok());
  const McapChunkInfo chunk = (*reader)->chunks().at(2);
  const std::string bytes = Slurp(path);

  // A flipped byte inside a chunk: the chunk CRC (or zstd) catches it.
  std::string flipped = bytes;
  flipped[chunk.offset + chunk.length / 2] ^= 0x40;
  const fs::path flipped_path = dir / "flipped.mcap";
  std::ofstream(flipped_path, std::ios::binary) << flipped;
  NodeRun run = ReadMcap(flipped_path, dir);
  EXPECT_NE(run.exit_code, 0);
  EXPECT_NE(run.err.find("read_mcap: "), std::string::npos) << run.err;

  // Cut short, as a killed server leaves it: no footer for the indexed reader.
  const fs::path cut_path = dir / "cut.mcap";
  std::ofstream(cut_path, std::ios::binary) << bytes.substr(0, chunk.offset + chunk.length + 5);
  run = ReadMcap(cut_path, dir);
  EXPECT_NE(run.exit_code, 0);
  EXPECT_NE(run.err.find("indexed reader"), std::string::npos) << run.err;

  run = ReadMcap(dir / "missing.mcap", dir);
  EXPECT_NE(run.exit_code, 0);
}

}  // namespace
}  // namespace ttv
