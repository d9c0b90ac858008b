// The Aravis tests' harness: fake_gige_camera processes serving the simulator's images over
// loopback GigE Vision, and what each camera is expected to deliver.
#pragma once

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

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

namespace ttv::aravis_testing {

namespace fs = std::filesystem;

inline constexpr int64_t kMs = 1'000'000;
inline constexpr char kScenario[] = "ball_parallel2";  // two cameras, cam0 and cam1
inline constexpr int kWidth = 320, kHeight = 256;
inline constexpr int kFrames = 90;  // the fake cameras loop this many frames

// A loopback address of this test process's own (any 127.x reaches lo), so that tests running
// side by side, here or in another checkout, do not compete for UDP port 3956.
inline std::string Address(int camera) {
  const int pid = static_cast<int>(::getpid());
  return StrCat("127.", 100 + pid % 100, ".", (pid / 100) % 250, ".", 1 + camera);
}
inline std::string Serial(int camera) { return StrCat("T", ::getpid() % 100000, "C", camera); }

// A fake_gige_camera process.
class FakeCamera {
 public:
  FakeCamera() = default;
  FakeCamera(const FakeCamera&) = delete;
  ~FakeCamera() { Kill(SIGKILL); }

  // Starts it and waits for its "ready" line (or fails the test).
  void Start(const std::vector<std::string>& args) {
    int out[2];
    ASSERT_EQ(::pipe2(out, O_CLOEXEC), 0);
    pid_ = ::fork();
    ASSERT_GE(pid_, 0);
    if (pid_ == 0) {
      ::dup2(out[1], STDOUT_FILENO);
      std::vector<char*> argv;
      std::string binary = TTV_FAKE_GIGE_CAMERA;
      argv.push_back(binary.data());
      std::vector<std::string> copy = args;
      for (std::string& a : copy) argv.push_back(a.data());
      argv.push_back(nullptr);
      ::execv(binary.c_str(), argv.data());
      ::_exit(127);
    }
    ::close(out[1]);
    std::string line;
    const int64_t deadline = NowMonotonicNs() + 30 * kNanosPerSecond;
    while (line.find('\n') == std::string::npos && NowMonotonicNs() < deadline) {
      pollfd p{out[0], POLLIN, 0};
      if (::poll(&p, 1, 100) <= 0) continue;
      char buffer[256];
      const ssize_t n = ::read(out[0], buffer, sizeof(buffer));
      if (n <= 0) break;
      line.append(buffer, static_cast<size_t>(n));
    }
    ::close(out[0]);
    ASSERT_EQ(line.rfind("ready", 0), 0u) << "fake_gige_camera did not start: " << line;
  }

  pid_t pid() const { return pid_; }
  void Signal(int signal) const { ::kill(pid_, signal); }

  void Kill(int signal) {
    if (pid_ <= 0) return;
    ::kill(pid_, signal);
    int status = 0;
    ::waitpid(pid_, &status, 0);
    pid_ = -1;
  }

 private:
  pid_t pid_ = -1;
};

inline std::vector<std::string> CameraArgs(int camera,
                                           const std::string& pixel_format,
                                           double fps,
                                           int width = kWidth,
                                           int height = kHeight,
                                           int frames = kFrames,
                                           const std::string& truth = "") {
  std::vector<std::string> args = {
      "--address", Address(camera), "--serial", Serial(camera), "--camera", StrCat("cam", camera),
      "--scenario", kScenario, "--size", StrCat(width, "x", height), "--fps", StrCat(fps),
      "--pixel-format", pixel_format, "--frames", StrCat(frames),
      // Camera clocks far from each other and from the host's, one of them drifting.
      "--clock-offset-s", StrCat(1000 + 500 * camera), "--drift-ppm", camera == 1 ? "40" : "0"};
  if (!truth.empty()) {
    args.push_back("--truth");
    args.push_back(truth);
  }
  return args;
}

// The ends of exposure a fake camera wrote with --truth, sorted.
inline std::vector<int64_t> ReadTruth(const std::string& path) {
  std::vector<int64_t> out;
  FILE* f = std::fopen(path.c_str(), "r");
  long long t = 0;
  while (f != nullptr && std::fscanf(f, "%lld", &t) == 1) out.push_back(t);
  if (f != nullptr) std::fclose(f);
  std::sort(out.begin(), out.end());
  return out;
}

// The stamp minus the nearest true end of exposure.
inline int64_t TruthError(const std::vector<int64_t>& truth, int64_t stamp) {
  const auto it = std::lower_bound(truth.begin(), truth.end(), stamp);
  int64_t best = std::numeric_limits<int64_t>::max();
  if (it != truth.end()) best = *it - stamp;
  if (it != truth.begin() && stamp - *std::prev(it) < std::abs(best)) best = *std::prev(it) - stamp;
  return -best;
}

// The simulator the fake cameras run, to render what each frame should show.
class Expected {
 public:
  Expected(double fps, bool bayer, int width = kWidth, int height = kHeight) {
    Result<sim::SimulatorOptions> options = sim::LoadScenario(kScenario);
    TTV_CHECK(options.ok()) << options.status().ToString();
    options->rig.image_width = width;
    options->rig.image_height = height;
    options->rig.frame_rate = fps;
    options->drop_probability = 0.0;
    options->render.bayer = bayer;
    Result<std::unique_ptr<sim::Simulator>> simulator = sim::Simulator::Create(*options);
    TTV_CHECK(simulator.ok()) << simulator.status().ToString();
    simulator_ = std::move(simulator).value();
    period_ns_ = SecondsToNanos(1.0 / fps);
  }

  // Writes the rig (cameras of `format`) to `path`.
  void WriteRig(PixelFormat format, const std::string& path) const {
    Rig rig = simulator_->rig();
    for (RigCamera& camera : rig.cameras) camera.pixel_format = format;
    ASSERT_TRUE(ttv::WriteRig(rig, path).ok());
  }

  // The simulator's image of `camera` for a frame whose exposure ended at `timestamp_ns`.
  const cv::Mat& At(size_t camera, int64_t timestamp_ns, int shift = 0) {
    const int64_t index = ((timestamp_ns + period_ns_ / 2) / period_ns_ + shift) % kFrames;
    auto it = cache_.find(index);
    if (it == cache_.end())
      it = cache_.emplace(index, simulator_->Render(static_cast<uint64_t>(index))).first;
    return it->second.images[camera];
  }
  int64_t period_ns() const { return period_ns_; }

 private:
  std::unique_ptr<sim::Simulator> simulator_;
  int64_t period_ns_ = 0;
  std::map<int64_t, sim::FrameSet> cache_;
};

// CPU time of a process (user + system), seconds.
inline double CpuSeconds(pid_t pid) {
  FILE* f = std::fopen(StrCat("/proc/", pid, "/stat").c_str(), "r");
  if (f == nullptr) return 0.0;
  char buffer[1024] = {};
  const size_t n = std::fread(buffer, 1, sizeof(buffer) - 1, f);
  std::fclose(f);
  std::string stat(buffer, n);
  // Fields after the command's closing parenthesis: state is field 3, utime 14, stime 15.
  std::istringstream rest(stat.substr(stat.rfind(')') + 2));
  std::string field;
  double utime = 0, stime = 0;
  for (int i = 3; i <= 15 && rest >> field; ++i) {
    if (i == 14) utime = std::stod(field);
    if (i == 15) stime = std::stod(field);
  }
  return (utime + stime) / static_cast<double>(::sysconf(_SC_CLK_TCK));
}

inline double Psnr(const cv::Mat& a, const cv::Mat& b) {
  if (a.size() != b.size() || a.type() != b.type()) return 0.0;
  const double mse = cv::norm(a, b, cv::NORM_L2SQR) / static_cast<double>(a.total() * a.channels());
  return mse == 0.0 ? 99.0 : 10.0 * std::log10(255.0 * 255.0 / mse);
}

// How well a received image matches the frame its timestamp names (or a neighbour).
struct Match {
  double psnr = 0.0;
  int shift = 0;
};
inline Match MatchFrame(
    Expected* expected, size_t camera, int64_t timestamp_ns, const cv::Mat& image, int code) {
  Match best;
  for (const int shift : {0, -1, 1}) {
    cv::Mat want = expected->At(camera, timestamp_ns, shift);
    if (code >= 0) cv::cvtColor(want, want, code);
    const double psnr = Psnr(image, want);
    if (psnr > best.psnr) best = {psnr, shift};
  }
  return best;
}

}  // namespace ttv::aravis_testing
