#include "pipeline/pipeline.h"

#include <gtest/gtest.h>

#include <map>

#include "core/file_util.h"
#include "core/time.h"
#include "sim/simulator.h"

namespace ttv {
namespace {

// Time that goes back between two frame sets (the host's realtime clock stepped back) ends the
// tracks alive there (ball and racket), and no later state of a track is older than an earlier
// one of it.
TEST(Pipeline, TimeGoingBackEndsTheTracksAndStartsAfresh) {
  sim::SimulatorOptions o = sim::LoadScenario("rally", ResolveConfigPath("config/scenarios")).value();
  o.scene.duration_s = 3.0;
  o.rig.image_width = 320;
  o.rig.image_height = 256;
  std::unique_ptr<sim::Simulator> simulator = sim::Simulator::Create(o).value();
  PipelineOptions options;
  options.stroke.enabled = false;
  std::unique_ptr<Pipeline> pipeline = Pipeline::Create(options, simulator->rig()).value();

  // The step comes once a track has 10 measured states.
  uint64_t step_frame = simulator->num_frames();
  size_t measured_run = 0;
  const int64_t step_ns = -2 * kNanosPerSecond;
  std::optional<uint32_t> live_at_step;
  std::optional<uint32_t> ended_at_step;
  std::optional<uint32_t> racket_live_at_step, racket_ended_at_step;
  std::map<uint32_t, int64_t> racket_newest;
  std::vector<uint32_t> racket_older;
  size_t racket_after = 0;
  std::map<uint32_t, int64_t> newest;  // per track: its newest state
  std::vector<uint32_t> older;         // tracks with a state older than an earlier one
  size_t tracked_after = 0;
  for (uint64_t k = 0; k < simulator->num_frames(); ++k) {
    const sim::FrameSet set = simulator->Render(k);
    PipelineInput input;
    input.frame = k;
    input.timestamps_ns = set.timestamps_ns;
    if (k >= step_frame) {
      for (int64_t& t : input.timestamps_ns) {
        if (t >= 0) t += step_ns;
      }
    }
    for (const cv::Mat& image : set.images) input.images.push_back(&image);
    Result<PipelineResult> result = pipeline->Process(input);
    ASSERT_TRUE(result.ok()) << result.status().ToString();
    if (k == step_frame) {
      if (result->ball_ended) ended_at_step = result->ball_ended->track_id;
      if (result->racket_ended) racket_ended_at_step = result->racket_ended->track_id;
    }
    if (result->racket && result->racket->track_id != 0) {
      const uint32_t id = result->racket->track_id;
      if (k < step_frame) racket_live_at_step = id;
      const auto it = racket_newest.find(id);
      if (it != racket_newest.end() && result->racket->timestamp_ns < it->second) racket_older.push_back(id);
      racket_newest[id] = result->racket->timestamp_ns;
      if (k > step_frame) ++racket_after;
    } else if (k < step_frame) {
      racket_live_at_step.reset();
    }
    if (result->ball && result->ball->track_id != 0) {
      const uint32_t id = result->ball->track_id;
      if (k < step_frame) {
        measured_run = result->ball->measured ? measured_run + 1 : 0;
        if (measured_run >= 10) {
          step_frame = k + 1;
          live_at_step = id;
        }
      }
      const auto it = newest.find(id);
      if (it != newest.end() && result->ball->timestamp_ns < it->second) older.push_back(id);
      newest[id] = result->ball->timestamp_ns;
      if (k > step_frame && result->ball->measured) ++tracked_after;
      if (k >= step_frame) EXPECT_NE(std::optional<uint32_t>(id), live_at_step) << "frame " << k;
    }
  }
  ASSERT_TRUE(live_at_step.has_value()) << "no ball tracked before the step: the test shows nothing";
  EXPECT_EQ(ended_at_step, live_at_step);
  EXPECT_TRUE(older.empty()) << older.size() << " states older than their track's newest";
  EXPECT_GT(tracked_after, 20u);
  if (racket_live_at_step) EXPECT_EQ(racket_ended_at_step, racket_live_at_step);
  EXPECT_TRUE(racket_older.empty()) << racket_older.size() << " racket states older than their track's newest";
  EXPECT_GT(racket_after, 20u);
}

}  // namespace
}  // namespace ttv
