// The live server's speed end to end.
//   BM_StreamLatency/W: `ttvision serve` in-process (simulated corners4 rig, rally, 150 fps,
//     W x W*4/5 images, AppConfig defaults otherwise) and one WebSocket client on loopback
//     (?topics=ball,racket,status, TCP_NODELAY). For every ball and racket message: receipt on
//     CLOCK_REALTIME minus the payload's timestamp_ns (the newest end of exposure that
//     contributed), after a 1 s warm-up. Counters: the client's latency_p50/p99/max_ms (ball and
//     racket together, then apart) and message counts, and from the last /status message the
//     pipeline's fps, frame_sets_dropped, its own publish latency and processing p50/p99.
//   BM_ReplayThroughput/S: frame sets replayed from memory through LivePipeline (no pacing,
//     nothing dropped): a 2-camera (parallel2, both cameras ball and racket) 1280x1024 rally,
//     pre-rendered once, looped with shifted timestamps. Every Envelope is serialised once as
//     the hub does; previews are not wanted. S = 2: ball + racket + stroke stages (the default),
//     1: without strokes, 0: ball only. Counter frame_sets_per_s from LivePipeline::Start until
//     the source ended and every set was processed.
// OpenCV's thread count is left at its default, as in `ttvision serve`.
// Run: build-bench/server/app/serve_benchmark [--benchmark_filter=Stream|Replay]
//   TTV_SERVE_BENCH_SECONDS (default 10) sets BM_StreamLatency's measured time,
//   TTV_REPLAY_BENCH_SETS (default 3000) the frame sets replayed per BM_ReplayThroughput run,
//   TTV_REPLAY_BENCH_RENDERED (default 300) the distinct frame sets rendered for it (~7.9 MB each).
#include <benchmark/benchmark.h>

#include <time.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>

#include "app/app_config.h"
#include "app/server_app.h"
#include "capture/frame_source.h"
#include "core/file_util.h"
#include "core/logging.h"
#include "core/time.h"
#include "pipeline/live_pipeline.h"
#include "sim/simulator.h"
#include "ttvision/v1/envelope.pb.h"

namespace ttv {
namespace {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
using tcp = asio::ip::tcp;

int64_t RealtimeNs() {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

double EnvNumber(const char* name, double fallback) {
  const char* text = std::getenv(name);
  if (text == nullptr || *text == '\0') return fallback;
  char* end = nullptr;
  const double value = std::strtod(text, &end);
  return (*end == '\0' && value > 0.0) ? value : fallback;
}

// Value at quantile q of `values` (sorted in place), nearest rank below.
double Quantile(std::vector<double>* values, double q) {
  if (values->empty()) return 0.0;
  const size_t k =
      std::min(values->size() - 1, static_cast<size_t>(q * static_cast<double>(values->size())));
  std::nth_element(values->begin(), values->begin() + static_cast<std::ptrdiff_t>(k),
                   values->end());
  return (*values)[k];
}

// --- Load: readers, a stalled client, a REST storm --------------------------------------------

// `count` WebSocket clients reading the full default stream on their own thread, plus one that
// completes its handshake and never reads.
class Readers {
 public:
  Readers(uint16_t port, const std::string& token, int count) {
    for (int i = 0; i < count; ++i) {
      auto ws = std::make_shared<websocket::stream<tcp::socket>>(ioc_);
      ws->next_layer().connect(tcp::endpoint(asio::ip::make_address("127.0.0.1"), port));
      ws->set_option(websocket::stream_base::decorator([token](websocket::request_type& request) {
        request.set(http::field::authorization, "Bearer " + token);
      }));
      ws->handshake("127.0.0.1:" + std::to_string(port), "/ws");
      clients_.push_back(ws);
      Read(ws, std::make_shared<beast::flat_buffer>());
    }
    stalled_ = std::make_unique<websocket::stream<tcp::socket>>(stalled_ioc_);
    stalled_->next_layer().connect(tcp::endpoint(asio::ip::make_address("127.0.0.1"), port));
    stalled_->set_option(websocket::stream_base::decorator([token](websocket::request_type& request) {
      request.set(http::field::authorization, "Bearer " + token);
    }));
    stalled_->handshake("127.0.0.1:" + std::to_string(port), "/ws");
    thread_ = std::thread([this] { ioc_.run(); });
  }
  ~Readers() {
    ioc_.stop();
    if (thread_.joinable()) thread_.join();
  }
  uint64_t messages() const { return messages_.load(); }

 private:
  void Read(std::shared_ptr<websocket::stream<tcp::socket>> ws, std::shared_ptr<beast::flat_buffer> buffer) {
    ws->async_read(*buffer, [this, ws, buffer](beast::error_code ec, size_t) {
      if (ec) return;
      ++messages_;
      buffer->consume(buffer->size());
      Read(ws, buffer);
    });
  }

  asio::io_context ioc_, stalled_ioc_;
  std::vector<std::shared_ptr<websocket::stream<tcp::socket>>> clients_;
  std::unique_ptr<websocket::stream<tcp::socket>> stalled_;
  std::atomic<uint64_t> messages_{0};
  std::thread thread_;
};

// The liveness test's storm: calibration start, capture and cancel, recordings started and
// stopped, PATCHes of a threshold and the hitting plane, the read endpoints, in a loop.
class Storm {
 public:
  Storm(uint16_t port, std::string token) : port_(port), token_(std::move(token)) {
    thread_ = std::thread([this] { Loop(); });
  }
  ~Storm() {
    stop_ = true;
    if (thread_.joinable()) thread_.join();
  }
  uint64_t calls() const { return calls_.load(); }
  double max_ms() const { return max_ms_.load(); }

 private:
  std::string Call(http::verb verb, const std::string& target, const std::string& body = "") {
    asio::io_context ioc;
    tcp::socket socket(ioc);
    socket.connect(tcp::endpoint(asio::ip::make_address("127.0.0.1"), port_));
    http::request<http::string_body> request(verb, target, 11);
    request.set(http::field::host, "127.0.0.1");
    request.set(http::field::authorization, "Bearer " + token_);
    request.set(http::field::content_type, "application/json");
    request.body() = body;
    request.prepare_payload();
    const auto start = std::chrono::steady_clock::now();
    http::write(socket, request);
    beast::flat_buffer buffer;
    http::response<http::string_body> response;
    http::read(socket, buffer, response);
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
    ++calls_;
    if (ms > max_ms_.load()) max_ms_.store(ms);
    return response.body();
  }
  static std::string IdOf(const std::string& body) {
    const size_t at = body.find("\"id\"");
    if (at == std::string::npos) return "";
    const size_t open = body.find('"', body.find(':', at) + 1);
    const size_t close = body.find('"', open + 1);
    return open == std::string::npos || close == std::string::npos ? "" : body.substr(open + 1, close - open - 1);
  }
  void Loop() {
    int k = 0;
    while (!stop_) {
      try {
        const std::string cal = IdOf(Call(http::verb::post, "/api/calibration", R"({"mode": "intrinsics"})"));
        if (!cal.empty()) {
          Call(http::verb::post, "/api/calibration/" + cal + "/capture");
          Call(http::verb::delete_, "/api/calibration/" + cal);
        }
        Call(http::verb::post, "/api/calibration/rollback");
        const std::string rec = IdOf(Call(http::verb::post, "/api/recordings", R"({"images": "none"})"));
        if (!rec.empty()) Call(http::verb::post, "/api/recordings/" + rec + "/stop");
        Call(http::verb::patch, "/api/config",
             k % 2 ? R"({"ball": {"detector": {"min_score": 0.12}}})" : R"({"ball": {"detector": {"min_score": 0.1}}})");
        Call(http::verb::patch, "/api/config",
             StrCat(R"({"ball": {"tracker": {"forecast": {"hitting_plane_x": )", k % 2 ? "1.4" : "1.5", "}}}}"));
        for (const char* path : {"/api/status", "/api/rig", "/api/config", "/api/calibration", "/api/recordings",
                                 "/healthz", "/api/openapi.json"}) {
          Call(http::verb::get, path);
        }
      } catch (const std::exception&) {
      }
      ++k;
      // The rally plays between two rounds, so that balls are in play.
      for (int i = 0; i < 20 && !stop_; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
  }

  uint16_t port_;
  std::string token_;
  std::atomic<bool> stop_{false};
  std::atomic<uint64_t> calls_{0};
  std::atomic<double> max_ms_{0.0};
  std::thread thread_;
};

// --- BM_StreamLatency ------------------------------------------------------------------------

void BM_StreamLatency(benchmark::State& state) {
  std::signal(SIGPIPE, SIG_IGN);
  const int width = static_cast<int>(state.range(0));
  // 0: the client alone; 1: with 50 readers of the full stream and one stalled client; 2: and a
  // REST storm.
  const int load = static_cast<int>(state.range(1));
  const double warmup_s = 1.0;
  const double measure_s = EnvNumber("TTV_SERVE_BENCH_SECONDS", 10.0);

  char dir_template[] = "/tmp/ttv_serve_benchmark_XXXXXX";
  const char* dir = mkdtemp(dir_template);
  if (dir == nullptr) return state.SkipWithError("mkdtemp failed");

  AppConfig config;
  config.log_level = LogLevel::kWarning;
  config.server.port = 0;
  config.server.token = "serve-benchmark-token";
  config.server.recordings_dir = dir;
  config.source.image_width = width;
  config.source.image_height = width * 4 / 5;
  const LogLevel old_level = GetLogLevel();
  SetLogLevel(config.log_level);

  Result<std::unique_ptr<ServerApp>> app = ServerApp::Start(config);
  if (!app.ok()) {
    SetLogLevel(old_level);
    return state.SkipWithError(app.status().ToString().c_str());
  }

  std::unique_ptr<Readers> readers;
  std::unique_ptr<Storm> storm;
  try {
    if (load >= 1) readers = std::make_unique<Readers>((*app)->port(), (*app)->token(), 50);
    if (load >= 2) storm = std::make_unique<Storm>((*app)->port(), (*app)->token());
  } catch (const std::exception& e) {
    (*app)->Stop();
    SetLogLevel(old_level);
    return state.SkipWithError((std::string("load clients: ") + e.what()).c_str());
  }

  std::vector<double> latencies_ms, ball_ms, racket_ms;
  uint64_t messages = 0, ball_msgs = 0, ball_other_msgs = 0, racket_msgs = 0, status_msgs = 0, wire_bytes = 0;
  bool got_server_info = false;
  ttvision::v1::PipelineStatus last_status;
  std::string error;
  double measured_s = 0.0;

  for (auto _ : state) {
    try {
      asio::io_context ioc;
      tcp::socket socket(ioc);
      socket.connect(tcp::endpoint(asio::ip::make_address("127.0.0.1"), (*app)->port()));
      socket.set_option(tcp::no_delay(true));
      websocket::stream<tcp::socket> ws(std::move(socket));
      const std::string token = (*app)->token();
      ws.set_option(websocket::stream_base::decorator([token](websocket::request_type& request) {
        request.set(http::field::authorization, "Bearer " + token);
      }));
      ws.handshake("127.0.0.1:" + std::to_string((*app)->port()), "/ws?topics=ball,prediction,racket,status");
      ws.binary(true);

      beast::flat_buffer buffer;
      ttvision::v1::Envelope envelope;
      const int64_t start_ns = RealtimeNs();
      const int64_t measure_from_ns = start_ns + SecondsToNanos(warmup_s);
      const int64_t measure_to_ns = measure_from_ns + SecondsToNanos(measure_s);
      while (true) {
        ws.read(buffer);
        const int64_t now_ns = RealtimeNs();
        const auto data = buffer.data();
        if (!envelope.ParseFromArray(data.data(), static_cast<int>(data.size()))) {
          error = "a WebSocket message is not an Envelope";
          break;
        }
        const size_t size = data.size();
        buffer.consume(buffer.size());
        if (!got_server_info) {
          if (envelope.payload_case() != ttvision::v1::Envelope::kServerInfo) {
            error = "the first message is not server_info";
            break;
          }
          got_server_info = true;
          continue;
        }
        if (now_ns >= measure_to_ns) break;
        if (now_ns < measure_from_ns) continue;
        ++messages;
        wire_bytes += size;
        int64_t stamp_ns = -1;
        switch (envelope.payload_case()) {
          case ttvision::v1::Envelope::kBall:
            ++ball_msgs;
            stamp_ns = static_cast<int64_t>(envelope.ball().timestamp_ns());
            // A track's end repeats its last state, and a coasting state is stamped with the
            // newest measurement: neither is a fresh measurement's latency.
            if (envelope.ball().track_ended() || !envelope.ball().measured()) {
              ++ball_other_msgs;
              stamp_ns = -1;
            } else {
              ball_ms.push_back(1e-6 * static_cast<double>(now_ns - stamp_ns));
            }
            break;
          case ttvision::v1::Envelope::kRacket:
            ++racket_msgs;
            stamp_ns = static_cast<int64_t>(envelope.racket().timestamp_ns());
            racket_ms.push_back(1e-6 * static_cast<double>(now_ns - stamp_ns));
            break;
          case ttvision::v1::Envelope::kStatus:
            ++status_msgs;
            last_status = envelope.status();
            break;
          default:
            break;
        }
        if (stamp_ns > 0) latencies_ms.push_back(1e-6 * static_cast<double>(now_ns - stamp_ns));
      }
      measured_s = NanosToSeconds(RealtimeNs() - measure_from_ns);
      beast::error_code ec;
      ws.close(websocket::close_code::normal, ec);
    } catch (const std::exception& e) {
      error = std::string("WebSocket client: ") + e.what();
    }
    state.SetIterationTime(measured_s);
    if (!error.empty()) state.SkipWithError(error.c_str());
  }
  const uint64_t reader_messages = readers ? readers->messages() : 0;
  const uint64_t storm_calls = storm ? storm->calls() : 0;
  const double storm_max_ms = storm ? storm->max_ms() : 0.0;
  storm.reset();
  readers.reset();
  (*app)->Stop();
  app->reset();
  SetLogLevel(old_level);
  std::error_code ec;
  std::filesystem::remove_all(dir, ec);
  if (!error.empty()) return;
  state.counters["reader_msgs"] = static_cast<double>(reader_messages);
  state.counters["rest_calls"] = static_cast<double>(storm_calls);
  state.counters["rest_max_ms"] = storm_max_ms;

  const double max_ms =
      latencies_ms.empty() ? 0.0 : *std::max_element(latencies_ms.begin(), latencies_ms.end());
  state.counters["latency_p50_ms"] = Quantile(&latencies_ms, 0.50);
  state.counters["latency_p99_ms"] = Quantile(&latencies_ms, 0.99);
  state.counters["latency_max_ms"] = max_ms;
  // Apart: a ball state is stamped with the ball cameras' newest exposure, which may end up to
  // the rig's clock offsets (3 ms in rally) before the last camera's completes the frame set.
  state.counters["ball_latency_p50_ms"] = Quantile(&ball_ms, 0.50);
  state.counters["ball_latency_p99_ms"] = Quantile(&ball_ms, 0.99);
  state.counters["racket_latency_p50_ms"] = Quantile(&racket_ms, 0.50);
  state.counters["racket_latency_p99_ms"] = Quantile(&racket_ms, 0.99);
  state.counters["messages"] = static_cast<double>(messages);
  state.counters["ball_msgs"] = static_cast<double>(ball_msgs);
  state.counters["ball_ended_or_coasting_msgs"] = static_cast<double>(ball_other_msgs);
  state.counters["racket_msgs"] = static_cast<double>(racket_msgs);
  state.counters["status_msgs"] = static_cast<double>(status_msgs);
  state.counters["wire_kB_per_s"] =
      measured_s > 0 ? 1e-3 * static_cast<double>(wire_bytes) / measured_s : 0.0;
  // The server's view (last /status message).
  state.counters["fps"] = last_status.fps();
  state.counters["frame_sets_processed"] = static_cast<double>(last_status.frame_sets_processed());
  state.counters["frame_sets_dropped"] = static_cast<double>(last_status.frame_sets_dropped());
  state.counters["messages_dropped"] = static_cast<double>(last_status.messages_dropped());
  state.counters["server_latency_p50_ms"] = 1e3 * last_status.latency_p50_s();
  state.counters["server_latency_p99_ms"] = 1e3 * last_status.latency_p99_s();
  state.counters["capture_latency_p50_ms"] = 1e3 * last_status.capture_latency_p50_s();
  state.counters["capture_latency_p99_ms"] = 1e3 * last_status.capture_latency_p99_s();
  state.counters["processing_p50_ms"] = 1e3 * last_status.processing_p50_s();
  state.counters["processing_p99_ms"] = 1e3 * last_status.processing_p99_s();
  state.SetLabel(std::to_string(width) + "x" + std::to_string(width * 4 / 5) + " corners4 rally 150fps" +
                 (load == 0 ? "" : load == 1 ? ", 50 readers + 1 stalled" : ", 50 readers + 1 stalled + REST storm"));
}
BENCHMARK(BM_StreamLatency)
    ->Args({320, 0})
    ->Args({480, 0})
    ->Args({480, 1})
    ->Args({480, 2})
    ->Iterations(1)
    ->UseManualTime()
    ->Unit(benchmark::kSecond);

// --- BM_ReplayThroughput ---------------------------------------------------------------------

constexpr int kReplayWidth = 1280;
constexpr int kReplayHeight = 1024;
constexpr double kRenderedSets = 300;

struct ReplayData {
  Rig rig;
  std::vector<sim::FrameSet> sets;
  int64_t loop_span_ns = 0;  // added to the timestamps on each pass
  double render_s = 0.0;
};

const ReplayData& Replay() {
  static const ReplayData* data = [] {
    auto* d = new ReplayData;
    const auto start = std::chrono::steady_clock::now();
    sim::SimulatorOptions options =
        sim::LoadScenario("rally", ResolveConfigPath("config/scenarios")).value();
    options.rig.name = "parallel2";
    options.rig.image_width = kReplayWidth;
    options.rig.image_height = kReplayHeight;
    std::unique_ptr<sim::Simulator> simulator = sim::Simulator::Create(options).value();
    // From 0.4 s before the first stroke's swing starts (the ball incoming), so that the
    // window holds a whole stroke and the return; else from the first ball in play.
    const auto& strokes = simulator->scene().strokes();
    uint64_t first = 0;
    for (uint64_t k = 0; k < simulator->num_frames(); ++k) {
      const std::optional<double> t = simulator->ExposureEnd(0, k);
      if (!t) continue;
      if (strokes.empty() ? simulator->scene().At(*t).ball.has_value()
                          : *t >= strokes.front().start_time_s() - 0.4) {
        first = k;
        break;
      }
    }
    const uint64_t count = std::min<uint64_t>(
        static_cast<uint64_t>(EnvNumber("TTV_REPLAY_BENCH_RENDERED", kRenderedSets)),
        simulator->num_frames() - first);
    for (uint64_t k = first; k < first + count; ++k) d->sets.push_back(simulator->Render(k));
    d->rig = simulator->rig();
    d->loop_span_ns = static_cast<int64_t>(count) * SecondsToNanos(1.0 / d->rig.frame_rate);
    d->render_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return d;
  }();
  return *data;
}

// The rendered sets in order, again and again (timestamps shifted by a pass's length), as fast
// as they are taken; kEnd after `total` sets.
class MemorySource final : public FrameSource {
 public:
  MemorySource(const ReplayData* data, uint64_t total) : data_(data), total_(total) {}

  SourceType type() const override { return SourceType::kDataset; }
  Rig rig() const override { return data_->rig; }
  bool live() const override { return false; }
  std::vector<CameraHealth> Health() const override { return {}; }

  Next Read(int64_t /*timeout_ns*/, SourceFrameSet* out) override {
    if (stopped_.load() || next_ >= total_) {
      ended_.store(true);
      return Next::kEnd;
    }
    const size_t n = data_->sets.size();
    const sim::FrameSet& set = data_->sets[next_ % n];
    const int64_t shift = static_cast<int64_t>(next_ / n) * data_->loop_span_ns;
    out->frame = next_;
    out->images = set.images;  // shared pixels: the pipeline only reads them
    out->timestamps_ns = set.timestamps_ns;
    for (int64_t& t : out->timestamps_ns) {
      if (t >= 0) t += shift;
    }
    out->received_ns = RealtimeNs();
    ++next_;
    return Next::kFrameSet;
  }

  void Stop() override { stopped_.store(true); }
  bool ended() const { return ended_.load(); }

 private:
  const ReplayData* data_;
  uint64_t total_;
  uint64_t next_ = 0;
  std::atomic<bool> stopped_{false};
  std::atomic<bool> ended_{false};
};

// Counts what the pipeline publishes and serialises each Envelope once, as the hub does for its
// clients. No previews (a robot controller's subscription).
class CountingPublisher final : public Publisher {
 public:
  void Publish(std::shared_ptr<const ttvision::v1::Envelope> envelope) override {
    std::string body;
    envelope->SerializeToString(&body);
    bytes += body.size();
    ++messages;
    switch (envelope->payload_case()) {
      case ttvision::v1::Envelope::kBall:
        ++ball;
        break;
      case ttvision::v1::Envelope::kPrediction:
        ++prediction;
        break;
      case ttvision::v1::Envelope::kRacket:
        ++racket;
        break;
      case ttvision::v1::Envelope::kStroke:
        ++stroke;
        break;
      default:
        break;
    }
  }
  bool Wants(std::string_view topic) const override { return topic != "preview"; }

  std::atomic<uint64_t> messages{0}, bytes{0}, ball{0}, prediction{0}, racket{0}, stroke{0};
};

void BM_ReplayThroughput(benchmark::State& state) {
  const int stages = static_cast<int>(state.range(0));  // 0 ball, 1 + racket, 2 + stroke
  const ReplayData& data = Replay();
  const uint64_t total = static_cast<uint64_t>(EnvNumber("TTV_REPLAY_BENCH_SETS", 3000));
  PipelineOptions options;
  options.threads = 2;
  options.racket.enabled = stages >= 1;
  options.stroke.enabled = stages >= 2;
  const LogLevel old_level = GetLogLevel();
  SetLogLevel(LogLevel::kWarning);

  CountingPublisher publisher;
  LiveStats stats;
  double elapsed_s = 0.0, startup_s = 0.0;
  std::string error;
  for (auto _ : state) {
    auto owned = std::make_unique<MemorySource>(&data, total);
    MemorySource* source = owned.get();
    const auto start = std::chrono::steady_clock::now();
    Result<std::unique_ptr<LivePipeline>> live =
        LivePipeline::Start(LivePipelineOptions{}, options, std::move(owned), &publisher);
    if (!live.ok()) {
      error = live.status().ToString();
      state.SkipWithError(error.c_str());
      break;
    }
    // Polled sparingly: stats() sorts its sample rings.
    while ((*live)->stats().frame_sets_processed == 0)
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    startup_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    while (!source->ended()) std::this_thread::sleep_for(std::chrono::milliseconds(5));
    while (true) {
      stats = (*live)->stats();
      if (stats.source_ended &&
          stats.frame_sets_processed + stats.frame_sets_failed >= stats.frame_sets_read)
        break;
      std::this_thread::sleep_for(std::chrono::microseconds(500));
    }
    elapsed_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    state.SetIterationTime(elapsed_s);
    (*live)->Stop();
  }
  SetLogLevel(old_level);
  if (!error.empty()) return;

  const double sets = static_cast<double>(stats.frame_sets_processed);
  state.counters["frame_sets_per_s"] = elapsed_s > 0 ? sets / elapsed_s : 0.0;
  state.counters["frame_sets"] = sets;
  state.counters["frame_sets_failed"] = static_cast<double>(stats.frame_sets_failed);
  // Without the start (pipelines built, stroke model read) up to the first set's end.
  state.counters["steady_frame_sets_per_s"] =
      elapsed_s > startup_s && sets > 1 ? (sets - 1) / (elapsed_s - startup_s) : 0.0;
  state.counters["startup_ms"] = 1e3 * startup_s;
  state.counters["processing_p50_ms"] = 1e3 * stats.processing.p50_s;
  state.counters["processing_p99_ms"] = 1e3 * stats.processing.p99_s;
  state.counters["messages_per_set"] =
      sets > 0 ? static_cast<double>(publisher.messages.load()) / sets : 0.0;
  state.counters["bytes_per_set"] =
      sets > 0 ? static_cast<double>(publisher.bytes.load()) / sets : 0.0;
  state.counters["ball_msgs"] = static_cast<double>(publisher.ball.load());
  state.counters["prediction_msgs"] = static_cast<double>(publisher.prediction.load());
  state.counters["racket_msgs"] = static_cast<double>(publisher.racket.load());
  state.counters["stroke_msgs"] = static_cast<double>(publisher.stroke.load());
  state.counters["render_s"] = data.render_s;  // pre-rendering, once, not timed
  static const char* const kLabels[] = {"ball", "ball+racket", "ball+racket+stroke"};
  state.SetLabel(std::string(kLabels[std::clamp(stages, 0, 2)]) + " parallel2 " +
                 std::to_string(kReplayWidth) + "x" + std::to_string(kReplayHeight) + " x" +
                 std::to_string(data.sets.size()) + " sets");
}
BENCHMARK(BM_ReplayThroughput)
    ->Arg(2)
    ->Arg(1)
    ->Arg(0)
    ->Iterations(1)
    ->UseManualTime()
    ->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace ttv
