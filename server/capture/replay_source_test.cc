// The replay source: lossless recordings come back bit-exact, frame set by frame set; loops keep
// time going forward; realtime replays are paced; recordings without lossless images are refused.
#include "core/test_temp_dir.h"
#include "capture/replay_source.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <opencv2/core.hpp>
#include <random>

#include "core/test_rigs.h"
#include "core/time.h"
#include "record/recorder.h"

namespace ttv {
namespace {

namespace fs = std::filesystem;


std::string TempDir(const std::string& name) {
  const fs::path dir = testing::ProcessTempDir("ttv_replay_test") / name;
  fs::remove_all(dir);
  return dir.string();
}

Rig TestRig() {
  std::mt19937_64 rng(4);
  Rig rig;
  rig.frame_rate = 100.0;
  const PixelFormat formats[] = {PixelFormat::kBgr8, PixelFormat::kMono8, PixelFormat::kBayerRg8};
  for (int i = 0; i < 3; ++i) {
    RigCamera camera;
    camera.model = testing::RandomCamera(rng, "cam" + std::to_string(i));
    camera.model.image_width = 40 + 8 * i;
    camera.model.image_height = 30 + 6 * i;
    camera.pixel_format = formats[i];
    rig.cameras.push_back(camera);
  }
  return rig;
}

struct Recorded {
  std::string path;
  std::vector<std::vector<cv::Mat>> images;
  std::vector<std::vector<int64_t>> timestamps;
  std::vector<int64_t> received;
};

// Frame sets 10 ms apart; cam1 drops frame 5; the frame-set numbers start at 1000.
Recorded Record(const std::string& dir,
                const RecordingRequest& request,
                int sets,
                const McapWriterOptions& options = {}) {
  const Rig rig = TestRig();
  auto recorder = Recorder::Start(dir, "replay", request, rig, options);
  EXPECT_TRUE(recorder.ok()) << recorder.status().ToString();
  Recorded out;
  out.path = (*recorder)->path();
  cv::RNG rng(11);
  for (int f = 0; f < sets; ++f) {
    std::vector<cv::Mat> images;
    std::vector<int64_t> stamps;
    for (size_t c = 0; c < rig.cameras.size(); ++c) {
      const CameraModel& model = rig.cameras[c].model;
      cv::Mat image(model.image_height, model.image_width, c == 0 ? CV_8UC3 : CV_8UC1);
      rng.fill(image, cv::RNG::UNIFORM, 0, 256);
      int64_t stamp = 1'700'000'000'000'000'000 + f * 10'000'000 + int64_t(c) * 1000;
      if (c == 1 && f == 5) {
        image = cv::Mat();
        stamp = -1;
      }
      images.push_back(image);
      stamps.push_back(stamp);
    }
    const int64_t received = 1'700'000'000'000'000'000 + f * 10'000'000 + 500'000;
    (*recorder)->WriteFrameSet(1000 + f, images, stamps, received);
    out.images.push_back(images);
    out.timestamps.push_back(stamps);
    out.received.push_back(received);
  }
  EXPECT_TRUE((*recorder)->Stop().ok());
  return out;
}

bool SameImage(const cv::Mat& a, const cv::Mat& b) {
  if (a.empty() || b.empty()) return a.empty() && b.empty();
  return a.type() == b.type() && a.size() == b.size() &&
         std::equal(a.datastart, a.dataend, b.datastart);
}

RecordingRequest Lossless(std::vector<std::string> cameras = {}) {
  RecordingRequest request;
  request.images = RecordImages::kLossless;
  request.cameras = std::move(cameras);
  return request;
}

SourceOptions ReplayOptions(const std::string& path, bool realtime, bool loop) {
  SourceOptions options;
  options.type = SourceType::kReplay;
  options.path = path;
  options.realtime = realtime;
  options.loop = loop;
  return options;
}

TEST(ReplaySource, LosslessFrameSetsComeBackBitExact) {
  // Small chunks: the replay streams across many of them.
  McapWriterOptions writer;
  writer.chunk_size = 16 << 10;
  const Recorded recorded = Record(TempDir("exact"), Lossless({"cam0", "cam1"}), 30, writer);
  auto source = CreateReplaySource(ReplayOptions(recorded.path, false, false));
  ASSERT_TRUE(source.ok()) << source.status().ToString();
  FrameSource& s = **source;
  EXPECT_EQ(s.type(), SourceType::kReplay);
  EXPECT_FALSE(s.live());
  const Rig rig = s.rig();
  ASSERT_EQ(rig.cameras.size(), 3u);
  EXPECT_EQ(rig.cameras[2].pixel_format, PixelFormat::kBayerRg8);
  EXPECT_EQ(rig.frame_rate, 100.0);
  for (int f = 0; f < 30; ++f) {
    SourceFrameSet set;
    ASSERT_EQ(s.Read(kNanosPerSecond, &set), FrameSource::Next::kFrameSet) << f;
    EXPECT_EQ(set.frame, uint64_t(1000 + f));  // the recorded frame-set numbers
    EXPECT_EQ(set.received_ns, recorded.received[f]);
    ASSERT_EQ(set.images.size(), 3u);
    ASSERT_EQ(set.timestamps_ns.size(), 3u);
    for (int c = 0; c < 2; ++c) {
      EXPECT_TRUE(SameImage(set.images[c], recorded.images[f][c])) << f << " cam" << c;
      EXPECT_EQ(set.timestamps_ns[c], recorded.timestamps[f][c]) << f << " cam" << c;
    }
    // cam2's images were not recorded: empty, no timestamp.
    EXPECT_TRUE(set.images[2].empty());
    EXPECT_EQ(set.timestamps_ns[2], -1);
  }
  SourceFrameSet set;
  EXPECT_EQ(s.Read(kNanosPerSecond, &set), FrameSource::Next::kEnd);
  const std::vector<CameraHealth> health = s.Health();
  ASSERT_EQ(health.size(), 3u);
  EXPECT_EQ(health[0].frames, 30u);
  EXPECT_EQ(health[1].frames, 29u);
  EXPECT_EQ(health[0].state, CameraState::kStreaming);
}

TEST(ReplaySource, LoopsWithTimeGoingForward) {
  const Recorded recorded = Record(TempDir("loop"), Lossless(), 5);
  auto source = CreateReplaySource(ReplayOptions(recorded.path, false, true));
  ASSERT_TRUE(source.ok()) << source.status().ToString();
  // One pass is 40 ms of frame sets plus one frame period (10 ms).
  const int64_t span = recorded.received[4] - recorded.received[0] + 10'000'000;
  int64_t last = 0;
  for (int i = 0; i < 12; ++i) {
    SourceFrameSet set;
    ASSERT_EQ((*source)->Read(kNanosPerSecond, &set), FrameSource::Next::kFrameSet);
    EXPECT_EQ(set.frame, uint64_t(1000 + i));  // counting on from the last when looping
    const int pass = i / 5, f = i % 5;
    EXPECT_EQ(set.received_ns, recorded.received[f] + pass * span);
    EXPECT_EQ(set.timestamps_ns[0], recorded.timestamps[f][0] + pass * span);
    EXPECT_TRUE(SameImage(set.images[2], recorded.images[f][2]));
    EXPECT_GT(set.received_ns, last);
    last = set.received_ns;
  }
  (*source)->Stop();
  SourceFrameSet set;
  EXPECT_EQ((*source)->Read(kNanosPerSecond, &set), FrameSource::Next::kEnd);
}

TEST(ReplaySource, RealtimeIsPacedAndOnTheHostClock) {
  const Recorded recorded = Record(TempDir("realtime"), Lossless(), 10);  // 90 ms of sets
  auto source = CreateReplaySource(ReplayOptions(recorded.path, true, false));
  ASSERT_TRUE(source.ok());
  EXPECT_TRUE((*source)->live());
  const int64_t start = NowRealtimeNs();
  std::vector<SourceFrameSet> sets;
  for (int tries = 0; sets.size() < 10 && tries < 1000; ++tries) {
    SourceFrameSet set;
    const FrameSource::Next next = (*source)->Read(3'000'000, &set);  // 3 ms: some time out
    ASSERT_NE(next, FrameSource::Next::kEnd);
    if (next == FrameSource::Next::kFrameSet) sets.push_back(std::move(set));
  }
  ASSERT_EQ(sets.size(), 10u);
  const int64_t elapsed = NowRealtimeNs() - start;
  EXPECT_GE(elapsed, 85'000'000);                                 // paced, not as fast as possible
  EXPECT_LT(std::abs(sets[0].received_ns - start), 500'000'000);  // re-stamped to now
  for (int f = 1; f < 10; ++f) {
    // Recorded intervals and offsets kept exactly.
    EXPECT_EQ(sets[f].received_ns - sets[0].received_ns,
              recorded.received[f] - recorded.received[0]);
    EXPECT_EQ(sets[f].timestamps_ns[0] - sets[f].received_ns,
              recorded.timestamps[f][0] - recorded.received[f]);
  }
  SourceFrameSet set;
  EXPECT_EQ((*source)->Read(kNanosPerSecond, &set), FrameSource::Next::kEnd);
}

TEST(ReplaySource, AnUnclosedRecordingReplaysUpToItsLastCompleteChunk) {
  McapWriterOptions writer;
  writer.chunk_size = 8 << 10;
  const Recorded recorded = Record(TempDir("cut"), Lossless(), 40, writer);
  const std::string cut = recorded.path + ".cut.mcap";
  fs::copy_file(recorded.path, cut);
  fs::resize_file(cut, fs::file_size(cut) * 2 / 3);
  auto source = CreateReplaySource(ReplayOptions(cut, false, false));
  ASSERT_TRUE(source.ok()) << source.status().ToString();
  int f = 0;
  SourceFrameSet set;
  while ((*source)->Read(kNanosPerSecond, &set) == FrameSource::Next::kFrameSet) {
    for (int c = 0; c < 3; ++c) EXPECT_TRUE(SameImage(set.images[c], recorded.images[f][c]));
    ++f;
  }
  EXPECT_GT(f, 10);
  EXPECT_LT(f, 40);
}

TEST(ReplaySource, RecordingsWithoutLosslessImagesAreRefused) {
  const Recorded none = Record(TempDir("none"), {}, 3);
  auto source = CreateReplaySource(ReplayOptions(none.path, false, false));
  ASSERT_FALSE(source.ok());
  EXPECT_EQ(source.status().message(), "recording " + none.path +
                                           " has no lossless images: record with images: "
                                           "lossless to replay");
  RecordingRequest preview;
  preview.images = RecordImages::kPreview;
  const Recorded previews = Record(TempDir("preview"), preview, 3);
  EXPECT_FALSE(CreateReplaySource(ReplayOptions(previews.path, false, false)).ok());

  const auto missing =
      CreateReplaySource(ReplayOptions(TempDir("missing") + "/x.mcap", false, false));
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.status().message().find("x.mcap"), std::string::npos);
  const std::string dir = TempDir("text");
  fs::create_directories(dir);
  const std::string text = dir + "/x.mcap";
  std::ofstream(text) << "not a recording";
  EXPECT_FALSE(CreateReplaySource(ReplayOptions(text, false, false)).ok());
}

}  // namespace
}  // namespace ttv
