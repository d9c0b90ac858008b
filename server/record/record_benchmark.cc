// Recording throughput: lossless 1280x1024 bgr8 frames through McapWriter (one thread: CRC,
// zstd, write) and through the Recorder (pipeline thread queues, writer thread writes), and
// reading them back. Bytes per second count raw pixels. Two kinds of image: camera-like (smooth
// scene plus sensor noise, which zstd shrinks) and pure noise (incompressible, the worst case).
// Files go to $TMPDIR (page cache; a slow disk is slower).
#include <benchmark/benchmark.h>
#include <unistd.h>

#include <filesystem>
#include <opencv2/core.hpp>

#include "core/rig.h"
#include "record/crc32.h"
#include "record/mcap_reader.h"
#include "record/mcap_writer.h"
#include "record/recorder.h"

namespace ttv {
namespace {

constexpr int kWidth = 1280;
constexpr int kHeight = 1024;

cv::Mat Image(bool noise_only, int seed) {
  cv::Mat image(kHeight, kWidth, CV_8UC3);
  cv::RNG rng(seed);
  if (noise_only) {
    rng.fill(image, cv::RNG::UNIFORM, 0, 256);
    return image;
  }
  // A lit table-and-floor scene: smooth gradients and blobs, plus noise of sigma 2 grey levels.
  for (int y = 0; y < kHeight; ++y) {
    auto* row = image.ptr<cv::Vec3b>(y);
    for (int x = 0; x < kWidth; ++x) {
      const bool table = y > 400 && y < 900 && x > 100 && x < 1180;
      const int base = table ? 60 + (x + y) / 64 : 120 + y / 16;
      row[x] = cv::Vec3b(cv::saturate_cast<uchar>(base + 20), cv::saturate_cast<uchar>(base),
                         cv::saturate_cast<uchar>(table ? base / 2 : base + 10));
    }
  }
  cv::Mat noise(kHeight, kWidth, CV_16SC3);
  rng.fill(noise, cv::RNG::NORMAL, 0, 2);
  cv::Mat sum;
  image.convertTo(sum, CV_16SC3);
  sum += noise;
  sum.convertTo(image, CV_8UC3);
  return image;
}

std::string TempFile(const std::string& name) {
  return (std::filesystem::temp_directory_path() /
          ("ttv_record_bench_" + std::to_string(::getpid()) + "_" + name))
      .string();
}

// McapWriter alone: state.range(0) = zstd level (100: no compression), range(1) = noise only.
void BM_McapWriterLosslessFrames(benchmark::State& state) {
  const int level = static_cast<int>(state.range(0));
  const bool noise = state.range(1) != 0;
  const std::vector<cv::Mat> images = {Image(noise, 1), Image(noise, 2)};
  McapWriterOptions options;
  options.compression = level == 100 ? "" : "zstd";
  options.zstd_level = level == 100 ? 1 : level;
  const std::string path = TempFile("writer.mcap");
  uint64_t frames = 0, file_bytes = 0;
  for (auto _ : state) {
    auto writer = McapWriter::Create(path, options);
    const uint16_t channel = (*writer)->AddChannel("/cam0/image", 0, "x-raw");
    for (int i = 0; i < 20; ++i) {
      const cv::Mat& image = images[i % 2];
      const std::string_view data(reinterpret_cast<const char*>(image.data),
                                  image.total() * image.elemSize());
      if (!(*writer)->Write(channel, i, i, i, data).ok()) state.SkipWithError("write failed");
    }
    if (!(*writer)->Close().ok()) state.SkipWithError("close failed");
    file_bytes = (*writer)->bytes_written();
    frames += 20;
  }
  state.SetBytesProcessed(static_cast<int64_t>(frames * kWidth * kHeight * 3));
  state.counters["ratio"] = double(20 * kWidth * kHeight * 3) / double(file_bytes);
  std::filesystem::remove(path);
}
BENCHMARK(BM_McapWriterLosslessFrames)
    ->ArgsProduct({{100, -3, 1, 3}, {0, 1}})
    ->ArgNames({"zstd_level", "noise"})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

// The Recorder in lossless mode, all frames kept (queue unbounded): the rate at which its writer
// thread empties the queue, Stop included.
void BM_RecorderLossless(benchmark::State& state) {
  const bool noise = state.range(0) != 0;
  const std::vector<cv::Mat> images = {Image(noise, 1), Image(noise, 2)};
  Rig rig;
  RigCamera camera;
  camera.model.name = "cam0";
  camera.model.image_width = kWidth;
  camera.model.image_height = kHeight;
  camera.model.fx = camera.model.fy = 1000;
  rig.cameras.push_back(camera);
  RecordingRequest request;
  request.images = RecordImages::kLossless;
  const std::string dir = TempFile("recorder");
  uint64_t frames = 0, run = 0;
  for (auto _ : state) {
    auto recorder =
        Recorder::Start(dir, "run" + std::to_string(run++), request, rig, {}, size_t{1} << 34);
    for (int i = 0; i < 20; ++i) {
      (*recorder)->WriteFrameSet(i, {images[i % 2]}, {i * 6'666'667}, i * 6'666'667);
    }
    if (!(*recorder)->Stop().ok()) state.SkipWithError("recording failed");
    if ((*recorder)->stats().images != 20) state.SkipWithError("images dropped");
    std::filesystem::remove((*recorder)->path());
    frames += 20;
  }
  state.SetBytesProcessed(static_cast<int64_t>(frames * kWidth * kHeight * 3));
  std::filesystem::remove_all(dir);
}
BENCHMARK(BM_RecorderLossless)
    ->Arg(0)
    ->Arg(1)
    ->ArgName("noise")
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

// Reading a lossless recording back: decompress, CRC, hand out (file in the page cache).
void BM_ReaderLosslessFrames(benchmark::State& state) {
  const cv::Mat image = Image(false, 1);
  const std::string path = TempFile("reader.mcap");
  {
    auto writer = McapWriter::Create(path, {});
    const uint16_t channel = (*writer)->AddChannel("/cam0/image", 0, "x-raw");
    for (int i = 0; i < 20; ++i) {
      (void)(*writer)->Write(channel, i, i, i,
                             std::string_view(reinterpret_cast<const char*>(image.data),
                                              image.total() * image.elemSize()));
    }
    (void)(*writer)->Close();
  }
  uint64_t frames = 0;
  for (auto _ : state) {
    auto reader = McapReader::Open(path);
    uint64_t bytes = 0;
    (void)(*reader)->ForEachMessage([&](const McapMessageView& m) {
      bytes += m.data.size();
      return true;
    });
    benchmark::DoNotOptimize(bytes);
    frames += 20;
  }
  state.SetBytesProcessed(static_cast<int64_t>(frames * kWidth * kHeight * 3));
  std::filesystem::remove(path);
}
BENCHMARK(BM_ReaderLosslessFrames)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_Crc32(benchmark::State& state) {
  const cv::Mat image = Image(true, 3);
  const std::string_view data(reinterpret_cast<const char*>(image.data),
                              image.total() * image.elemSize());
  for (auto _ : state) benchmark::DoNotOptimize(Crc32(data));
  state.SetBytesProcessed(static_cast<int64_t>(state.iterations() * data.size()));
}
BENCHMARK(BM_Crc32)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace ttv
