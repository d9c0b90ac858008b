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

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace ttv
