// The /status heartbeat of `ttvision serve`: a PipelineStatus every `interval_s` (and at once
// when woken: the calibration service wakes it when a session starts or ends), the server_info that new
// clients get first (renewed when the rig changes), and GET /api/status.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "net/router.h"

namespace ttvision::v1 {
class Envelope;
class PipelineStatus;
}  // namespace ttvision::v1

namespace ttv {

class LivePipeline;
namespace net {
class Hub;
struct NetCounters;
}

struct StatusSources {
  // What the server does now: SERVER_ACTIVITY_* (ttvision::v1::ServerActivity) and a detail.
  std::function<int(std::string* detail)> activity;
  std::function<std::string()> calibration_id;
  // Whether a recording runs, and its write rate.
  std::function<bool(double* write_rate_bps)> recording;
  // The network side's counters; false while the server is not listening yet.
  std::function<bool(net::NetCounters* counters)> network;
  // Each status envelope after it is published (the running recording stores it).
  std::function<void(std::shared_ptr<const ttvision::v1::Envelope>)> on_status;
};

class StatusPublisher {
 public:
  StatusPublisher(LivePipeline* live, net::Hub* hub, StatusSources sources, double interval_s,
                  int64_t start_ns);
  ~StatusPublisher();

  void AddRoutes(net::Router* router);
  ttvision::v1::PipelineStatus Build() const;
  // Publishes a status now (an activity changed).
  void Wake();
  void Stop();

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace ttv
