// Recordings of `ttvision serve`: POST /api/recordings (start), .../{id}/stop, GET the list and
// a file, DELETE. At most one runs. Stopping never blocks the stream or the network thread: the
// pipeline lets go of the recorder at once and a finisher thread closes the file; the stop
// answers 200 with the final state when that takes less than `stop_wait_s`, else 202
// (state stopping) and the final state follows on /recording. Finished recordings keep their
// metadata across restarts (it is in the file); one cut short by a crash is listed recovered.
#pragma once

#include <functional>
#include <memory>
#include <string>

#include "core/status.h"
#include "net/router.h"

namespace ttvision::v1 {
class Envelope;
}

namespace ttv {

class LivePipeline;

struct RecordingServiceOptions {
  std::string dir = "recordings";
  double stop_wait_s = 0.2;  // a stop waits this long for the file to close before answering 202
};

class RecordingService {
 public:
  using PublishFn = std::function<void(std::shared_ptr<const ttvision::v1::Envelope>)>;

  RecordingService(const RecordingServiceOptions& options, LivePipeline* live, PublishFn publish);
  ~RecordingService();

  void AddRoutes(net::Router* router);
  // The status loop's once-a-second call: writes `status` into the running recording, publishes
  // its state, and ends it when it failed.
  void Tick(std::shared_ptr<const ttvision::v1::Envelope> status);
  // Whether one runs, and its write rate (bytes per second).
  bool running(double* write_rate_bps) const;
  // Finalises a running recording and waits for every finisher (server shutdown).
  void Stop();

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

// Recording ids: letters, digits, '-' and '_', 1 to 64 characters.
bool ValidRecordingId(const std::string& id);

}  // namespace ttv
