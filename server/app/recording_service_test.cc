#include "app/recording_service.h"

#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <future>
#include <thread>

#include <nlohmann/json.hpp>

#include "capture/frame_source.h"
#include "core/test_temp_dir.h"
#include "pipeline/live_pipeline.h"
#include "ttvision/v1/envelope.pb.h"

namespace ttv {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;

class NullPublisher final : public Publisher {
 public:
  void Publish(std::shared_ptr<const ttvision::v1::Envelope>) override {}
  bool Wants(std::string_view) const override { return false; }
};

// The simulated rig, small, ball only: a real live pipeline to record from.
std::unique_ptr<LivePipeline> SmallLive(NullPublisher* publisher) {
  SourceOptions source;
  source.image_width = 160;
  source.image_height = 128;
  PipelineOptions pipeline;
  pipeline.racket.enabled = false;
  pipeline.stroke.enabled = false;
  Result<std::unique_ptr<FrameSource>> created = FrameSource::Create(source);
  EXPECT_TRUE(created.ok()) << created.status().ToString();
  Result<std::unique_ptr<LivePipeline>> live =
      LivePipeline::Start(LivePipelineOptions(), pipeline, std::move(created).value(), publisher);
  EXPECT_TRUE(live.ok()) << live.status().ToString();
  return std::move(live).value();
}

net::HttpResponse Call(const net::Router& router, const std::string& method, const std::string& path,
                       const std::string& body = "") {
  net::HttpRequest r;
  r.method = method;
  r.path = path;
  r.body = body;
  return router.DispatchAndWait(r);
}

json Recording(const json& list, const std::string& id) {
  for (const json& r : list["recordings"]) {
    if (r["id"] == id) return r;
  }
  return json();
}

TEST(RecordingService, StartStopAndListAgainAfterARestart) {
  const std::string dir = (testing::ProcessTempDir("rec-service") / "a").string();
  NullPublisher publisher;
  std::unique_ptr<LivePipeline> live = SmallLive(&publisher);
  std::string id;
  {
    RecordingService service({dir, 5.0}, live.get(), [](auto) {});
    net::Router router;
    service.AddRoutes(&router);
    const net::HttpResponse started = Call(router, "POST", "/api/recordings", R"({"images": "preview"})");
    ASSERT_EQ(started.status, 201) << started.body;
    id = json::parse(started.body)["id"];
    EXPECT_EQ(Call(router, "POST", "/api/recordings", "{}").status, 409);  // one at a time
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    const net::HttpResponse stopped = Call(router, "POST", "/api/recordings/" + id + "/stop");
    ASSERT_EQ(stopped.status, 200) << stopped.body;
    EXPECT_EQ(json::parse(stopped.body)["state"], "RECORDING_STATE_STOPPED");
    EXPECT_EQ(Call(router, "POST", "/api/recordings/" + id + "/stop").status, 200);  // already stopped
    EXPECT_EQ(Call(router, "DELETE", "/api/recordings/nope").status, 404);
  }
  // A new service over the same folder (a restarted server) still knows what it holds.
  RecordingService again({dir, 5.0}, live.get(), [](auto) {});
  net::Router router;
  again.AddRoutes(&router);
  const net::HttpResponse listed = Call(router, "GET", "/api/recordings");
  ASSERT_EQ(listed.status, 200);
  const json r = Recording(json::parse(listed.body), id);
  ASSERT_FALSE(r.is_null()) << listed.body;
  EXPECT_EQ(r["state"], "RECORDING_STATE_STOPPED");
  EXPECT_EQ(r["imagesMode"], "preview");
  EXPECT_NE(r["startTimeNs"], "0");
  EXPECT_GT(std::stoll(r["messages"].get<std::string>()), 0);
  live->Stop();
}

TEST(RecordingService, AFileCutShortIsListedRecovered) {
  const std::string dir = (testing::ProcessTempDir("rec-service") / "b").string();
  NullPublisher publisher;
  std::unique_ptr<LivePipeline> live = SmallLive(&publisher);
  std::string id;
  {
    RecordingService service({dir, 5.0}, live.get(), [](auto) {});
    net::Router router;
    service.AddRoutes(&router);
    const net::HttpResponse started = Call(router, "POST", "/api/recordings", "{}");
    ASSERT_EQ(started.status, 201) << started.body;
    id = json::parse(started.body)["id"];
    std::this_thread::sleep_for(std::chrono::milliseconds(1500));  // a chunk every second
    ASSERT_EQ(Call(router, "POST", "/api/recordings/" + id + "/stop").status, 200);
  }
  // As a killed server leaves it: the end (summary, footer) missing.
  const fs::path path = fs::path(dir) / (id + ".mcap");
  fs::resize_file(path, fs::file_size(path) - 200);
  RecordingService again({dir, 5.0}, live.get(), [](auto) {});
  net::Router router;
  again.AddRoutes(&router);
  const json r = Recording(json::parse(Call(router, "GET", "/api/recordings").body), id);
  EXPECT_EQ(r["state"], "RECORDING_STATE_RECOVERED") << r.dump();
  live->Stop();
}

TEST(RecordingService, BadBodiesNameTheField) {
  const std::string dir = (testing::ProcessTempDir("rec-service") / "c").string();
  NullPublisher publisher;
  std::unique_ptr<LivePipeline> live = SmallLive(&publisher);
  RecordingService service({dir, 5.0}, live.get(), [](auto) {});
  net::Router router;
  service.AddRoutes(&router);
  const auto expect_400 = [&](const std::string& body, const std::string& named) {
    const net::HttpResponse r = Call(router, "POST", "/api/recordings", body);
    EXPECT_EQ(r.status, 400) << body << " -> " << r.body;
    EXPECT_NE(r.body.find(named), std::string::npos) << body << " -> " << r.body;
  };
  expect_400(R"({"image_rate_hz": 1e400})", "image_rate_hz");
  expect_400(R"({"image_rate_hz": -1})", "image_rate_hz");
  expect_400(R"({"image_rate_hz": "fast"})", "image_rate_hz");
  expect_400(R"({"images": 3})", "images");
  expect_400(R"({"images": "all"})", "images");
  expect_400(R"({"cameras": [1]})", "cameras");
  expect_400(R"({"cameras": ["nope"]})", "nope");
  expect_400(R"({"colour": true})", "colour");
  expect_400(R"([1, 2])", "object");
  expect_400(R"({"images": )", "JSON");
  live->Stop();
}

}  // namespace
}  // namespace ttv
