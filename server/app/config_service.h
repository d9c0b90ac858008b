// The configuration routes of `ttvision serve`: GET /api/config (the effective configuration),
// PATCH /api/config (live settings, taken over by the running stages without a rebuild: tracks
// are kept), GET /api/rig and POST /api/sim/scenario.
#pragma once

#include <functional>
#include <memory>
#include <string>

#include "app/app_config.h"
#include "core/status.h"
#include "net/router.h"

namespace ttv {

class LivePipeline;

class ConfigService {
 public:
  // `calibration_id`: the id of the calibration in use, for GET /api/rig.
  ConfigService(const AppConfig& config, LivePipeline* live, std::function<std::string()> calibration_id);
  ~ConfigService();

  void AddRoutes(net::Router* router);
  AppConfig config() const;

  // A PATCH body applied (or refused with the reason): the JSON answer's status and body. Public
  // for the tests.
  net::HttpResponse Patch(const std::string& body);

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

// The dotted keys PATCH /api/config may change while serving.
const std::vector<std::string>& LiveConfigKeys();

}  // namespace ttv
