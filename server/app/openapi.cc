// The OpenAPI 3.0 document of the REST API, served at /api/openapi.json.
#include <nlohmann/json.hpp>

#include "app/server_app.h"

namespace ttv {
namespace {

using json = nlohmann::json;

json ErrorResponse(const std::string& description) {
  return {{"description", description},
          {"content", {{"application/json", {{"schema", {{"$ref", "#/components/schemas/Error"}}}}}}}};
}

json JsonResponse(const std::string& description, const std::string& schema = "") {
  json content = {{"application/json", {{"schema", schema.empty() ? json{{"type", "object"}} : json{{"$ref", "#/components/schemas/" + schema}}}}}};
  return {{"description", description}, {"content", content}};
}

json Operation(const std::string& summary, json responses, bool mutating, json body = nullptr,
               json parameters = nullptr) {
  json op = {{"summary", summary}, {"responses", std::move(responses)}};
  if (mutating) {
    op["security"] = json::array({{{"bearer", json::array()}}, {{"session", json::array()}}});
    op["responses"]["401"] = ErrorResponse("no or wrong token");
  }
  if (!body.is_null()) {
    op["requestBody"] = {{"required", true}, {"content", {{"application/json", {{"schema", body}}}}}};
    op["responses"]["400"] = ErrorResponse("malformed JSON or a bad field (the message names it)");
    op["responses"]["413"] = ErrorResponse("the body is larger than server.max_body_bytes");
  }
  if (!parameters.is_null()) op["parameters"] = std::move(parameters);
  return op;
}

}  // namespace

std::string OpenApiDocument(const std::string& version) {
  const json id_param = json::array({{{"name", "id"}, {"in", "path"}, {"required", true}, {"schema", {{"type", "string"}}}}});
  json paths;
  paths["/healthz"]["get"] = Operation("Liveness: 200 while the server runs", {{"200", JsonResponse("ok")}}, false);
  paths["/api/openapi.json"]["get"] = Operation("This document", {{"200", JsonResponse("OpenAPI 3.0")}}, false);
  paths["/api/status"]["get"] = Operation(
      "Cameras (state, fps, drops), pipeline fps, latency p50/p99, dropped frame sets and messages, clients, "
      "recording: ttvision.v1.PipelineStatus in protobuf's JSON mapping",
      {{"200", JsonResponse("status", "PipelineStatus")}}, false);
  paths["/api/rig"]["get"] = Operation("The rig: cameras, roles, intrinsics, distortion, cam_from_table extrinsics",
                                       {{"200", JsonResponse("rig")}}, false);
  paths["/api/config"]["get"] = Operation("The effective configuration, secrets redacted",
                                          {{"200", JsonResponse("config")}}, false);
  paths["/api/config"]["patch"] = Operation(
      "Change live settings: a partial config (ball.tracker.forecast.hitting_plane_x, ball.detector "
      "thresholds, racket.detector thresholds, stroke thresholds, log_level) and/or "
      "{\"cameras\": {NAME: {exposure_s, gain_db}}}. The pipeline restarts its tracks with the new values.",
      {{"200", JsonResponse("applied keys and the new effective config")},
       {"409", ErrorResponse("a setting that cannot change while running, or a source without camera controls")}},
      true, {{"type", "object"}});
  paths["/api/sim/scenario"]["post"] = Operation(
      "Switch the simulated rig's scenario (simulated rig only)",
      {{"202", JsonResponse("switching")}, {"409", ErrorResponse("the source is not the simulated rig")}}, true,
      {{"type", "object"},
       {"required", {"scenario"}},
       {"properties", {{"scenario", {{"type", "string"}}}, {"seed", {{"type", "integer"}, {"minimum", 0}}}}}});
  paths["/api/sim/outage"]["post"] = Operation(
      "A fault drill: a camera of the simulated rig delivers no frames for `seconds` (it shows "
      "DISCONNECTED in status), then streams again (simulated rig only)",
      {{"202", JsonResponse("dark")},
       {"404", ErrorResponse("no such camera")},
       {"409", ErrorResponse("the source is not the simulated rig")}},
      true,
      {{"type", "object"},
       {"required", {"camera", "seconds"}},
       {"properties",
        {{"camera", {{"type", "string"}}},
         {"seconds", {{"type", "number"}, {"exclusiveMinimum", 0}, {"maximum", 600}}}}}});
  paths["/api/session"]["get"] = Operation(
      "Whether this client is signed in (token or session cookie) and whether reads are open; never needs the token",
      {{"200", JsonResponse("{authenticated, open_reads}")}}, false);
  paths["/api/session"]["post"] = Operation(
      "Trade the token (Authorization: Bearer or {\"token\"}) for an HttpOnly SameSite=Strict session cookie",
      {{"200", JsonResponse("Set-Cookie: ttvision_session")}, {"401", ErrorResponse("wrong token")}}, false,
      {{"type", "object"}, {"properties", {{"token", {{"type", "string"}}}}}});
  paths["/api/recordings"]["get"] = Operation("Recordings in server.recordings_dir",
                                              {{"200", JsonResponse("{recordings: [RecordingStatus]}")}}, false);
  paths["/api/recordings"]["post"] = Operation(
      "Start an MCAP recording of every stream message and every camera's observations, plus images as asked",
      {{"201", JsonResponse("the new recording (Location header)", "RecordingStatus")},
       {"409", ErrorResponse("a recording is already running")}},
      true,
      {{"type", "object"},
       {"properties",
        {{"images", {{"type", "string"}, {"enum", {"none", "preview", "lossless"}}}},
         {"cameras", {{"type", "array"}, {"items", {{"type", "string"}}}}},
         {"image_rate_hz", {{"type", "number"}, {"minimum", 0}}},
         {"foxglove", {{"type", "boolean"}, {"default", true}}}}}});
  paths["/api/recordings/{id}"]["get"] = Operation(
      "Download a recording (application/octet-stream; Range requests give 206)",
      {{"200", {{"description", "the MCAP file"}}}, {"206", {{"description", "a byte range"}}},
       {"404", ErrorResponse("no such recording")}, {"416", ErrorResponse("bad range")}},
      false, nullptr, id_param);
  paths["/api/recordings/{id}"]["delete"] = Operation(
      "Delete a stopped recording",
      {{"204", {{"description", "deleted"}}}, {"404", ErrorResponse("no such recording")},
       {"409", ErrorResponse("the recording is running")}},
      true, nullptr, id_param);
  paths["/api/recordings/{id}/stop"]["post"] = Operation(
      "Stop a recording: its file gets its summary, index and footer (on a finisher thread)",
      {{"200", JsonResponse("the stopped recording (closed within 0.2 s)", "RecordingStatus")},
       {"202", JsonResponse("still closing: state RECORDING_STATE_STOPPING; the final state follows on /recording",
                            "RecordingStatus")},
       {"404", ErrorResponse("no such recording")}},
      true, nullptr, id_param);
  const json board = {{"type", "object"},
                      {"properties",
                       {{"type", {{"type", "string"}, {"enum", {"checkerboard", "charuco"}}}},
                        {"columns", {{"type", "integer"}}}, {"rows", {{"type", "integer"}}},
                        {"square_m", {{"type", "number"}}}, {"marker_m", {{"type", "number"}}},
                        {"dictionary", {{"type", "string"}}}}}};
  paths["/api/calibration"]["post"] = Operation(
      "Start a calibration session: views are kept from the live frames (board found, held still, a new pose) or on "
      "capture; progress on GET and the /calibration topic. The simulated rig shows the board scene of each step",
      {{"201", JsonResponse("the session's progress", "CalibrationProgress")},
       {"409", ErrorResponse("another session is running")}},
      true,
      {{"type", "object"},
       {"required", {"mode"}},
       {"properties",
        {{"mode", {{"type", "string"}, {"enum", {"intrinsics", "extrinsics", "table", "full"}}}},
         {"cameras", {{"type", "array"}, {"items", {{"type", "string"}}}}},
         {"board", board},
         {"auto_capture", {{"type", "boolean"}}},
         {"intrinsics_views", {{"type", "integer"}, {"minimum", 4}}},
         {"intrinsics_coverage", {{"type", "number"}, {"minimum", 0}, {"maximum", 1}}},
         {"extrinsics_views", {{"type", "integer"}, {"minimum", 1}}},
         {"table_views", {{"type", "integer"}, {"minimum", 1}}},
         {"max_rms_px", {{"type", "number"}}},
         {"placements",
          {{"type", "array"},
           {"items", {{"type", "object"},
                      {"properties", {{"x_m", {{"type", "number"}}}, {"y_m", {{"type", "number"}}},
                                      {"yaw_deg", {{"type", "number"}}}}}}}}}}}});
  paths["/api/calibration"]["get"] = Operation(
      "Sessions of this run, the active one, and the calibration in use (id, file, whether a previous one is kept)",
      {{"200", JsonResponse("{active, in_use: {id, file, exists, previous}, sessions: [CalibrationProgress]}")}}, false);
  paths["/api/calibration/{id}"]["get"] = Operation(
      "A session's progress; once solved, with the quality report (RMS per camera, stereo RMS and epipolar error per "
      "pair, per-view errors, views rejected and why)",
      {{"200", JsonResponse("CalibrationProgress and report", "CalibrationProgress")},
       {"404", ErrorResponse("no such session")}},
      false, nullptr, id_param);
  paths["/api/calibration/{id}"]["delete"] = Operation(
      "Cancel a session (the calibration in use is untouched)",
      {{"200", JsonResponse("the cancelled session", "CalibrationProgress")}, {"404", ErrorResponse("no such session")}},
      true, nullptr, id_param);
  paths["/api/calibration/{id}/capture"]["post"] = Operation(
      "Keep the views of the next frame set in which the board is found: answers at once; the result "
      "(lastCapture: captureId, done, ok, cameras, message) follows on /calibration and GET",
      {{"202", JsonResponse("{capture_id, ...progress}")},
       {"409", ErrorResponse("the session is not collecting, or a capture is still looking")},
       {"404", ErrorResponse("no such session")}},
      true, nullptr, id_param);
  paths["/api/calibration/{id}/solve"]["post"] = Operation(
      "Solve in the background (state solving, then solved or failed with the reason; a solution over max_rms_px is "
      "refused)",
      {{"202", JsonResponse("solving", "CalibrationProgress")}, {"409", ErrorResponse("the session cannot solve now")},
       {"404", ErrorResponse("no such session")}},
      true, nullptr, id_param);
  paths["/api/calibration/{id}/apply"]["post"] = Operation(
      "Write the solution to calibration.file atomically (the previous one kept as FILE.prev) and switch the running "
      "pipeline to it",
      {{"200", JsonResponse("{id, file, previous, rms_px}")}, {"409", ErrorResponse("not solved, or it does not fit the "
                                                                                    "source's cameras")},
       {"404", ErrorResponse("no such session")}},
      true, nullptr, id_param);
  paths["/api/calibration/rollback"]["post"] = Operation(
      "Restore the previous calibration (file and pipeline); a second rollback undoes the first",
      {{"200", JsonResponse("{id, file, replaced}")}, {"409", ErrorResponse("no previous calibration")}}, true);
  const json doc = {
      {"openapi", "3.0.3"},
      {"info",
       {{"title", "ttvision REST API"},
        {"version", version},
        {"description",
         "Control and status of a ttvision server. The stream is the WebSocket /ws (binary "
         "ttvision.v1.Envelope messages, server_info first, ?topics=ball,prediction,racket,stroke,status,"
         "calibration,recording,bounce,preview,observations). Bound to loopback, GETs are open and POST/PATCH/DELETE need the "
         "token; bound beyond loopback, everything does. Errors: {\"error\": {\"code\", \"message\"}}."}}},
      {"paths", paths},
      {"components",
       {{"securitySchemes",
         {{"bearer", {{"type", "http"}, {"scheme", "bearer"}}},
          {"session", {{"type", "apiKey"}, {"in", "cookie"}, {"name", "ttvision_session"}}}}},
        {"schemas",
         {{"Error",
           {{"type", "object"},
            {"required", {"error"}},
            {"properties",
             {{"error",
               {{"type", "object"},
                {"required", {"code", "message"}},
                {"properties", {{"code", {{"type", "string"}}}, {"message", {{"type", "string"}}}}}}}}}}},
          {"PipelineStatus", {{"type", "object"}, {"description", "ttvision.v1.PipelineStatus (proto/ttvision/v1/status.proto)"}}},
          {"RecordingStatus", {{"type", "object"}, {"description", "ttvision.v1.RecordingStatus plus path"}}},
          {"CalibrationProgress", {{"type", "object"}, {"description", "ttvision.v1.CalibrationProgress (proto JSON)"}}}}}}}};
  return doc.dump(2);
}

}  // namespace ttv
