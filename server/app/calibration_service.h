// The calibration part of `ttvision serve`: sessions over REST (POST /api/calibration, capture,
// solve, apply, rollback, cancel), their progress on the /calibration topic, the calibration
// file (written atomically, the previous one kept) and the live pipeline's switch to it. With
// the simulated rig, a session shows the calibration board scene of its step and the rally
// (the configured scenario) again when it ends.
#pragma once

#include <functional>
#include <memory>
#include <optional>
#include <string>

#include "app/app_config.h"
#include "core/rig.h"
#include "core/status.h"
#include "net/router.h"

namespace ttvision::v1 {
class Envelope;
}

namespace ttv {

class LivePipeline;

class CalibrationService {
 public:
  using PublishFn = std::function<void(std::shared_ptr<const ttvision::v1::Envelope>)>;

  // The calibration file's rig when the file exists (nullopt when not); an unreadable file is an
  // error naming it.
  static Result<std::optional<Rig>> LoadInUse(const CalibrationConfig& config);

  CalibrationService(const AppConfig& config, LivePipeline* live, PublishFn publish);
  ~CalibrationService();

  // The routes under /api/calibration.
  void AddRoutes(net::Router* router);
  // The id of the calibration in use ("" when the source's own).
  std::string calibration_id() const;
  // Ends a running session (server shutdown).
  void Stop();

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace ttv
