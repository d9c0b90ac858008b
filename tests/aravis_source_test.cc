// The Aravis source against Aravis' real GigE Vision stack: fake_gige_camera processes (Aravis'
// GV fake camera serving the simulator's images over loopback) as the rig's cameras.
#include "capture/aravis_source.h"

#include <fcntl.h>
#include <gtest/gtest.h>
#include <poll.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <map>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "core/rig.h"
#include "core/time.h"
#include "sim/simulator.h"
#include "aravis_harness.h"

namespace ttv {
namespace {

using namespace aravis_testing;  // NOLINT(google-build-using-namespace): the harness
namespace fs = std::filesystem;

class AravisSourceTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (std::getenv("TTV_TEST_DEBUG") != nullptr) SetLogLevel(LogLevel::kDebug);
    dir_ = fs::temp_directory_path() /
           StrCat("ttv_aravis_", ::getpid(), "_",
                  ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  SourceOptions Options(const std::string& rig, int cameras) const {
    SourceOptions options;
    options.type = SourceType::kAravis;
    options.rig = rig;
    for (int c = 0; c < cameras; ++c) {
      AravisCameraOptions camera;
      camera.name = StrCat("cam", c);
      camera.address = Address(c);
      options.cameras.push_back(camera);
    }
    return options;
  }

  static CameraHealth HealthOf(const FrameSource& source, size_t camera) {
    return source.Health()[camera];
  }

  fs::path dir_;
};

// Two cameras stream Mono8: images of the right size and content, stamped on the host clock at
// their end of exposure; one camera is killed (it shows as disconnected, the other keeps
// streaming), restarted (it reconnects and streams again).
TEST_F(AravisSourceTest, StreamsLosesAndRecoversACamera) {
  constexpr double kFps = 30.0;
  Expected expected(kFps, false);
  const std::string rig = (dir_ / "rig.yaml").string();
  expected.WriteRig(PixelFormat::kMono8, rig);
  FakeCamera cam0, cam1;
  const std::string truth0 = (dir_ / "truth0").string(), truth1 = (dir_ / "truth1").string();
  cam0.Start(CameraArgs(0, "Mono8", kFps, kWidth, kHeight, kFrames, truth0));
  cam1.Start(CameraArgs(1, "Mono8", kFps, kWidth, kHeight, kFrames, truth1));
  if (HasFatalFailure()) return;

  const int64_t t_open = NowMonotonicNs();
  Result<std::unique_ptr<FrameSource>> opened = CreateAravisSource(Options(rig, 2));
  ASSERT_TRUE(opened.ok()) << opened.status().ToString();
  std::printf("open: %.0f ms\n", NanosToSeconds(NowMonotonicNs() - t_open) * 1e3);
  FrameSource& source = **opened;
  EXPECT_EQ(source.type(), SourceType::kAravis);
  EXPECT_TRUE(source.live());
  ASSERT_EQ(source.rig().cameras.size(), 2u);

  // 3 s of streaming.
  SourceFrameSet set;
  int sets = 0, complete = 0, matched = 0, images = 0;
  int later_sets = 0, later_complete = 0;  // after the first half second (both connected)
  std::vector<int64_t> last(2, 0);
  std::vector<double> latency_ms;                   // received - timestamp
  std::vector<std::pair<size_t, int64_t>> settled;  // camera, timestamp after the first second
  int shifted = 0;
  const int64_t t_stream = NowMonotonicNs();
  while (NowMonotonicNs() - t_stream < 3 * kNanosPerSecond) {
    const FrameSource::Next next = source.Read(500 * kMs, &set);
    ASSERT_EQ(next, FrameSource::Next::kFrameSet);
    ASSERT_EQ(set.images.size(), 2u);
    ASSERT_EQ(set.timestamps_ns.size(), 2u);
    EXPECT_EQ(set.frame, static_cast<uint64_t>(sets));
    ++sets;
    int present = 0;
    for (size_t c = 0; c < 2; ++c) {
      if (set.timestamps_ns[c] < 0) {
        EXPECT_TRUE(set.images[c].empty());
        continue;
      }
      ++present;
      ++images;
      const cv::Mat& image = set.images[c];
      ASSERT_EQ(image.type(), CV_8UC1);
      ASSERT_EQ(image.cols, kWidth);
      ASSERT_EQ(image.rows, kHeight);
      const int64_t ts = set.timestamps_ns[c];
      EXPECT_GT(ts, last[c]) << "camera " << c;
      last[c] = ts;
      latency_ms.push_back(NanosToSeconds(set.received_ns - ts) * 1e3);
      if (NowMonotonicNs() - t_stream > kNanosPerSecond) settled.emplace_back(c, ts);
      const Match match = MatchFrame(&expected, c, ts, image, cv::COLOR_BGR2GRAY);
      matched += match.psnr > 40.0;
      shifted += match.psnr > 40.0 && match.shift != 0;
    }
    complete += present == 2;
    if (NowMonotonicNs() - t_stream > kNanosPerSecond / 2) {
      ++later_sets;
      later_complete += present == 2;
    }
  }
  // The time mapping against the fake cameras' own record of their ends of exposure.
  const std::vector<int64_t> truth[2] = {ReadTruth(truth0), ReadTruth(truth1)};
  std::vector<double> error_ms;
  for (const auto& [c, ts] : settled)
    error_ms.push_back(NanosToSeconds(TruthError(truth[c], ts)) * 1e3);
  std::sort(latency_ms.begin(), latency_ms.end());
  std::sort(error_ms.begin(), error_ms.end());
  ASSERT_FALSE(error_ms.empty());
  ASSERT_FALSE(latency_ms.empty());
  const auto quantile = [](const std::vector<double>& v, double q) {
    return v[static_cast<size_t>(q * static_cast<double>(v.size() - 1))];
  };
  std::printf(
      "3 s: %d sets, %d complete, %d images, %d match the simulator (PSNR > 40 dB; %d "
      "one frame off)\n",
      sets, complete, images, matched, shifted);
  std::printf("set received - end of exposure: min %.2f median %.2f max %.2f ms\n",
              latency_ms.front(), quantile(latency_ms, 0.5), latency_ms.back());
  std::printf(
      "after 1 s, stamp - true end of exposure: min %.3f median %.3f p95 %.3f max %.3f ms\n",
      error_ms.front(), quantile(error_ms, 0.5), quantile(error_ms, 0.95), error_ms.back());
  EXPECT_GT(sets, 3 * kFps * 0.8);
  // A set goes out without a camera whose frame is 1.5 periods later than the other's: on a
  // loaded machine (two cores, fake cameras included) that happens now and then.
  EXPECT_GT(later_complete, later_sets * 0.8);
  EXPECT_GT(matched, images * 0.95);
  EXPECT_GT(latency_ms.front(), -1.0);  // a frame is never stamped after its set was complete
  EXPECT_LT(quantile(latency_ms, 0.5), 15.0);
  // Late by the fake camera's shortest "readout" (its delay to the first packet), never early.
  EXPECT_GT(error_ms.front(), -0.2);
  EXPECT_LT(quantile(error_ms, 0.5), 3.0);
  EXPECT_LT(quantile(error_ms, 0.95), 5.0);
  for (size_t c = 0; c < 2; ++c) {
    const CameraHealth health = HealthOf(source, c);
    EXPECT_EQ(health.state, CameraState::kStreaming) << health.message;
    EXPECT_NEAR(health.fps, kFps, kFps * 0.2) << c;
    EXPECT_GT(health.frames, 60u);
    // Loopback UDP loses packets when the receiving thread waits for a core (10 of 90 frames
    // seen beside a build); the frames delivered are asserted above.
    EXPECT_LT(health.frames_dropped, health.frames / 3);
    EXPECT_NEAR(health.exposure_s, 0.004, 1e-6);
    EXPECT_GT(health.last_timestamp_ns, 0);
    std::printf("cam%zu: %s, %.1f fps, %llu frames, %llu dropped\n", c,
                std::string(CameraStateName(health.state)).c_str(), health.fps,
                static_cast<unsigned long long>(health.frames),
                static_cast<unsigned long long>(health.frames_dropped));
  }

  // cam1 dies: disconnected within 2 s; cam0's frames keep coming.
  cam1.Kill(SIGKILL);
  const int64_t t_kill = NowMonotonicNs();
  int64_t t_lost = 0;
  int alone = 0;
  while (NowMonotonicNs() - t_kill < 4 * kNanosPerSecond) {
    if (source.Read(500 * kMs, &set) == FrameSource::Next::kFrameSet && set.timestamps_ns[0] >= 0 &&
        set.timestamps_ns[1] < 0) {
      ++alone;
    }
    if (t_lost == 0 && HealthOf(source, 1).state == CameraState::kDisconnected)
      t_lost = NowMonotonicNs();
    if (t_lost != 0 && NowMonotonicNs() - t_lost > kNanosPerSecond) break;
  }
  ASSERT_NE(t_lost, 0) << "cam1 still " << CameraStateName(HealthOf(source, 1).state);
  const double lost_s = NanosToSeconds(t_lost - t_kill);
  std::printf("cam1 killed: disconnected after %.2f s (%s); %d sets with cam0 alone meanwhile\n",
              lost_s, HealthOf(source, 1).message.c_str(), alone);
  EXPECT_LT(lost_s, 2.0);
  EXPECT_GT(alone, 20);
  EXPECT_EQ(HealthOf(source, 0).state, CameraState::kStreaming);
  EXPECT_FALSE(HealthOf(source, 1).message.empty());

  // cam1 comes back: streaming again.
  const int64_t t_restart = NowMonotonicNs();
  cam1.Start(CameraArgs(1, "Mono8", kFps));
  if (HasFatalFailure()) return;
  const int64_t t_ready = NowMonotonicNs();
  int64_t t_back = 0;
  while (NowMonotonicNs() - t_ready < 8 * kNanosPerSecond) {
    if (source.Read(500 * kMs, &set) == FrameSource::Next::kFrameSet && set.timestamps_ns[1] >= 0) {
      t_back = NowMonotonicNs();
      break;
    }
  }
  ASSERT_NE(t_back, 0) << "cam1 did not come back: " << HealthOf(source, 1).message;
  std::printf("cam1 restarted: process ready after %.2f s, frames again %.2f s after ready\n",
              NanosToSeconds(t_ready - t_restart), NanosToSeconds(t_back - t_ready));
  EXPECT_LT(NanosToSeconds(t_back - t_ready), 3.0);
  int both = 0;
  for (int i = 0; i < 30; ++i) {
    ASSERT_EQ(source.Read(500 * kMs, &set), FrameSource::Next::kFrameSet);
    if (set.timestamps_ns[0] >= 0 && set.timestamps_ns[1] >= 0) {
      ++both;
      EXPECT_GT(
          MatchFrame(&expected, 1, set.timestamps_ns[1], set.images[1], cv::COLOR_BGR2GRAY).psnr,
          40.0);
    }
  }
  // Unsynchronised cameras grouped by time: right after a reconnection, and on a busy machine, a
  // few sets lack one camera (25 of 30 were complete once in CI); most must be complete.
  EXPECT_GE(both, 20);
  EXPECT_EQ(HealthOf(source, 1).state, CameraState::kStreaming);

  source.Stop();
  EXPECT_EQ(source.Read(10 * kMs, &set), FrameSource::Next::kEnd);
}

// RGB8 into a bgr8 rig camera, found by serial number, triggered by software; exposure and gain
// changed live.
TEST_F(AravisSourceTest, SoftwareTriggerSerialAndControls) {
  constexpr double kFps = 20.0;
  Expected expected(kFps, false);
  const std::string rig = (dir_ / "rig.yaml").string();
  expected.WriteRig(PixelFormat::kBgr8, rig);
  FakeCamera cam0;
  cam0.Start(CameraArgs(0, "RGB8", kFps));
  if (HasFatalFailure()) return;
  SourceOptions options = Options(rig, 1);
  options.cameras[0].address.clear();
  options.cameras[0].serial = Serial(0);
  options.cameras[0].trigger = "software";
  options.cameras[0].exposure_s = 0.003;
  Result<std::unique_ptr<FrameSource>> opened = CreateAravisSource(options);
  ASSERT_TRUE(opened.ok()) << opened.status().ToString();
  FrameSource& source = **opened;

  SourceFrameSet set;
  int images = 0, matched = 0;
  const int64_t t0 = NowMonotonicNs();
  while (NowMonotonicNs() - t0 < 2 * kNanosPerSecond) {
    if (source.Read(500 * kMs, &set) != FrameSource::Next::kFrameSet) continue;
    ASSERT_EQ(set.images.size(), 2u);
    EXPECT_LT(set.timestamps_ns[1], 0);  // cam1 has no source.cameras entry
    if (set.timestamps_ns[0] < 0) continue;
    ++images;
    ASSERT_EQ(set.images[0].type(), CV_8UC3);
    // The software trigger's instants are not on the period grid: match any nearby frame.
    matched += MatchFrame(&expected, 0, set.timestamps_ns[0], set.images[0], -1).psnr > 40.0;
  }
  const CameraHealth health = HealthOf(source, 0);
  std::printf("software trigger at %.0f Hz: %d images in 2 s, %d match, fps %.1f\n", kFps, images,
              matched, health.fps);
  EXPECT_EQ(health.state, CameraState::kStreaming) << health.message;
  EXPECT_NEAR(health.fps, kFps, kFps * 0.25);
  EXPECT_GT(images, 30);
  EXPECT_GT(matched, images * 0.9);
  EXPECT_NEAR(health.exposure_s, 0.003, 1e-6);
  EXPECT_EQ(HealthOf(source, 1).state, CameraState::kDisconnected);

  CameraControl control;
  control.exposure_s = 0.002;
  control.gain_db = 3.0;
  const Status set_status = source.SetControl("cam0", control);
  EXPECT_TRUE(set_status.ok()) << set_status.ToString();
  EXPECT_NEAR(HealthOf(source, 0).exposure_s, 0.002, 1e-6);
  EXPECT_NEAR(HealthOf(source, 0).gain_db, 3.0, 1e-6);
  control = {};
  control.gain_db = 50.0;  // GainRaw is 0..10 on the fake camera
  const Status rejected = source.SetControl("cam0", control);
  EXPECT_EQ(rejected.field(), "gain_db") << rejected.ToString();
  EXPECT_EQ(source.SetControl("cam7", control).code(), StatusCode::kNotFound);
  EXPECT_EQ(source.Read(500 * kMs, &set), FrameSource::Next::kFrameSet);  // still streaming
}

// Errors at the start: a camera the rig lacks, a pixel format the camera lacks; an absent camera
// is no error (it shows as disconnected), and a BayerRG8 camera delivers its mosaic.
TEST_F(AravisSourceTest, StartErrorsAbsentCameraAndBayer) {
  constexpr double kFps = 25.0;
  Expected expected(kFps, true);
  const std::string rig = (dir_ / "rig.yaml").string();
  expected.WriteRig(PixelFormat::kBayerRg8, rig);

  SourceOptions options = Options(rig, 2);
  options.cameras[1].name = "cam9";
  Result<std::unique_ptr<FrameSource>> bad = CreateAravisSource(options);
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.status().field(), "cameras[1].name");
  EXPECT_NE(bad.status().message().find("cam9"), std::string::npos) << bad.status().message();

  FakeCamera cam0;
  cam0.Start(CameraArgs(0, "BayerRG8", kFps));
  if (HasFatalFailure()) return;
  options = Options(rig, 2);
  options.cameras[0].pixel_format = "YUV422_8";
  bad = CreateAravisSource(options);
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.status().field(), "cameras[0].pixel_format") << bad.status().ToString();
  std::printf("rejected: %s\n", bad.status().ToString().c_str());

  // cam1 is absent: no error; it is disconnected and cam0 streams its mosaic.
  options = Options(rig, 2);
  const int64_t t_open = NowMonotonicNs();
  Result<std::unique_ptr<FrameSource>> opened = CreateAravisSource(options);
  ASSERT_TRUE(opened.ok()) << opened.status().ToString();
  std::printf("open with an absent camera: %.0f ms\n",
              NanosToSeconds(NowMonotonicNs() - t_open) * 1e3);
  FrameSource& source = **opened;
  SourceFrameSet set;
  int images = 0, matched = 0;
  const int64_t t0 = NowMonotonicNs();
  while (NowMonotonicNs() - t0 < 1500 * kMs) {
    if (source.Read(500 * kMs, &set) != FrameSource::Next::kFrameSet || set.timestamps_ns[0] < 0)
      continue;
    ASSERT_EQ(set.images[0].type(), CV_8UC1);
    ++images;
    matched += MatchFrame(&expected, 0, set.timestamps_ns[0], set.images[0], -1).psnr > 40.0;
  }
  EXPECT_GT(images, 25);
  EXPECT_GT(matched, images * 0.95);
  const CameraHealth absent = HealthOf(source, 1);
  EXPECT_EQ(absent.state, CameraState::kDisconnected);
  EXPECT_NE(absent.message.find("no GigE Vision camera answers"), std::string::npos)
      << absent.message;
  const Status status = source.SetControl("cam1", CameraControl{0.002, std::nullopt});
  EXPECT_EQ(status.code(), StatusCode::kUnavailable);
}

// A camera that freezes (SIGSTOP: as a pulled cable) shows as disconnected; when it thaws, it still
// holds the old session until its heartbeat times out (3 s), then takes the source again.
TEST_F(AravisSourceTest, FrozenCameraRecovers) {
  constexpr double kFps = 30.0;
  Expected expected(kFps, false);
  const std::string rig = (dir_ / "rig.yaml").string();
  expected.WriteRig(PixelFormat::kMono8, rig);
  FakeCamera cam0;
  cam0.Start(CameraArgs(0, "Mono8", kFps));
  if (HasFatalFailure()) return;
  Result<std::unique_ptr<FrameSource>> opened = CreateAravisSource(Options(rig, 1));
  ASSERT_TRUE(opened.ok()) << opened.status().ToString();
  FrameSource& source = **opened;
  SourceFrameSet set;
  for (int i = 0; i < 15; ++i)
    ASSERT_EQ(source.Read(500 * kMs, &set), FrameSource::Next::kFrameSet);
  cam0.Signal(SIGSTOP);
  const int64_t t_stop = NowMonotonicNs();
  while (HealthOf(source, 0).state != CameraState::kDisconnected &&
         NowMonotonicNs() - t_stop < 3 * kNanosPerSecond) {
    source.Read(100 * kMs, &set);
  }
  const double lost_s = NanosToSeconds(NowMonotonicNs() - t_stop);
  EXPECT_EQ(HealthOf(source, 0).state, CameraState::kDisconnected);
  EXPECT_EQ(source.Read(200 * kMs, &set), FrameSource::Next::kTimeout);  // no camera, no sets
  ::usleep(1'000'000);
  cam0.Signal(SIGCONT);
  const int64_t t_cont = NowMonotonicNs();
  int64_t t_back = 0;
  while (NowMonotonicNs() - t_cont < 10 * kNanosPerSecond) {
    if (source.Read(500 * kMs, &set) == FrameSource::Next::kFrameSet) {
      t_back = NowMonotonicNs();
      break;
    }
  }
  std::printf("frozen: disconnected after %.2f s; thawed: frames again after %.2f s (%s)\n", lost_s,
              t_back ? NanosToSeconds(t_back - t_cont) : -1.0, HealthOf(source, 0).message.c_str());
  ASSERT_NE(t_back, 0) << HealthOf(source, 0).message;
  EXPECT_LT(lost_s, 2.0);
}

// Acquisition throughput and CPU over loopback (not run by default; figures for the notes):
//   aravis_source_tests --gtest_also_run_disabled_tests --gtest_filter='*Throughput*'
// TTV_THROUGHPUT=WxH,FPS,CAMERAS,SECONDS,FORMAT (default 1280x1024,150,1,10,Mono8).
TEST_F(AravisSourceTest, DISABLED_LoopbackThroughput) {
  int width = 1280, height = 1024, cameras = 1;
  double fps = 150.0, seconds = 10.0;
  char format[32] = "Mono8";
  if (const char* spec = std::getenv("TTV_THROUGHPUT")) {
    std::sscanf(spec, "%dx%d,%lf,%d,%lf,%31s", &width, &height, &fps, &cameras, &seconds, format);
  }
  const bool mono = std::string(format) == "Mono8";
  Expected expected(fps, std::string(format) == "BayerRG8", width, height);
  const std::string rig = (dir_ / "rig.yaml").string();
  expected.WriteRig(mono                                ? PixelFormat::kMono8
                    : std::string(format) == "BayerRG8" ? PixelFormat::kBayerRg8
                                                        : PixelFormat::kBgr8,
                    rig);
  std::vector<std::unique_ptr<FakeCamera>> fakes;
  for (int c = 0; c < cameras; ++c) {
    fakes.push_back(std::make_unique<FakeCamera>());
    fakes.back()->Start(CameraArgs(c, format, fps, width, height, 20));
    if (HasFatalFailure()) return;
  }
  Result<std::unique_ptr<FrameSource>> opened = CreateAravisSource(Options(rig, cameras));
  ASSERT_TRUE(opened.ok()) << opened.status().ToString();
  FrameSource& source = **opened;
  SourceFrameSet set;
  // Settle 2 s, then measure.
  for (int64_t t0 = NowMonotonicNs(); NowMonotonicNs() - t0 < 2 * kNanosPerSecond;)
    source.Read(500 * kMs, &set);
  const std::vector<CameraHealth> before = source.Health();
  std::vector<double> fake_cpu0;
  for (auto& fake : fakes) fake_cpu0.push_back(CpuSeconds(fake->pid()));
  const double self_cpu0 = CpuSeconds(::getpid());
  const int64_t t0 = NowMonotonicNs();
  int sets = 0, images = 0;
  while (NowMonotonicNs() - t0 < SecondsToNanos(seconds)) {
    if (source.Read(500 * kMs, &set) != FrameSource::Next::kFrameSet) continue;
    ++sets;
    for (const int64_t ts : set.timestamps_ns) images += ts >= 0;
  }
  const double elapsed = NanosToSeconds(NowMonotonicNs() - t0);
  const double self_cpu = CpuSeconds(::getpid()) - self_cpu0;
  const std::vector<CameraHealth> after = source.Health();
  std::printf("%dx%d %s, %d camera(s) at %.0f Hz over loopback, %.1f s:\n", width, height, format,
              cameras, fps, elapsed);
  std::printf("  %.1f frame sets/s, %.1f images/s; receiving process %.0f %% of one core\n",
              sets / elapsed, images / elapsed, 100.0 * self_cpu / elapsed);
  for (int c = 0; c < cameras; ++c) {
    std::printf("  cam%d: %.1f fps, %llu received, %llu dropped; fake camera process %.0f %%\n", c,
                after[c].fps, static_cast<unsigned long long>(after[c].frames - before[c].frames),
                static_cast<unsigned long long>(after[c].frames_dropped - before[c].frames_dropped),
                100.0 * (CpuSeconds(fakes[c]->pid()) - fake_cpu0[c]) / elapsed);
  }
  EXPECT_GT(images, 0);
}

}  // namespace
}  // namespace ttv
