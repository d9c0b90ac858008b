#include "pipeline/live_pipeline.h"

#include <gtest/gtest.h>

#include <chrono>
#include <thread>

#include "core/time.h"
#include "sim/rig_presets.h"
#include "ttvision/v1/envelope.pb.h"

namespace ttv {
namespace {

Rig SmallRig() {
  sim::RigPresetOptions preset;
  preset.name = "parallel2";
  preset.image_width = 160;
  preset.image_height = 128;
  return sim::MakePresetRig(preset).value();
}

// `count` grey frame sets, one every period_ms, stamped on the host clock.
class FakeSource final : public FrameSource {
 public:
  FakeSource(bool live, int count, int period_ms) : live_(live), count_(count), period_ms_(period_ms) {}
  SourceType type() const override { return SourceType::kDataset; }
  Rig rig() const override { return rig_; }
  bool live() const override { return live_; }
  std::vector<CameraHealth> Health() const override { return {}; }
  Next Read(int64_t, SourceFrameSet* out) override {
    if (next_ >= count_) return Next::kEnd;
    std::this_thread::sleep_for(std::chrono::milliseconds(period_ms_));
    out->frame = static_cast<uint64_t>(next_++);
    out->images.assign(rig_.cameras.size(), cv::Mat());
    for (cv::Mat& image : out->images) image = cv::Mat(128, 160, CV_8UC3, cv::Scalar(40, 40, 40));
    out->timestamps_ns.assign(rig_.cameras.size(), NowRealtimeNs());
    out->received_ns = NowRealtimeNs();
    return Next::kFrameSet;
  }

 private:
  Rig rig_ = SmallRig();
  bool live_;
  int count_, period_ms_;
  int next_ = 0;
};

class NullPublisher final : public Publisher {
 public:
  void Publish(std::shared_ptr<const ttvision::v1::Envelope>) override { ++messages; }
  bool Wants(std::string_view) const override { return false; }
  std::atomic<int> messages{0};
};

// A slow consumer: every frame set it is handed takes `delay_ms` of the processing thread.
class SlowSink final : public RecordingSink {
 public:
  explicit SlowSink(int delay_ms) : delay_ms_(delay_ms) {}
  void WriteFrameSet(uint64_t frame, const std::vector<cv::Mat>& images, const std::vector<int64_t>& timestamps_ns,
                     int64_t) override {
    std::this_thread::sleep_for(std::chrono::milliseconds(delay_ms_));
    std::lock_guard<std::mutex> lock(mutex);
    frames.push_back(frame);
    for (size_t i = 0; i < images.size(); ++i) {
      if (images[i].empty() || timestamps_ns[i] < 0) ++incomplete;
    }
  }
  void Write(std::shared_ptr<const ttvision::v1::Envelope>) override {}
  bool wants_previews() const override { return false; }
  std::mutex mutex;
  std::vector<uint64_t> frames;
  int incomplete = 0;

 private:
  int delay_ms_;
};

LiveStats RunUntilEnd(LivePipeline& live) {
  for (int k = 0; k < 2000; ++k) {
    const LiveStats s = live.stats();
    if (s.source_ended && s.frame_sets_processed + s.frame_sets_dropped + s.frame_sets_failed == s.frame_sets_read) {
      return s;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ADD_FAILURE() << "the live pipeline did not finish";
  return live.stats();
}

TEST(LivePipeline, DropsWholeFrameSetsWhenProcessingFallsBehindALiveSource) {
  NullPublisher publisher;
  auto sink = std::make_shared<SlowSink>(12);
  LivePipelineOptions options;
  options.queue_frame_sets = 2;
  auto live = LivePipeline::Start(options, PipelineOptions(), std::make_unique<FakeSource>(true, 120, 3), &publisher).value();
  live->SetRecorder(sink);
  const LiveStats s = RunUntilEnd(*live);
  live->Stop();
  EXPECT_EQ(s.frame_sets_read, 120u);
  EXPECT_GT(s.frame_sets_dropped, 30u);  // processing runs at a quarter of the source's rate
  EXPECT_EQ(s.frame_sets_failed, 0u);
  EXPECT_EQ(s.frame_sets_processed + s.frame_sets_dropped, 120u);
  std::lock_guard<std::mutex> lock(sink->mutex);
  EXPECT_EQ(sink->incomplete, 0);  // what was processed was whole
  for (size_t k = 1; k < sink->frames.size(); ++k) EXPECT_GT(sink->frames[k], sink->frames[k - 1]);
  // Latency does not grow: a set waits behind at most queue_frame_sets others.
  EXPECT_LT(s.capture_latency.p99_s, 0.1);  // unbounded, it would reach ~1 s
}

TEST(LivePipeline, BlocksAFileSourceInsteadOfDropping) {
  NullPublisher publisher;
  auto sink = std::make_shared<SlowSink>(6);
  auto live = LivePipeline::Start(LivePipelineOptions(), PipelineOptions(), std::make_unique<FakeSource>(false, 60, 0),
                                  &publisher)
                  .value();
  live->SetRecorder(sink);
  const LiveStats s = RunUntilEnd(*live);
  live->Stop();
  EXPECT_EQ(s.frame_sets_dropped, 0u);
  EXPECT_EQ(s.frame_sets_processed, 60u);
  std::lock_guard<std::mutex> lock(sink->mutex);
  // The recorder is attached after the pipeline started (the first sets may be processed before
  // it, more of them on a busy machine): every set from its first on reaches it, none is skipped.
  ASSERT_FALSE(sink->frames.empty());
  EXPECT_LT(sink->frames.front(), 30u);
  EXPECT_EQ(sink->frames.back(), 59u);
  EXPECT_EQ(sink->frames.size(), 60u - sink->frames.front());
}

TEST(LivePipeline, ChecksOptionsAndReconfiguresLive) {
  NullPublisher publisher;
  LivePipelineOptions bad;
  bad.queue_frame_sets = 0;
  const auto refused = LivePipeline::Start(bad, PipelineOptions(), std::make_unique<FakeSource>(true, 1, 0), &publisher);
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.status().field(), "queue_frame_sets");
  auto live = LivePipeline::Start(LivePipelineOptions(), PipelineOptions(), std::make_unique<FakeSource>(true, 50, 2),
                                  &publisher)
                  .value();
  PipelineOptions options;
  options.threads = 0;
  EXPECT_FALSE(live->Reconfigure(options).ok());
  options.threads = 1;
  options.tracker.forecast.hitting_plane_x = 1.2;
  EXPECT_TRUE(live->Reconfigure(options).ok());
  EXPECT_DOUBLE_EQ(live->pipeline_options().tracker.forecast.hitting_plane_x, 1.2);
  const LiveStats s = RunUntilEnd(*live);
  EXPECT_EQ(s.frame_sets_failed, 0u);
  live->Stop();
}

}  // namespace
}  // namespace ttv
