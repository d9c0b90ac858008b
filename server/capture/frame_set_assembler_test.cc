#include "capture/frame_set_assembler.h"

#include <gtest/gtest.h>

#include <map>
#include <random>

namespace ttv {
namespace {

constexpr int64_t kPeriod = 10'000'000;  // 100 Hz
constexpr int64_t kT0 = 1'750'000'000'000'000'000;

FrameSetAssemblerOptions Options(int cameras) {
  FrameSetAssemblerOptions options;
  options.num_cameras = cameras;
  options.period_ns = kPeriod;
  return options;
}

// A frame whose image holds its camera and index, to check which frame went where.
AssemblerFrame Frame(int camera, int index, int64_t timestamp, int64_t arrival) {
  AssemblerFrame frame;
  frame.timestamp_ns = timestamp;
  frame.arrival_ns = arrival;
  frame.image = cv::Mat(1, 2, CV_32SC1);
  frame.image.at<int>(0, 0) = camera;
  frame.image.at<int>(0, 1) = index;
  return frame;
}

TEST(FrameSetAssemblerTest, OptionsCheck) {
  EXPECT_TRUE(Options(2).Check().ok());
  FrameSetAssemblerOptions options = Options(2);
  options.num_cameras = 0;
  EXPECT_EQ(options.Check().field(), "num_cameras");
  options = Options(2);
  options.match_window_periods = 1.0;
  EXPECT_EQ(options.Check().field(), "match_window_periods");
}

TEST(FrameSetAssemblerTest, CompleteSetIsEmittedAtOnce) {
  FrameSetAssembler assembler(Options(2));
  std::vector<AssembledSet> sets;
  // Both cameras live (seen once), then a frame of each 2 ms apart.
  ASSERT_TRUE(assembler.Add(0, Frame(0, 0, kT0, kT0 + 1'000'000)));
  ASSERT_TRUE(assembler.Add(1, Frame(1, 0, kT0 + 2'000'000, kT0 + 3'000'000)));
  EXPECT_EQ(assembler.Poll(kT0 + 3'000'000, &sets), 1u);
  ASSERT_EQ(sets.size(), 1u);
  EXPECT_EQ(sets[0].timestamps_ns, (std::vector<int64_t>{kT0, kT0 + 2'000'000}));
  EXPECT_EQ(sets[0].reference_ns, kT0);
  EXPECT_EQ(sets[0].images[1].at<int>(0, 0), 1);
  EXPECT_FALSE(assembler.Deadline().has_value());
}

TEST(FrameSetAssemblerTest, WaitsForALiveCameraThenGivesUp) {
  FrameSetAssembler assembler(Options(2));
  std::vector<AssembledSet> sets;
  ASSERT_TRUE(assembler.Add(0, Frame(0, 0, kT0, kT0 + 1'000'000)));
  ASSERT_TRUE(assembler.Add(1, Frame(1, 0, kT0 + 1'000'000, kT0 + 2'000'000)));
  EXPECT_EQ(assembler.Poll(kT0 + 2'000'000, &sets), 1u);
  // The next frame of cam0 arrives; cam1 is live and may still deliver: wait.
  ASSERT_TRUE(assembler.Add(0, Frame(0, 1, kT0 + kPeriod, kT0 + kPeriod + 1'000'000)));
  EXPECT_EQ(assembler.Poll(kT0 + kPeriod + 1'000'000, &sets), 0u);
  ASSERT_TRUE(assembler.Deadline().has_value());
  EXPECT_EQ(*assembler.Deadline(), kT0 + kPeriod + 1'000'000 + kPeriod * 3 / 2);
  // Just before the deadline: still waiting; at it: emitted without cam1.
  EXPECT_EQ(assembler.Poll(*assembler.Deadline() - 1, &sets), 0u);
  EXPECT_EQ(assembler.Poll(kT0 + kPeriod + 1'000'000 + kPeriod * 3 / 2, &sets), 1u);
  ASSERT_EQ(sets.size(), 2u);
  EXPECT_EQ(sets[1].timestamps_ns, (std::vector<int64_t>{kT0 + kPeriod, -1}));
  EXPECT_TRUE(sets[1].images[1].empty());
  // cam1's frame of that set comes too late: stale, dropped and counted.
  EXPECT_FALSE(assembler.Add(1, Frame(1, 1, kT0 + kPeriod + 1'000'000, kT0 + 3 * kPeriod)));
  EXPECT_EQ(assembler.dropped(1), 1u);
}

TEST(FrameSetAssemblerTest, ANewerFrameShowsTheCameraHasNone) {
  FrameSetAssembler assembler(Options(2));
  std::vector<AssembledSet> sets;
  ASSERT_TRUE(assembler.Add(1, Frame(1, 0, kT0 - kPeriod, kT0 - kPeriod)));
  EXPECT_EQ(assembler.Poll(kT0 - kPeriod, &sets), 1u);  // cam0 never seen: not waited for
  ASSERT_TRUE(assembler.Add(0, Frame(0, 0, kT0, kT0 + 500'000)));
  // cam1 dropped its frame near kT0; its next one (kT0 + period) shows it has none for this set.
  ASSERT_TRUE(assembler.Add(1, Frame(1, 2, kT0 + kPeriod, kT0 + kPeriod + 500'000)));
  EXPECT_EQ(assembler.Poll(kT0 + kPeriod + 500'000, &sets), 1u);
  EXPECT_EQ(sets.back().timestamps_ns, (std::vector<int64_t>{kT0, -1}));
  // cam1's frame is still pending, for the next set.
  ASSERT_TRUE(assembler.Add(0, Frame(0, 1, kT0 + kPeriod + 100, kT0 + kPeriod + 600'000)));
  EXPECT_EQ(assembler.Poll(kT0 + kPeriod + 600'000, &sets), 1u);
  EXPECT_EQ(sets.back().timestamps_ns, (std::vector<int64_t>{kT0 + kPeriod + 100, kT0 + kPeriod}));
}

TEST(FrameSetAssemblerTest, LostCameraIsNotWaitedFor) {
  FrameSetAssembler assembler(Options(2));
  std::vector<AssembledSet> sets;
  ASSERT_TRUE(assembler.Add(0, Frame(0, 0, kT0, kT0)));
  ASSERT_TRUE(assembler.Add(1, Frame(1, 0, kT0, kT0)));
  EXPECT_EQ(assembler.Poll(kT0, &sets), 1u);
  // cam1 goes silent. While it is live (3 periods), sets wait; then they go out at once.
  for (int k = 1; k < 10; ++k) {
    const int64_t t = kT0 + k * kPeriod;
    ASSERT_TRUE(assembler.Add(0, Frame(0, k, t, t)));
    assembler.Poll(t, &sets);
    if (k <= 3) {
      EXPECT_TRUE(assembler.Deadline().has_value()) << k;  // waiting for cam1
    }
    if (k > 3) {
      EXPECT_EQ(sets.size(), static_cast<size_t>(k + 1)) << k;  // every set is out at once
      EXPECT_FALSE(assembler.Deadline().has_value()) << k;
    }
  }
  // Forget makes it not live at once.
  assembler.Add(1, Frame(1, 10, kT0 + 10 * kPeriod, kT0 + 10 * kPeriod));
  assembler.Poll(kT0 + 10 * kPeriod, &sets);
  assembler.Forget(1);
  ASSERT_TRUE(assembler.Add(0, Frame(0, 11, kT0 + 11 * kPeriod, kT0 + 11 * kPeriod)));
  EXPECT_EQ(assembler.Poll(kT0 + 11 * kPeriod, &sets), 1u);
}

TEST(FrameSetAssemblerTest, OutOfOrderAndOverflowAreDropped) {
  FrameSetAssemblerOptions options = Options(2);
  options.max_pending_per_camera = 2;
  FrameSetAssembler assembler(options);
  ASSERT_TRUE(assembler.Add(0, Frame(0, 0, kT0, kT0)));
  EXPECT_FALSE(assembler.Add(0, Frame(0, 1, kT0, kT0)));  // same stamp twice
  EXPECT_FALSE(assembler.Add(0, Frame(0, 2, kT0 - 1, kT0)));
  EXPECT_EQ(assembler.dropped(0), 2u);
  ASSERT_TRUE(assembler.Add(0, Frame(0, 3, kT0 + kPeriod, kT0)));
  ASSERT_TRUE(assembler.Add(0, Frame(0, 4, kT0 + 2 * kPeriod, kT0)));  // the oldest goes
  EXPECT_EQ(assembler.dropped(0), 3u);
  std::vector<AssembledSet> sets;
  assembler.Poll(kT0, &sets);
  ASSERT_EQ(sets.size(), 2u);
  EXPECT_EQ(sets[0].images[0].at<int>(0, 1), 3);
  EXPECT_EQ(sets[1].images[0].at<int>(0, 1), 4);
}

// Four unsynchronised cameras with phase offsets, jitter, drops and random arrival order:
// every frame is emitted exactly once or counted as dropped, sets are ordered, each set spans
// at most the match window, and almost every set is complete.
TEST(FrameSetAssemblerTest, RandomisedStream) {
  constexpr int kCameras = 4;
  FrameSetAssembler assembler(Options(kCameras));
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const double phase[kCameras] = {0.0, 0.13, 0.31, 0.42};  // periods
  struct Event {
    int camera, index;
    int64_t timestamp;
  };
  std::multimap<int64_t, Event> arrivals;
  int sent = 0;
  for (int k = 0; k < 2000; ++k) {
    for (int c = 0; c < kCameras; ++c) {
      if (unit(rng) < 0.01) continue;  // dropped by the camera
      const int64_t ts = kT0 + static_cast<int64_t>((k + phase[c]) * kPeriod + 20'000 * unit(rng));
      const int64_t arrival = ts + 1'000'000 + static_cast<int64_t>(3'000'000 * unit(rng));
      arrivals.insert({arrival, {c, k, ts}});
      ++sent;
    }
  }
  std::vector<AssembledSet> sets;
  int accepted = 0;
  for (const auto& [arrival, event] : arrivals) {
    assembler.Poll(arrival, &sets);
    accepted +=
        assembler.Add(event.camera, Frame(event.camera, event.index, event.timestamp, arrival));
  }
  assembler.Poll(std::prev(arrivals.end())->first + 10 * kPeriod, &sets);
  int emitted = 0, complete = 0;
  int64_t last_reference = 0;
  std::map<std::pair<int, int>, int> seen;
  for (const AssembledSet& set : sets) {
    EXPECT_GT(set.reference_ns, last_reference);
    last_reference = set.reference_ns;
    int members = 0;
    for (int c = 0; c < kCameras; ++c) {
      if (set.timestamps_ns[c] < 0) continue;
      ++members;
      EXPECT_GE(set.timestamps_ns[c], set.reference_ns);
      EXPECT_LE(set.timestamps_ns[c], set.reference_ns + kPeriod / 2);
      EXPECT_EQ(set.images[c].at<int>(0, 0), c);
      ++seen[{c, set.images[c].at<int>(0, 1)}];
    }
    emitted += members;
    complete += members == kCameras;
  }
  for (const auto& [key, count] : seen) EXPECT_EQ(count, 1) << key.first << "/" << key.second;
  uint64_t dropped = 0;
  for (int c = 0; c < kCameras; ++c) dropped += assembler.dropped(c);
  EXPECT_EQ(emitted + static_cast<int>(dropped), sent);
  EXPECT_EQ(emitted, accepted);
  EXPECT_LT(dropped, 20u);
  // ~4 % of the sets lack a camera (1 % drops per camera); allow for the start.
  EXPECT_GT(complete, 1850) << sets.size() << " sets";
}

}  // namespace
}  // namespace ttv
