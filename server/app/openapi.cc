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
         {"image_rate_hz", {{"type", "number"}, {"minimum", 0}}}}}});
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
      "Stop a recording: its file gets its summary, index and footer",
      {{"200", JsonResponse("the stopped recording", "RecordingStatus")}, {"404", ErrorResponse("no such recording")}},
      true, nullptr, id_param);
  const json doc = {
      {"openapi", "3.0.3"},
      {"info",
       {{"title", "ttvision REST API"},
        {"version", version},
        {"description",
         "Control and status of a ttvision server. The stream is the WebSocket /ws (binary "
         "ttvision.v1.Envelope messages, server_info first, ?topics=ball,prediction,racket,stroke,status,"
         "calibration,recording,preview). Bound to loopback, GETs are open and POST/PATCH/DELETE need the "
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
          {"RecordingStatus", {{"type", "object"}, {"description", "ttvision.v1.RecordingStatus plus path"}}}}}}}};
  return doc.dump(2);
}

}  // namespace ttv
