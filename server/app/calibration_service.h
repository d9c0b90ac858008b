// The calibration part of `ttvision serve`: sessions over REST (POST /api/calibration, capture,
// solve, apply, rollback, cancel), their progress on the /calibration topic, the calibrations
// applied (app/calibration_slots.h: crash-safe, the previous one kept) and the live pipeline's
// switch to them. Nothing here blocks the network thread: capture answers 202 and reports on
// /calibration, the slow routes run on the router's workers, scene switches return at once.
// With the simulated rig, a session shows the calibration board scene of its step and the
// configured scenario again when it ends (also when it fails or runs out of time).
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

  // `on_activity`: called when a session starts or ends (the status publisher says so at once).
  CalibrationService(const AppConfig& config, LivePipeline* live, PublishFn publish,
                     std::function<void()> on_activity = nullptr);
  ~CalibrationService();

  // The routes under /api/calibration.
  void AddRoutes(net::Router* router);
  // The id of the calibration in use ("" when the source's own).
  std::string calibration_id() const;
  // SERVER_ACTIVITY_CALIBRATING (with the session id and step in `detail`) while a session
  // collects or solves, else SERVER_ACTIVITY_SERVING.
  int Activity(std::string* detail) const;
  // Ends a running session (server shutdown).
  void Stop();

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace ttv
