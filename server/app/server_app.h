// `ttvision serve` assembled: the frame source and live pipeline, the WebSocket hub, the REST
// API (rest_api.cc, OpenAPI document in openapi.cc), recordings and the /status heartbeat.
#pragma once

#include <cstdint>
#include <memory>

#include "app/app_config.h"
#include "core/status.h"

namespace ttv {

class ServerApp {
 public:
  // Opens the source, starts the pipeline and binds the port; fails with the reason (bad
  // source, port taken) before serving anything.
  static Result<std::unique_ptr<ServerApp>> Start(const AppConfig& config);
  ~ServerApp();

  uint16_t port() const;
  // The control token in use, and whether it was generated (not configured).
  const std::string& token() const;
  bool token_generated() const;
  // Finalises a running recording, closes every client (1001), stops the pipeline.
  void Stop();

  struct Impl;

 private:
  explicit ServerApp(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

// The OpenAPI 3 document of the REST API (GET /api/openapi.json).
std::string OpenApiDocument(const std::string& version);

}  // namespace ttv
