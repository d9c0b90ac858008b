#include "app/calibration_service.h"

#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>

#include <google/protobuf/util/json_util.h>
#include <nlohmann/json.hpp>

#include "app/rest_status.h"
#include "core/file_util.h"
#include "core/logging.h"
#include "core/time.h"
#include "net/auth.h"
#include "pipeline/live_pipeline.h"
#include "ttvision/v1/envelope.pb.h"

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

void FillProgress(const calib::SessionProgress& p, ttvision::v1::CalibrationProgress* out) {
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

json ProgressJson(const calib::SessionProgress& p) {
  ttvision::v1::CalibrationProgress proto;
  FillProgress(p, &proto);
  std::string text;
  google::protobuf::util::JsonPrintOptions options;
  options.always_print_primitive_fields = true;
  (void)google::protobuf::util::MessageToJsonString(proto, &text, options);
  json out = json::parse(text);
  out["frameSetsSeen"] = p.frame_sets_seen;
  out["frameSetsExamined"] = p.frame_sets_examined;
  return out;
}

// The REST body of POST /api/calibration onto session options; errors name the field.
Status ReadBody(const json& body, calib::SessionOptions* options) {
  static const std::set<std::string> kKeys = {"mode", "cameras", "board", "auto_capture", "intrinsics_views",
                                              "intrinsics_coverage", "extrinsics_views", "table_views",
                                              "max_rms_px", "placements"};
  for (auto it = body.begin(); it != body.end(); ++it) {
    if (!kKeys.count(it.key())) {
      return Status::Invalid(StrCat("unknown field \"", it.key(),
                                    "\" (mode, cameras, board, auto_capture, intrinsics_views, intrinsics_coverage, "
                                    "extrinsics_views, table_views, max_rms_px, placements)"));
    }
  }
  if (!body.contains("mode") || !body["mode"].is_string()) {
    return Status::Invalid("mode: required, one of intrinsics | extrinsics | table | full");
  }
  if (!calib::ParseSessionMode(body["mode"].get<std::string>(), &options->mode)) {
    return Status::Invalid(StrCat("mode: unknown value \"", body["mode"].get<std::string>(),
                                  "\" (intrinsics | extrinsics | table | full)"));
  }
  if (body.contains("cameras")) {
    if (!body["cameras"].is_array()) return Status::Invalid("cameras: must be a list of camera names");
    options->cameras.clear();
    for (const json& c : body["cameras"]) {
      if (!c.is_string()) return Status::Invalid("cameras: must be a list of camera names");
      options->cameras.push_back(c.get<std::string>());
    }
  }
  auto number = [&](const char* key, double* value) -> Status {
    if (!body.contains(key)) return Status::Ok();
    if (!body[key].is_number()) return Status::Invalid(StrCat(key, ": must be a number"));
    *value = body[key].get<double>();
    return Status::Ok();
  };
  auto integer = [&](const char* key, int* value) -> Status {
    if (!body.contains(key)) return Status::Ok();
    if (!body[key].is_number_integer()) return Status::Invalid(StrCat(key, ": must be an integer"));
    *value = body[key].get<int>();
    return Status::Ok();
  };
  if (body.contains("auto_capture")) {
    if (!body["auto_capture"].is_boolean()) return Status::Invalid("auto_capture: must be true or false");
    options->auto_capture = body["auto_capture"].get<bool>();
  }
  TTV_RETURN_IF_ERROR(integer("intrinsics_views", &options->intrinsics_views));
  TTV_RETURN_IF_ERROR(number("intrinsics_coverage", &options->intrinsics_coverage));
  TTV_RETURN_IF_ERROR(integer("extrinsics_views", &options->extrinsics_views));
  TTV_RETURN_IF_ERROR(integer("table_views", &options->table_views));
  TTV_RETURN_IF_ERROR(number("max_rms_px", &options->max_rms_px));
  if (body.contains("board")) {
    const json& b = body["board"];
    if (!b.is_object()) return Status::Invalid("board: must be an object (type, columns, rows, square_m, marker_m, dictionary)");
    for (auto it = b.begin(); it != b.end(); ++it) {
      const std::string& k = it.key();
      if (k == "type") {
        if (it.value() == "checkerboard") {
          options->board.kind = calib::BoardKind::kCheckerboard;
        } else if (it.value() == "charuco") {
          options->board = calib::SimCharuco();
        } else {
          return Status::Invalid("board.type: checkerboard | charuco");
        }
      }
    }
    for (auto it = b.begin(); it != b.end(); ++it) {
      const std::string& k = it.key();
      if (k == "type") continue;
      if (k == "columns" || k == "rows") {
        if (!it.value().is_number_integer()) return Status::Invalid(StrCat("board.", k, ": must be an integer"));
        (k == "columns" ? options->board.columns : options->board.rows) = it.value().get<int>();
      } else if (k == "square_m" || k == "marker_m") {
        if (!it.value().is_number()) return Status::Invalid(StrCat("board.", k, ": must be a number"));
        (k == "square_m" ? options->board.square_m : options->board.marker_m) = it.value().get<double>();
      } else if (k == "dictionary") {
        if (!it.value().is_string()) return Status::Invalid("board.dictionary: must be a string");
        options->board.dictionary = it.value().get<std::string>();
      } else {
        return Status::Invalid(StrCat("board: unknown field \"", k, "\" (type, columns, rows, square_m, marker_m, dictionary)"));
      }
    }
  }
  if (body.contains("placements")) {
    if (!body["placements"].is_array()) return Status::Invalid("placements: must be a list of {x_m, y_m, yaw_deg}");
    options->placements.clear();
    for (const json& p : body["placements"]) {
      calib::TablePlacement placement;
      if (!p.is_object() || !p.contains("x_m") || !p.contains("y_m") || !p["x_m"].is_number() || !p["y_m"].is_number()) {
        return Status::Invalid("placements: each needs numbers x_m and y_m (yaw_deg optional)");
      }
      placement.x_m = p["x_m"].get<double>();
      placement.y_m = p["y_m"].get<double>();
      if (p.contains("yaw_deg")) {
        if (!p["yaw_deg"].is_number()) return Status::Invalid("placements: yaw_deg must be a number");
        placement.yaw_deg = p["yaw_deg"].get<double>();
      }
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
  std::string in_use_id;   // the calibration the pipeline runs on ("" when the source's own)
  std::map<std::string, calib::SessionStep> shown_step;  // the sim scene shown per session
  // Last: destroyed first, so that no session worker calls back into the members above.
  std::map<std::string, std::shared_ptr<calib::CalibrationSession>> sessions;

  std::string file() const { return config.calibration.file; }
  std::string prev() const { return config.calibration.file + ".prev"; }

  bool Simulated() const { return live->source().type() == SourceType::kSim; }

  // The simulated rig shows the board scene of a session's step; nullopt: the configured scene.
  void ShowScene(const calib::SessionOptions& options, std::optional<calib::SessionStep> step, const std::string& id) {
    if (!Simulated()) return;
    std::string scenario = config.source.scenario;
    if (step && *step != calib::SessionStep::kDone) {
      const char* mode = *step == calib::SessionStep::kIntrinsics   ? "intrinsics"
                         : *step == calib::SessionStep::kExtrinsics ? "extrinsics"
                                                                    : "table";
      std::ostringstream yaml;
      yaml << "type: calibration_board\n"
           << "board: " << (options.board.kind == calib::BoardKind::kCharuco ? "charuco" : "checkerboard") << "\n"
           << "calibration_mode: " << mode << "\n";
      if (!options.cameras.empty()) {
        yaml << "board_cameras: [";
        for (size_t i = 0; i < options.cameras.size(); ++i) yaml << (i ? ", " : "") << options.cameras[i];
        yaml << "]\n";
      }
      // A few poses more than the session needs (some are found moving), each held long
      // enough for the session's detector to see it still twice.
      yaml << "intrinsics_views: " << options.intrinsics_views + 3 << "\n"
           << "extrinsics_views: " << options.extrinsics_views + 4 << "\n"
           // The table step's search is slow (the board is small and oblique): held longer.
           << "board_hold_s: " << (*step == calib::SessionStep::kTable ? 3.0 : kLiveBoardHoldS) << "\n"
           << "table_placements:\n";
      for (const calib::TablePlacement& p : options.placements) {
        yaml << "  - {x_m: " << p.x_m << ", y_m: " << p.y_m << ", yaw_deg: " << p.yaw_deg << "}\n";
      }
      yaml << "board_thickness_m: " << options.placements.front().thickness_m << "\n";
      const fs::path path = fs::temp_directory_path() / StrCat("ttvision-calibration-", id, "-", mode, ".yaml");
      const Status written = WriteFileAtomically(path.string(), yaml.str());
      if (!written.ok()) {
        TTV_LOG(ERROR) << "calibration scene: " << written.ToString();
        return;
      }
      scenario = path.string();
    }
    const Status switched = live->source().SwitchScenario(scenario, config.source.seed);
    if (!switched.ok()) TTV_LOG(ERROR) << "calibration scene " << scenario << ": " << switched.ToString();
  }

  void PublishProgress(const calib::SessionProgress& p) {
    auto e = std::make_shared<ttvision::v1::Envelope>();
    FillProgress(p, e->mutable_calibration());
    e->set_publish_time_ns(static_cast<uint64_t>(NowRealtimeNs()));
    publish(e);
  }

  // The session's listener: progress out, and the scene of a new step.
  void OnProgress(const calib::SessionProgress& p, const calib::SessionOptions& options) {
    PublishProgress(p);
    bool switch_scene = false;
    {
      std::lock_guard<std::mutex> lock(mutex);
      if (p.state == calib::SessionState::kCollecting && active == p.id && shown_step[p.id] != p.step) {
        shown_step[p.id] = p.step;
        switch_scene = p.step != calib::SessionStep::kDone;
      }
    }
    if (switch_scene) ShowScene(options, p.step, p.id);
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
      session = sessions[id];
    }
    live->SetFrameTap(nullptr);
    if (session) ShowScene(session->options(), std::nullopt, id);
  }

  HttpResponse Start(const HttpRequest& request);
  HttpResponse Apply(const std::string& id);
  HttpResponse Rollback();
  HttpResponse List() const;
  HttpResponse Get(const std::string& id) const;
};

HttpResponse CalibrationService::Impl::Start(const HttpRequest& request) {
  json body;
  try {
    body = request.body.empty() ? json::object() : json::parse(request.body);
  } catch (const json::parse_error& e) {
    return HttpResponse::Error(400, "bad_json", StrCat("the body is not valid JSON: ", e.what()));
  }
  if (!body.is_object()) return HttpResponse::Error(400, "bad_json", "the body must be a JSON object");
  calib::SessionOptions options = config.calibration.session;
  const Status read = ReadBody(body, &options);
  if (!read.ok()) return Invalid(read.message());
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
  }
  session->SetListener([this, options](const calib::SessionProgress& p) { OnProgress(p, options); });
  ShowScene(options, session->progress().step, id);
  std::weak_ptr<calib::CalibrationSession> weak = session;
  live->SetFrameTap([weak](const SourceFrameSet& set) {
    if (auto s = weak.lock()) s->Offer(set);
  });
  const calib::SessionProgress p = session->progress();
  PublishProgress(p);
  TTV_LOG(INFO) << "calibration " << id << " started (" << calib::SessionModeName(options.mode) << ", "
                << options.board.Describe() << ")";
  return HttpResponse::Json(201, ProgressJson(p).dump());
}

namespace {

// One calibration slot on disk: the rig (absent: the source's own calibration), the id of the
// session that made it and its quality report. The one in use is calibration.file; the previous
// one FILE.prev (which exists as long as FILE.prev.id does).
struct Slot {
  std::optional<std::string> rig, id, report;
};

std::optional<std::string> ReadIfThere(const std::string& path) {
  if (!fs::exists(path)) return std::nullopt;
  Result<std::string> text = ReadFileToString(path);
  return text.ok() ? std::optional<std::string>(*text) : std::nullopt;
}

Slot ReadSlot(const std::string& base) {
  return {ReadIfThere(base), ReadIfThere(base + ".id"), ReadIfThere(base + ".report.json")};
}

Status WriteOrRemove(const std::string& path, const std::optional<std::string>& text) {
  if (text) return WriteFileAtomically(path, *text);
  std::error_code ec;
  fs::remove(path, ec);
  return ec ? Status::Internal(StrCat(path, ": ", ec.message())) : Status::Ok();
}

Status WriteSlot(const std::string& base, const Slot& slot) {
  TTV_RETURN_IF_ERROR(WriteOrRemove(base, slot.rig));
  TTV_RETURN_IF_ERROR(WriteOrRemove(base + ".id", slot.id));
  return WriteOrRemove(base + ".report.json", slot.report);
}

}  // namespace

HttpResponse CalibrationService::Impl::Apply(const std::string& id) {
  std::lock_guard<std::mutex> one_at_a_time(apply_mutex);
  std::shared_ptr<calib::CalibrationSession> session = Find(id);
  if (!session) return HttpResponse::Error(404, "not_found", StrCat("no calibration session \"", id, "\""));
  if (session->progress().state != calib::SessionState::kSolved) {
    return HttpResponse::Error(409, "failed_precondition",
                               StrCat("the session is ", calib::SessionStateName(session->progress().state),
                                      ": only a solved one can be applied"));
  }
  Result<calib::SessionSolution> solution = session->solution();
  if (!solution.ok()) return ErrorFrom(solution.status());
  // Checked against the source before anything is written.
  Result<Rig> merged = MergeCalibration(live->source().rig(), solution->rig);
  if (!merged.ok()) return ErrorFrom(Status(StatusCode::kFailedPrecondition, merged.status().message()));

  std::error_code ec;
  const fs::path parent = fs::path(file()).parent_path();
  if (!parent.empty()) fs::create_directories(parent, ec);
  // The one in use (the file, or the source's own) becomes the previous one.
  Slot current = ReadSlot(file());
  const Slot previous = ReadSlot(prev());
  if (!current.id) current.id = "";
  const Slot applied{FormatRig(solution->rig), id, solution->report_json};
  Status written = WriteSlot(prev(), current);
  if (written.ok()) written = WriteSlot(file(), applied);
  Status switched = written.ok() ? live->SetCalibration(solution->rig) : Status::Ok();
  if (!written.ok() || !switched.ok()) {
    // The pipeline still runs on the one in use: its files as they were.
    (void)WriteSlot(file(), current.rig ? current : Slot{});
    (void)WriteSlot(prev(), previous);
    if (!written.ok()) return ErrorFrom(Status::Internal("calibration not applied: " + written.ToString()));
    return ErrorFrom(Status(StatusCode::kFailedPrecondition, "calibration not applied: " + switched.ToString()));
  }
  (void)session->MarkApplied();
  {
    std::lock_guard<std::mutex> lock(mutex);
    in_use_id = id;
  }
  EndActive(id);
  PublishProgress(session->progress());
  TTV_LOG(INFO) << "calibration " << id << " applied (RMS " << solution->rms_px << " px), written to " << file();
  return HttpResponse::Json(200, json{{"id", id}, {"file", file()}, {"previous", prev()},
                                      {"rms_px", solution->rms_px}, {"state", "applied"}}
                                     .dump());
}

HttpResponse CalibrationService::Impl::Rollback() {
  std::lock_guard<std::mutex> one_at_a_time(apply_mutex);
  if (!fs::exists(prev() + ".id")) {
    return HttpResponse::Error(409, "failed_precondition", "no previous calibration to roll back to");
  }
  const Slot previous = ReadSlot(prev());
  Slot current = ReadSlot(file());
  if (!current.id) current.id = "";
  std::optional<Rig> target;
  if (previous.rig) {
    Result<Rig> rig = ParseRig(*previous.rig, prev());
    if (!rig.ok()) return ErrorFrom(Status::Internal(rig.status().ToString()));
    target = std::move(rig).value();
  }
  // Swapped, so that a second rollback undoes the first; files first, then the pipeline.
  Status written = WriteSlot(file(), previous.rig ? previous : Slot{});
  if (written.ok()) written = WriteSlot(prev(), current);
  const Status switched = written.ok() ? live->SetCalibration(target) : Status::Ok();
  if (!written.ok() || !switched.ok()) {
    (void)WriteSlot(file(), current.rig ? current : Slot{});
    (void)WriteSlot(prev(), previous);
    if (!written.ok()) return ErrorFrom(Status::Internal("not rolled back: " + written.ToString()));
    return ErrorFrom(Status(StatusCode::kFailedPrecondition, "not rolled back: " + switched.ToString()));
  }
  const std::string restored_id = previous.id.value_or("");
  std::string replaced_id;
  {
    std::lock_guard<std::mutex> lock(mutex);
    replaced_id = in_use_id;
    in_use_id = restored_id;
  }
  TTV_LOG(INFO) << "calibration rolled back to " << (restored_id.empty() ? "the source's own" : restored_id);
  return HttpResponse::Json(200, json{{"id", restored_id}, {"file", file()}, {"replaced", replaced_id},
                                      {"state", "rolled_back"}}
                                     .dump());
}

HttpResponse CalibrationService::Impl::List() const {
  json list = json::array();
  std::string active_now, in_use;
  std::vector<std::shared_ptr<calib::CalibrationSession>> all;
  {
    std::lock_guard<std::mutex> lock(mutex);
    for (const auto& [id, s] : sessions) all.push_back(s);
    active_now = active;
    in_use = in_use_id;
  }
  for (const auto& s : all) list.push_back(ProgressJson(s->progress()));
  return HttpResponse::Json(200, json{{"active", active_now},
                                      {"in_use", {{"id", in_use}, {"file", file()}, {"exists", fs::exists(file())},
                                                  {"previous", fs::exists(prev() + ".id")}}},
                                      {"sessions", list}}
                                     .dump());
}

HttpResponse CalibrationService::Impl::Get(const std::string& id) const {
  std::shared_ptr<calib::CalibrationSession> session = Find(id);
  if (!session) return HttpResponse::Error(404, "not_found", StrCat("no calibration session \"", id, "\""));
  json out = ProgressJson(session->progress());
  Result<calib::SessionSolution> solution = session->solution();
  if (solution.ok()) out["report"] = json::parse(solution->report_json);
  return HttpResponse::Json(200, out.dump());
}

Result<std::optional<Rig>> CalibrationService::LoadInUse(const CalibrationConfig& config) {
  if (!fs::exists(config.file)) return std::optional<Rig>();
  Result<Rig> rig = ReadRig(config.file);
  if (!rig.ok()) return rig.status().WithPrefix("calibration.file");
  return std::optional<Rig>(std::move(rig).value());
}

CalibrationService::CalibrationService(const AppConfig& config, LivePipeline* live, PublishFn publish)
    : impl_(std::make_unique<Impl>()) {
  impl_->config = config;
  impl_->live = live;
  impl_->publish = std::move(publish);
  Result<std::string> id = ReadFileToString(config.calibration.file + ".id");
  if (id.ok() && fs::exists(config.calibration.file)) impl_->in_use_id = *id;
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
  sessions.clear();  // joins the workers
}

std::string CalibrationService::calibration_id() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->in_use_id;
}

void CalibrationService::AddRoutes(net::Router* router) {
  Impl* impl = impl_.get();
  router->Add("POST", "/api/calibration", [impl](const HttpRequest& r) { return impl->Start(r); });
  router->Add("GET", "/api/calibration", [impl](const HttpRequest&) { return impl->List(); });
  router->Add("POST", "/api/calibration/rollback", [impl](const HttpRequest&) { return impl->Rollback(); });
  router->Add("GET", "/api/calibration/{id}", [impl](const HttpRequest& r) { return impl->Get(r.params.at("id")); });
  router->Add("POST", "/api/calibration/{id}/capture", [impl](const HttpRequest& r) {
    std::shared_ptr<calib::CalibrationSession> session = impl->Find(r.params.at("id"));
    if (!session) return HttpResponse::Error(404, "not_found", StrCat("no calibration session \"", r.params.at("id"), "\""));
    Result<std::vector<std::string>> cameras = session->Capture(2.0);
    if (!cameras.ok()) return ErrorFrom(cameras.status());
    json out = ProgressJson(session->progress());
    out["captured"] = *cameras;
    return HttpResponse::Json(200, out.dump());
  });
  router->Add("POST", "/api/calibration/{id}/solve", [impl](const HttpRequest& r) {
    std::shared_ptr<calib::CalibrationSession> session = impl->Find(r.params.at("id"));
    if (!session) return HttpResponse::Error(404, "not_found", StrCat("no calibration session \"", r.params.at("id"), "\""));
    const Status started = session->Solve();
    if (!started.ok()) return ErrorFrom(started);
    return HttpResponse::Json(202, ProgressJson(session->progress()).dump());
  });
  router->Add("POST", "/api/calibration/{id}/apply", [impl](const HttpRequest& r) { return impl->Apply(r.params.at("id")); });
  router->Add("DELETE", "/api/calibration/{id}", [impl](const HttpRequest& r) {
    const std::string id = r.params.at("id");
    std::shared_ptr<calib::CalibrationSession> session = impl->Find(id);
    if (!session) return HttpResponse::Error(404, "not_found", StrCat("no calibration session \"", id, "\""));
    session->Cancel();
    impl->EndActive(id);
    return HttpResponse::Json(200, ProgressJson(session->progress()).dump());
  });
}

}  // namespace ttv
