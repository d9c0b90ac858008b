#include "app/calibration_service.h"

#include <algorithm>
#include <condition_variable>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>

#include <nlohmann/json.hpp>

#include "app/calibration_checks.h"
#include "app/calibration_slots.h"
#include "app/rest_body.h"
#include "app/rest_status.h"
#include "core/file_util.h"
#include "core/logging.h"
#include "core/time.h"
#include "core/worker_pool.h"
#include "net/auth.h"
#include "pipeline/live_pipeline.h"
#include "ttvision/v1/envelope.pb.h"
#include "ttvision/v1/rest.pb.h"
#include <thread>

namespace ttv {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;
using net::HttpRequest;
using net::HttpResponse;

// How long the simulated board is held still per pose in a live session (a person holds it
// about as long).
constexpr double kLiveBoardHoldS = 0.8;

HttpResponse Invalid(const std::string& message) { return HttpResponse::Error(400, "invalid_argument", message); }

ttvision::v1::CalibrationMode ToProto(calib::SessionMode mode) {
  switch (mode) {
    case calib::SessionMode::kIntrinsics: return ttvision::v1::CALIBRATION_MODE_INTRINSICS;
    case calib::SessionMode::kExtrinsics: return ttvision::v1::CALIBRATION_MODE_EXTRINSICS;
    case calib::SessionMode::kTable: return ttvision::v1::CALIBRATION_MODE_TABLE;
    case calib::SessionMode::kFull: return ttvision::v1::CALIBRATION_MODE_FULL;
  }
  return ttvision::v1::CALIBRATION_MODE_UNSPECIFIED;
}

ttvision::v1::CalibrationState ToProto(calib::SessionState state) {
  switch (state) {
    case calib::SessionState::kCollecting: return ttvision::v1::CALIBRATION_STATE_COLLECTING;
    case calib::SessionState::kSolving: return ttvision::v1::CALIBRATION_STATE_SOLVING;
    case calib::SessionState::kSolved: return ttvision::v1::CALIBRATION_STATE_SOLVED;
    case calib::SessionState::kApplied: return ttvision::v1::CALIBRATION_STATE_APPLIED;
    case calib::SessionState::kFailed: return ttvision::v1::CALIBRATION_STATE_FAILED;
    case calib::SessionState::kCancelled: return ttvision::v1::CALIBRATION_STATE_CANCELLED;
  }
  return ttvision::v1::CALIBRATION_STATE_UNSPECIFIED;
}

void FillProgress(const calib::SessionProgress& p, ttvision::v1::CalibrationProgress* out,
                  const ttvision::v1::CaptureResult* capture = nullptr) {
  if (capture != nullptr) *out->mutable_last_capture() = *capture;
  out->set_id(p.id);
  out->set_mode(ToProto(p.mode));
  out->set_state(ToProto(p.state));
  for (const calib::CameraProgress& c : p.cameras) {
    ttvision::v1::CameraCalibrationProgress* cp = out->add_cameras();
    cp->set_camera(c.name);
    cp->set_views(static_cast<uint32_t>(c.views));
    cp->set_views_rejected(static_cast<uint32_t>(c.views_rejected));
    cp->set_coverage(c.coverage);
    cp->set_rms_px(c.rms_px);
    cp->set_board_visible(c.board_visible);
  }
  out->set_rms_px(p.rms_px);
  out->set_message(p.message);
  out->set_timestamp_ns(static_cast<uint64_t>(NowRealtimeNs()));
  out->set_step(std::string(calib::SessionStepName(p.step)));
  out->set_extrinsics_views(static_cast<uint32_t>(p.extrinsics_views));
  for (int n : p.placement_views) out->add_placement_views(static_cast<uint32_t>(n));
}

json ProgressJson(const calib::SessionProgress& p, const ttvision::v1::CaptureResult* capture = nullptr) {
  ttvision::v1::CalibrationProgress proto;
  FillProgress(p, &proto, capture);
  json out = json::parse(ProtoJson(proto));
  out["frameSetsSeen"] = p.frame_sets_seen;
  out["frameSetsExamined"] = p.frame_sets_examined;
  return out;
}

// The REST body of POST /api/calibration (rest.proto's CalibrationStartRequest, parsed strictly)
// onto session options; errors name the field.
Status ReadBody(const HttpRequest& request, calib::SessionOptions* options) {
  ttvision::v1::CalibrationStartRequest body;
  TTV_RETURN_IF_ERROR(ParseRequestBody(request, &body));
  if (body.mode().empty()) return Status::Invalid("mode: required, one of intrinsics | extrinsics | table | full");
  if (!calib::ParseSessionMode(body.mode(), &options->mode)) {
    return Status::Invalid(StrCat("mode: unknown value \"", body.mode(), "\" (intrinsics | extrinsics | table | full)"));
  }
  if (body.cameras_size() > 0) options->cameras.assign(body.cameras().begin(), body.cameras().end());
  if (body.has_auto_capture()) options->auto_capture = body.auto_capture();
  if (body.has_intrinsics_views()) options->intrinsics_views = body.intrinsics_views();
  if (body.has_intrinsics_coverage()) options->intrinsics_coverage = body.intrinsics_coverage();
  if (body.has_extrinsics_views()) options->extrinsics_views = body.extrinsics_views();
  if (body.has_table_views()) options->table_views = body.table_views();
  if (body.has_max_rms_px()) options->max_rms_px = body.max_rms_px();
  if (body.has_time_limit_s()) options->time_limit_s = body.time_limit_s();
  if (body.has_board()) {
    const ttvision::v1::CalibrationBoardRequest& b = body.board();
    if (b.has_type()) {
      if (b.type() == "checkerboard") {
        options->board.kind = calib::BoardKind::kCheckerboard;
      } else if (b.type() == "charuco") {
        options->board = calib::SimCharuco();
      } else {
        return Status::Invalid(StrCat("board.type: checkerboard | charuco, got \"", b.type(), "\""));
      }
    }
    if (b.has_columns()) options->board.columns = b.columns();
    if (b.has_rows()) options->board.rows = b.rows();
    if (b.has_square_m()) options->board.square_m = b.square_m();
    if (b.has_marker_m()) options->board.marker_m = b.marker_m();
    if (b.has_dictionary()) options->board.dictionary = b.dictionary();
  }
  if (body.placements_size() > 0) {
    options->placements.clear();
    for (int i = 0; i < body.placements_size(); ++i) {
      const ttvision::v1::TablePlacementRequest& p = body.placements(i);
      if (!p.has_x_m() || !p.has_y_m()) return Status::Invalid(StrCat("placements[", i, "]: needs x_m and y_m (yaw_deg optional)"));
      calib::TablePlacement placement;
      placement.x_m = p.x_m();
      placement.y_m = p.y_m();
      if (p.has_yaw_deg()) placement.yaw_deg = p.yaw_deg();
      options->placements.push_back(placement);
    }
  }
  Status checked = options->Check();
  if (!checked.ok()) return Status::Invalid(checked.ToString());
  return Status::Ok();
}

}  // namespace

struct CalibrationService::Impl {
  AppConfig config;
  LivePipeline* live = nullptr;
  PublishFn publish;

  mutable std::mutex mutex;
  std::mutex apply_mutex;  // one apply or rollback at a time
  std::string active;      // the session collecting or solving ("" when none)
  std::string active_step; // its step, for the status
  std::optional<CalibrationSlotStore> slots;  // the calibrations applied
  std::function<void()> on_activity;
  std::map<std::string, ttvision::v1::CaptureResult> captures;  // the latest per session
  std::condition_variable capture_done;
  int capturing = 0;       // capture tasks queued or running (Stop waits for them)
  WorkerPool helpers{2, "calib-capture"};  // captures and time-limit failures; joined by Stop
  std::map<std::string, calib::SessionStep> shown_step;  // the sim scene shown per session
  // Last: destroyed first, so that no session worker calls back into the members above.
  std::map<std::string, std::shared_ptr<calib::CalibrationSession>> sessions;

  std::string file() const { return config.calibration.file; }

  bool Simulated() const { return live->source().type() == SourceType::kSim; }

  // The simulated rig shows the board scene of a session's step; nullopt: the configured scene.
  // Returns at once (the scene builds in the background).
  void ShowScene(const calib::SessionOptions& options, std::optional<calib::SessionStep> step) {
    if (!Simulated()) return;
    Status switched;
    if (step && *step != calib::SessionStep::kDone) {
      CalibrationSceneRequest scene;
      scene.step = *step == calib::SessionStep::kIntrinsics   ? "intrinsics"
                   : *step == calib::SessionStep::kExtrinsics ? "extrinsics"
                                                              : "table";
      scene.charuco = options.board.kind == calib::BoardKind::kCharuco;
      if (!scene.charuco) {  // the board the session looks for (the simulated ChArUco board is fixed)
        scene.board_columns = options.board.columns;
        scene.board_rows = options.board.rows;
        scene.board_square_m = options.board.square_m;
      }
      scene.cameras = options.cameras;
      // A few poses more than the session needs (some are found moving), each held long
      // enough for the session's detector to see it still twice; the table step's search is
      // slow (the board is small and oblique): held longer.
      scene.intrinsics_views = options.intrinsics_views + 3;
      // Twice as many poses above the table as needed: at small image sizes about half of them
      // are seen well enough by two cameras (480x384: 7 of 14), and a pose seen again when the
      // scene loops is not a new one.
      scene.extrinsics_views = 2 * options.extrinsics_views + 4;
      scene.hold_s = *step == calib::SessionStep::kTable ? 3.0 : kLiveBoardHoldS;
      for (const calib::TablePlacement& p : options.placements) scene.placements.push_back({p.x_m, p.y_m, p.yaw_deg});
      scene.board_thickness_m = options.placements.empty() ? 0.003 : options.placements.front().thickness_m;
      scene.seed = config.source.seed;
      switched = live->source().ShowCalibrationScene(scene);
    } else {
      switched = live->source().SwitchScenario(config.source.scenario, config.source.seed);
    }
    if (!switched.ok()) TTV_LOG(ERROR) << "calibration scene: " << switched.ToString();
  }

  ttvision::v1::CaptureResult CaptureOf(const std::string& id) const {
    std::lock_guard<std::mutex> lock(mutex);
    auto it = captures.find(id);
    return it == captures.end() ? ttvision::v1::CaptureResult() : it->second;
  }

  json Json(const std::string& id, const calib::SessionProgress& p) const {
    const ttvision::v1::CaptureResult capture = CaptureOf(id);
    return ProgressJson(p, &capture);
  }

  void PublishProgress(const calib::SessionProgress& p) {
    auto e = std::make_shared<ttvision::v1::Envelope>();
    const ttvision::v1::CaptureResult capture = CaptureOf(p.id);
    FillProgress(p, e->mutable_calibration(), &capture);
    e->set_publish_time_ns(static_cast<uint64_t>(NowRealtimeNs()));
    publish(e);
  }

  // The session's listener: progress out, and the scene of a new step.
  void OnProgress(const calib::SessionProgress& p, const calib::SessionOptions& options) {
    PublishProgress(p);
    bool switch_scene = false;
    bool failed = false;
    {
      std::lock_guard<std::mutex> lock(mutex);
      if (p.state == calib::SessionState::kCollecting && active == p.id && shown_step[p.id] != p.step) {
        shown_step[p.id] = p.step;
        active_step = std::string(calib::SessionStepName(p.step));
        switch_scene = p.step != calib::SessionStep::kDone;
      }
      failed = p.state == calib::SessionState::kFailed && active == p.id;
    }
    if (switch_scene) ShowScene(options, p.step);
    // A session that failed ends itself: the configured scene back, the frames no longer offered.
    if (failed) EndActive(p.id);
  }

  std::shared_ptr<calib::CalibrationSession> Find(const std::string& id) const {
    std::lock_guard<std::mutex> lock(mutex);
    auto it = sessions.find(id);
    return it == sessions.end() ? nullptr : it->second;
  }

  // Ends the active session's live part: no more frames, the configured scene back.
  void EndActive(const std::string& id) {
    std::shared_ptr<calib::CalibrationSession> session;
    {
      std::lock_guard<std::mutex> lock(mutex);
      if (active != id) return;
      active.clear();
      active_step.clear();
      session = sessions[id];
    }
    live->SetFrameTap(nullptr);
    if (session) ShowScene(session->options(), std::nullopt);
    if (on_activity) on_activity();
  }

  // POST .../capture: 202 at once; a thread waits for the board and reports on /calibration.
  HttpResponse Capture(const std::string& id) {
    std::shared_ptr<calib::CalibrationSession> session = Find(id);
    if (!session) return HttpResponse::Error(404, "not_found", StrCat("no calibration session \"", id, "\""));
    if (session->progress().state != calib::SessionState::kCollecting) {
      return HttpResponse::Error(409, "failed_precondition",
                                 StrCat("the session is ", calib::SessionStateName(session->progress().state),
                                        ": views are captured only while it collects"));
    }
    ttvision::v1::CaptureResult pending;
    {
      std::lock_guard<std::mutex> lock(mutex);
      if (captures[id].capture_id() != 0 && !captures[id].done()) {
        return HttpResponse::Error(409, "failed_precondition",
                                   StrCat("capture ", captures[id].capture_id(), " is still looking for the board"));
      }
      pending.set_capture_id(captures[id].capture_id() + 1);
      captures[id] = pending;
      ++capturing;
    }
    // On `helpers` (joined by Stop); the counter falls only after the task let go of the
    // session, so that nothing of it outlives Stop().
    helpers.Post([this, session, id, capture_id = pending.capture_id()]() mutable {
      Result<std::vector<std::string>> cameras = session->Capture(2.0);
      ttvision::v1::CaptureResult result;
      result.set_capture_id(capture_id);
      result.set_done(true);
      result.set_ok(cameras.ok());
      if (cameras.ok()) {
        for (const std::string& c : *cameras) result.add_cameras(c);
      } else {
        result.set_message(cameras.status().message());
      }
      {
        std::lock_guard<std::mutex> lock(mutex);
        captures[id] = result;
      }
      PublishProgress(session->progress());
      session.reset();
      std::lock_guard<std::mutex> lock(mutex);
      --capturing;
      capture_done.notify_all();
    });
    json out = ProgressJson(session->progress(), &pending);
    out["capture_id"] = pending.capture_id();
    return HttpResponse::Json(202, out.dump());
  }

  HttpResponse Start(const HttpRequest& request);
  HttpResponse Apply(const std::string& id);
  HttpResponse Rollback();
  HttpResponse List() const;
  HttpResponse Get(const std::string& id) const;
};

HttpResponse CalibrationService::Impl::Start(const HttpRequest& request) {
  calib::SessionOptions options = config.calibration.session;
  const Status read = ReadBody(request, &options);
  if (!read.ok()) return BodyError(read);
  std::string id;
  {
    std::lock_guard<std::mutex> lock(mutex);
    if (!active.empty()) {
      return HttpResponse::Error(409, "failed_precondition",
                                 StrCat("calibration ", active, " is running; DELETE /api/calibration/", active,
                                        " first"));
    }
    id = "cal-" + net::RandomToken().substr(0, 8);
    active = id;  // reserved: a second POST meanwhile gets 409
  }
  const Status reachable = CheckBoardSize(options, live->rig());
  if (!reachable.ok()) {
    std::lock_guard<std::mutex> lock(mutex);
    active.clear();
    return Invalid(reachable.ToString());
  }
  Result<std::unique_ptr<calib::CalibrationSession>> created =
      calib::CalibrationSession::Create(id, options, live->rig());
  if (!created.ok()) {
    std::lock_guard<std::mutex> lock(mutex);
    active.clear();
    return Invalid(created.status().ToString());
  }
  std::shared_ptr<calib::CalibrationSession> session = std::move(created).value();
  {
    std::lock_guard<std::mutex> lock(mutex);
    sessions[id] = session;
    shown_step[id] = session->progress().step;
    active_step = std::string(calib::SessionStepName(session->progress().step));
  }
  session->SetListener([this, options](const calib::SessionProgress& p) { OnProgress(p, options); });
  ShowScene(options, session->progress().step);
  if (on_activity) on_activity();
  std::weak_ptr<calib::CalibrationSession> weak = session;
  // The time limit is looked at with every frame set; the failure is made off the processing
  // thread (it ends the session: scene, tap, progress).
  const int64_t deadline_ns = NowMonotonicNs() + SecondsToNanos(options.time_limit_s);
  auto expired = std::make_shared<std::atomic<bool>>(false);
  live->SetFrameTap([this, weak, deadline_ns, expired, limit = options.time_limit_s](const SourceFrameSet& set) {
    std::shared_ptr<calib::CalibrationSession> s = weak.lock();
    if (!s) return;
    if (NowMonotonicNs() > deadline_ns && !expired->exchange(true)) {
      {
        std::lock_guard<std::mutex> lock(mutex);
        ++capturing;
      }
      helpers.Post([this, s, limit]() mutable {
        s->Fail(StrCat("not done within its time limit of ", limit, " s (time_limit_s): ", s->progress().message));
        s.reset();  // before the counter falls: nothing of the session outlives Stop()
        std::lock_guard<std::mutex> lock(mutex);
        --capturing;
        capture_done.notify_all();
      });
      return;
    }
    s->Offer(set);
  });
  const calib::SessionProgress p = session->progress();
  PublishProgress(p);
  TTV_LOG(INFO) << "calibration " << id << " started (" << calib::SessionModeName(options.mode) << ", "
                << options.board.Describe() << ")";
  return HttpResponse::Json(201, Json(id, p).dump());
}

HttpResponse CalibrationService::Impl::Apply(const std::string& id) {
  std::lock_guard<std::mutex> one_at_a_time(apply_mutex);
  std::shared_ptr<calib::CalibrationSession> session = Find(id);
  if (!session) return HttpResponse::Error(404, "not_found", StrCat("no calibration session \"", id, "\""));
  if (session->progress().state != calib::SessionState::kSolved) {
    return HttpResponse::Error(409, "failed_precondition",
                               StrCat("the session is ", calib::SessionStateName(session->progress().state),
                                      ": only a solved one can be applied"));
  }
  if (!slots) return ErrorFrom(Status::Internal("the calibration store could not be opened (see the log)"));
  Result<calib::SessionSolution> solution = session->solution();
  if (!solution.ok()) return ErrorFrom(solution.status());
  // Checked against the source before anything is written.
  Result<Rig> merged = MergeCalibration(live->source().rig(), solution->rig);
  if (!merged.ok()) return ErrorFrom(Status(StatusCode::kFailedPrecondition, merged.status().message()));
  const Status committed = slots->Apply(id, FormatRig(solution->rig), solution->report_json);
  if (!committed.ok()) return ErrorFrom(Status::Internal("calibration not applied: " + committed.ToString()));
  const Status switched = live->SetCalibration(solution->rig);
  if (!switched.ok()) {
    // The pipeline still runs on the one before: so do the files.
    const Result<std::optional<Rig>> undone = slots->Rollback();
    if (!undone.ok()) TTV_LOG(ERROR) << "calibration store: " << undone.status().ToString();
    return ErrorFrom(Status(StatusCode::kFailedPrecondition, "calibration not applied: " + switched.ToString()));
  }
  (void)session->MarkApplied();
  EndActive(id);
  PublishProgress(session->progress());
  TTV_LOG(INFO) << "calibration " << id << " applied (RMS " << solution->rms_px << " px), written to " << file();
  return HttpResponse::Json(200, json{{"id", id}, {"file", file()}, {"previous", slots->previous().value_or("")},
                                      {"rms_px", solution->rms_px}, {"state", "applied"}}
                                     .dump());
}

HttpResponse CalibrationService::Impl::Rollback() {
  std::lock_guard<std::mutex> one_at_a_time(apply_mutex);
  if (!slots) return ErrorFrom(Status::Internal("the calibration store could not be opened (see the log)"));
  const std::string replaced_id = slots->in_use();
  Result<std::optional<Rig>> target = slots->Rollback();
  if (!target.ok()) {
    if (target.status().code() == StatusCode::kFailedPrecondition) return ErrorFrom(target.status());
    return ErrorFrom(Status::Internal("not rolled back: " + target.status().ToString()));
  }
  const Status switched = live->SetCalibration(*target);
  if (!switched.ok()) {
    const Result<std::optional<Rig>> undone = slots->Rollback();  // back to the one the pipeline runs on
    if (!undone.ok()) TTV_LOG(ERROR) << "calibration store: " << undone.status().ToString();
    return ErrorFrom(Status(StatusCode::kFailedPrecondition, "not rolled back: " + switched.ToString()));
  }
  const std::string restored_id = slots->in_use();
  TTV_LOG(INFO) << "calibration rolled back to " << (restored_id.empty() ? "the source's own" : restored_id);
  return HttpResponse::Json(200, json{{"id", restored_id}, {"file", file()}, {"replaced", replaced_id},
                                      {"state", "rolled_back"}}
                                     .dump());
}

HttpResponse CalibrationService::Impl::List() const {
  json list = json::array();
  std::string active_now;
  std::vector<std::shared_ptr<calib::CalibrationSession>> all;
  {
    std::lock_guard<std::mutex> lock(mutex);
    for (const auto& [id, s] : sessions) all.push_back(s);
    active_now = active;
  }
  for (const auto& s : all) list.push_back(Json(s->progress().id, s->progress()));
  std::error_code ec;
  const std::string in_use = slots ? slots->in_use() : "";
  const bool previous = slots && slots->previous().has_value();
  return HttpResponse::Json(200, json{{"active", active_now},
                                      {"in_use", {{"id", in_use}, {"file", file()}, {"exists", fs::exists(file(), ec)},
                                                  {"previous", previous}}},
                                      {"sessions", list}}
                                     .dump());
}

HttpResponse CalibrationService::Impl::Get(const std::string& id) const {
  std::shared_ptr<calib::CalibrationSession> session = Find(id);
  if (!session) return HttpResponse::Error(404, "not_found", StrCat("no calibration session \"", id, "\""));
  json out = Json(id, session->progress());
  Result<calib::SessionSolution> solution = session->solution();
  if (solution.ok()) out["report"] = json::parse(solution->report_json);
  return HttpResponse::Json(200, out.dump());
}

Result<std::optional<Rig>> CalibrationService::LoadInUse(const CalibrationConfig& config) {
  Result<CalibrationSlotStore> store = CalibrationSlotStore::Open(config.file);
  if (!store.ok()) return store.status().WithPrefix("calibration.file");
  Result<std::optional<Rig>> rig = store->InUseRig();
  if (!rig.ok()) return rig.status().WithPrefix("calibration.file");
  return rig;
}

CalibrationService::CalibrationService(const AppConfig& config, LivePipeline* live, PublishFn publish,
                                       std::function<void()> on_activity)
    : impl_(std::make_unique<Impl>()) {
  impl_->config = config;
  impl_->live = live;
  impl_->publish = std::move(publish);
  impl_->on_activity = std::move(on_activity);
  Result<CalibrationSlotStore> store = CalibrationSlotStore::Open(config.calibration.file);
  if (store.ok()) {
    impl_->slots = std::move(store).value();
  } else {
    TTV_LOG(ERROR) << "calibration store: " << store.status().ToString();
  }
}

CalibrationService::~CalibrationService() { Stop(); }

void CalibrationService::Stop() {
  impl_->live->SetFrameTap(nullptr);
  std::map<std::string, std::shared_ptr<calib::CalibrationSession>> sessions;
  {
    std::lock_guard<std::mutex> lock(impl_->mutex);
    impl_->active.clear();
    sessions.swap(impl_->sessions);
  }
  for (auto& [id, session] : sessions) {
    session->SetListener(nullptr);
    session->Cancel();
  }
  {
    std::unique_lock<std::mutex> lock(impl_->mutex);
    impl_->capture_done.wait(lock, [&] { return impl_->capturing == 0; });
  }
  impl_->helpers.Stop();
  sessions.clear();  // joins the workers
}

std::string CalibrationService::calibration_id() const {
  std::lock_guard<std::mutex> lock(impl_->apply_mutex);
  return impl_->slots ? impl_->slots->in_use() : "";
}

int CalibrationService::Activity(std::string* detail) const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  if (impl_->active.empty()) {
    if (detail) detail->clear();
    return ttvision::v1::SERVER_ACTIVITY_SERVING;
  }
  if (detail) *detail = StrCat("calibration ", impl_->active, ", step ", impl_->active_step);
  return ttvision::v1::SERVER_ACTIVITY_CALIBRATING;
}

void CalibrationService::AddRoutes(net::Router* router) {
  Impl* impl = impl_.get();
  // Creating a session, solving, applying, rolling back and cancelling touch the disk or the
  // pipeline: on the router's workers. Capture answers 202 at once.
  router->AddSlow("POST", "/api/calibration", [impl](const HttpRequest& r) { return impl->Start(r); });
  router->Add("GET", "/api/calibration", [impl](const HttpRequest&) { return impl->List(); });
  router->AddSlow("POST", "/api/calibration/rollback", [impl](const HttpRequest&) { return impl->Rollback(); });
  router->Add("GET", "/api/calibration/{id}", [impl](const HttpRequest& r) { return impl->Get(r.params.at("id")); });
  router->Add("POST", "/api/calibration/{id}/capture", [impl](const HttpRequest& r) {
    return impl->Capture(r.params.at("id"));
  });
  router->AddSlow("POST", "/api/calibration/{id}/solve", [impl](const HttpRequest& r) {
    std::shared_ptr<calib::CalibrationSession> session = impl->Find(r.params.at("id"));
    if (!session) return HttpResponse::Error(404, "not_found", StrCat("no calibration session \"", r.params.at("id"), "\""));
    const Status started = session->Solve();
    if (!started.ok()) return ErrorFrom(started);
    return HttpResponse::Json(202, impl->Json(r.params.at("id"), session->progress()).dump());
  });
  router->AddSlow("POST", "/api/calibration/{id}/apply", [impl](const HttpRequest& r) { return impl->Apply(r.params.at("id")); });
  router->AddSlow("DELETE", "/api/calibration/{id}", [impl](const HttpRequest& r) {
    const std::string id = r.params.at("id");
    std::shared_ptr<calib::CalibrationSession> session = impl->Find(id);
    if (!session) return HttpResponse::Error(404, "not_found", StrCat("no calibration session \"", id, "\""));
    session->Cancel();
    impl->EndActive(id);
    return HttpResponse::Json(200, impl->Json(id, session->progress()).dump());
  });
}

}  // namespace ttv
