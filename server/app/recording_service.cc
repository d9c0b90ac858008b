#include "app/recording_service.h"

#include <algorithm>
#include <condition_variable>
#include <ctime>
#include <filesystem>
#include <map>
#include <mutex>
#include <thread>

#include <nlohmann/json.hpp>

#include "app/rest_body.h"
#include "app/rest_status.h"
#include "core/file_util.h"
#include "core/logging.h"
#include "core/time.h"
#include "core/worker_pool.h"
#include "net/auth.h"
#include "pipeline/live_pipeline.h"
#include "record/recorder.h"
#include "ttvision/v1/envelope.pb.h"
#include "ttvision/v1/rest.pb.h"

namespace ttv {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;
using net::HttpRequest;
using net::HttpResponse;

std::string NewRecordingId() {
  const std::time_t now = std::time(nullptr);
  std::tm utc{};
  gmtime_r(&now, &utc);
  char stamp[32];
  std::strftime(stamp, sizeof(stamp), "%Y%m%dT%H%M%SZ", &utc);
  return std::string(stamp) + "-" + net::RandomToken().substr(0, 6);
}

// The recorder behind the live pipeline's sink interface.
class RecorderSink final : public RecordingSink {
 public:
  RecorderSink(std::unique_ptr<Recorder> recorder, bool previews)
      : recorder_(std::move(recorder)), previews_(previews) {}
  void WriteFrameSet(uint64_t frame, const std::vector<cv::Mat>& images,
                     const std::vector<int64_t>& timestamps_ns, int64_t received_ns) override {
    recorder_->WriteFrameSet(frame, images, timestamps_ns, received_ns);
  }
  void Write(std::shared_ptr<const ttvision::v1::Envelope> envelope) override {
    recorder_->Write(std::move(envelope));
  }
  bool wants_previews() const override { return previews_; }
  Recorder& recorder() { return *recorder_; }

 private:
  std::unique_ptr<Recorder> recorder_;
  bool previews_;
};

json RecordingJson(const RecorderStats& stats) {
  ttvision::v1::RecordingStatus status;
  FillRecordingStatus(stats, &status);
  json out = json::parse(ProtoJson(status));
  out["path"] = stats.path;
  return out;
}

// The request body onto a RecordingRequest; errors name the field.
Status ReadStartBody(const HttpRequest& request, RecordingRequest* r) {
  ttvision::v1::RecordingStartRequest body;
  TTV_RETURN_IF_ERROR(ParseRequestBody(request, &body));
  if (body.has_images() && !ParseRecordImages(body.images(), &r->images)) {
    return Status::BadField("images", StrCat("expected \"none\", \"preview\" or \"lossless\", got \"", body.images(), "\""));
  }
  r->cameras.assign(body.cameras().begin(), body.cameras().end());
  if (body.has_image_rate_hz()) r->image_rate_hz = body.image_rate_hz();
  if (body.has_foxglove()) r->foxglove = body.foxglove();
  return r->Check();
}

}  // namespace

bool ValidRecordingId(const std::string& id) { return IsPlainName(id); }

struct RecordingService::Impl {
  RecordingServiceOptions options;
  LivePipeline* live = nullptr;
  PublishFn publish;

  mutable std::mutex mutex;
  std::condition_variable finished_changed;
  std::shared_ptr<RecorderSink> running;                 // at most one
  std::map<std::string, std::shared_ptr<RecorderSink>> stopping;  // being closed
  std::map<std::string, RecorderStats> finished;         // this run's, final
  std::map<std::string, std::pair<fs::file_time_type, RecorderStats>> on_disk;  // read from files
  int finishers = 0;  // files being closed on `finisher` (Stop waits for them)
  bool stopped = false;  // Stop() was called: no recording starts any more
  WorkerPool finisher{1, "rec-finish"};

  std::string PathOf(const std::string& id) const { return (fs::path(options.dir) / (id + ".mcap")).string(); }

  void PublishState(const RecorderStats& stats) {
    auto e = std::make_shared<ttvision::v1::Envelope>();
    FillRecordingStatus(stats, e->mutable_recording());
    e->set_publish_time_ns(static_cast<uint64_t>(NowRealtimeNs()));
    publish(e);
  }

  // Takes the running recording away from the pipeline and closes it on a finisher thread.
  // Needs `mutex` held.
  void BeginStopLocked(const std::string& why) {
    std::shared_ptr<RecorderSink> sink = std::move(running);
    running.reset();
    live->SetRecorder(nullptr);  // from the next frame set on, nothing more is written
    const std::string id = sink->recorder().id();
    stopping[id] = sink;
    ++finishers;
    finisher.Post([this, sink, id, why]() mutable {
      const Status status = sink->recorder().Stop();
      const RecorderStats stats = sink->recorder().stats();
      sink.reset();  // before the counter falls: nothing of the recorder outlives Stop()
      PublishState(stats);
      if (!status.ok()) TTV_LOG(ERROR) << "recording " << id << ": " << status.ToString();
      TTV_LOG(INFO) << "recording " << id << " " << why << ": " << stats.bytes << " bytes, " << stats.messages
                    << " messages";
      std::lock_guard<std::mutex> lock(mutex);
      finished[id] = stats;
      stopping.erase(id);
      --finishers;
      finished_changed.notify_all();
    });
  }

  HttpResponse Start(const HttpRequest& request) {
    RecordingRequest r;
    const Status read = ReadStartBody(request, &r);
    if (!read.ok()) return BodyError(read);
    const Rig rig = live->source().rig();
    for (const std::string& name : r.cameras) {
      if (rig.Find(name) == nullptr) return HttpResponse::Error(400, "invalid_argument", "cameras: no camera " + name);
    }
    std::lock_guard<std::mutex> lock(mutex);
    if (stopped) return HttpResponse::Error(503, "unavailable", "the server is shutting down");
    if (running) {
      return HttpResponse::Error(409, "recording_running",
                                 "recording " + running->recorder().id() + " is running: stop it first");
    }
    const std::string id = NewRecordingId();
    Result<std::unique_ptr<Recorder>> recorder = Recorder::Start(options.dir, id, r, rig);
    if (!recorder.ok()) return ErrorFrom(recorder.status());
    running = std::make_shared<RecorderSink>(std::move(recorder).value(), r.images == RecordImages::kPreview);
    live->SetRecorder(running, r.images == RecordImages::kLossless);
    const RecorderStats stats = running->recorder().stats();
    PublishState(stats);
    TTV_LOG(INFO) << "recording " << id << " started (" << RecordImagesName(r.images) << " images)";
    HttpResponse out = HttpResponse::Json(201, RecordingJson(stats).dump());
    out.headers.emplace_back("Location", "/api/recordings/" + id);
    return out;
  }

  HttpResponse StopOne(const std::string& id) {
    std::unique_lock<std::mutex> lock(mutex);
    if (running && running->recorder().id() == id) {
      BeginStopLocked("stopped");
    } else if (!stopping.count(id)) {
      if (finished.count(id)) return HttpResponse::Json(200, RecordingJson(finished[id]).dump());
      return HttpResponse::Error(404, "not_found", "no running recording " + id);
    }
    finished_changed.wait_for(lock, std::chrono::duration<double>(options.stop_wait_s),
                              [&] { return finished.count(id) != 0; });
    if (finished.count(id)) return HttpResponse::Json(200, RecordingJson(finished[id]).dump());
    RecorderStats stats = stopping[id]->recorder().stats();
    stats.state = RecorderState::kStopping;
    return HttpResponse::Json(202, RecordingJson(stats).dump());
  }

  // Every .mcap in the folder: the running one, this run's, else what its file says (cached by
  // modification time).
  HttpResponse List() {
    std::error_code ec;
    std::vector<fs::path> files;
    for (const auto& entry : fs::directory_iterator(options.dir, ec)) {
      if (entry.path().extension() == ".mcap" && entry.is_regular_file()) files.push_back(entry.path());
    }
    std::sort(files.begin(), files.end());
    json list = json::array();
    for (const fs::path& file : files) {
      const std::string id = file.stem().string();
      std::optional<RecorderStats> known;
      {
        std::lock_guard<std::mutex> lock(mutex);
        if (running && running->recorder().id() == id) {
          known = running->recorder().stats();
        } else if (stopping.count(id)) {
          known = stopping[id]->recorder().stats();
          known->state = RecorderState::kStopping;
        } else if (finished.count(id)) {
          known = finished[id];
        } else {
          const fs::file_time_type mtime = fs::last_write_time(file, ec);
          auto it = on_disk.find(id);
          if (it != on_disk.end() && it->second.first == mtime) known = it->second.second;
        }
      }
      if (!known) {
        Result<RecorderStats> read = ReadRecordingStats(file.string());
        RecorderStats stats;
        if (read.ok()) {
          stats = *read;
        } else {
          stats.id = id;
          stats.path = file.string();
          stats.state = RecorderState::kFailed;
          stats.message = read.status().ToString();
          stats.bytes = fs::file_size(file, ec);
        }
        std::lock_guard<std::mutex> lock(mutex);
        on_disk[id] = {fs::last_write_time(file, ec), stats};
        known = stats;
      }
      list.push_back(RecordingJson(*known));
    }
    return HttpResponse::Json(200, json{{"recordings", list}}.dump());
  }

  HttpResponse Delete(const std::string& id) {
    if (!ValidRecordingId(id)) return HttpResponse::Error(404, "not_found", "no recording " + id);
    {
      std::lock_guard<std::mutex> lock(mutex);
      if ((running && running->recorder().id() == id) || stopping.count(id)) {
        return HttpResponse::Error(409, "recording_running", "recording " + id + " is running: stop it first");
      }
      finished.erase(id);
      on_disk.erase(id);
    }
    std::error_code ec;
    if (!fs::remove(PathOf(id), ec)) return HttpResponse::Error(404, "not_found", "no recording " + id);
    return HttpResponse::Json(204, "");
  }
};

RecordingService::RecordingService(const RecordingServiceOptions& options, LivePipeline* live, PublishFn publish)
    : impl_(std::make_unique<Impl>()) {
  impl_->options = options;
  impl_->live = live;
  impl_->publish = std::move(publish);
}

RecordingService::~RecordingService() { Stop(); }

void RecordingService::AddRoutes(net::Router* router) {
  Impl* impl = impl_.get();
  router->AddSlow("POST", "/api/recordings", [impl](const HttpRequest& r) { return impl->Start(r); });
  router->AddSlow("GET", "/api/recordings", [impl](const HttpRequest&) { return impl->List(); });
  router->AddSlow("POST", "/api/recordings/{id}/stop", [impl](const HttpRequest& r) {
    return impl->StopOne(r.params.at("id"));
  });
  router->Add("GET", "/api/recordings/{id}", [impl](const HttpRequest& r) {
    const std::string& id = r.params.at("id");
    if (!ValidRecordingId(id)) return HttpResponse::Error(404, "not_found", "no recording " + id);
    const std::string path = impl->PathOf(id);
    std::error_code ec;
    if (!fs::is_regular_file(path, ec)) return HttpResponse::Error(404, "not_found", "no recording " + id);
    HttpResponse out;
    out.file_path = path;
    out.content_type = "application/octet-stream";
    out.headers.emplace_back("Content-Disposition", "attachment; filename=\"" + id + ".mcap\"");
    return out;
  });
  router->AddSlow("DELETE", "/api/recordings/{id}", [impl](const HttpRequest& r) {
    return impl->Delete(r.params.at("id"));
  });
}

void RecordingService::Tick(std::shared_ptr<const ttvision::v1::Envelope> status) {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  if (!impl_->running) return;
  impl_->running->Write(std::move(status));
  const RecorderStats r = impl_->running->recorder().stats();
  impl_->PublishState(r);
  if (r.state == RecorderState::kFailed) {
    TTV_LOG(ERROR) << "recording " << r.id << " failed: " << r.message;
    impl_->BeginStopLocked("failed");
  }
}

bool RecordingService::running(double* write_rate_bps) const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  if (!impl_->running) return false;
  const RecorderStats r = impl_->running->recorder().stats();
  if (write_rate_bps) *write_rate_bps = r.write_rate_bps;
  return r.state == RecorderState::kRecording;
}

void RecordingService::Stop() {
  std::unique_lock<std::mutex> lock(impl_->mutex);
  impl_->stopped = true;
  if (impl_->running) impl_->BeginStopLocked("finalised");
  impl_->finished_changed.wait(lock, [&] { return impl_->finishers == 0; });
  lock.unlock();
  impl_->finisher.Stop();
}

}  // namespace ttv
