// The recorder the server runs for POST /api/recordings: one MCAP file per recording
// (CONTRACTS.md "Recordings"): one channel per topic carrying its payload message type (not the
// Envelope), log_time = receipt, publish_time = the payload's timestamp_ns; every processed frame
// set as a ttvision.v1.FrameSetRecord on /frame_sets; optionally camera images (previews as the
// stream sends them, or lossless RAW frames that `ttvision serve` can replay); the rig as the
// attachment "rig.yaml" and the recording's facts as the metadata record "recording"; unless
// asked not to, Foxglove's channels beside ours (foxglove/foxglove.h), so that the file opens in
// Foxglove's 3D panel: the scene from each ball, prediction, racket and bounce message, the rig's
// /tf, calibrations and table about once a second, previews as CompressedImage.
//
// Threads: Write and WriteFrameSet come from the pipeline thread and never block on the disk:
// they queue (images by reference, no copy) for a writer thread that serialises, compresses and
// writes. The queue is bounded in bytes: an image that would overflow it is dropped and counted,
// and the status says the recording cannot keep up; stream messages and frame-set records are
// never dropped. A write error (disk full) puts the recorder in the failed state with the error;
// later writes are ignored and the process keeps running. stats() may be called from any thread.
#pragma once

#include <cstdint>
#include <memory>
#include <opencv2/core/mat.hpp>
#include <string>
#include <string_view>
#include <vector>

#include "core/rig.h"
#include "core/status.h"
#include "record/mcap_writer.h"

namespace ttvision::v1 {
class Envelope;
class RecordingStatus;
}  // namespace ttvision::v1

namespace ttv {

enum class RecordImages {
  kNone,      // no images
  kPreview,   // the stream's /<camera>/image previews (JPEG), at image_rate_hz
  kLossless,  // every chosen camera's full frame, uncompressed pixels (zstd in the chunks)
};
std::string_view RecordImagesName(RecordImages images);  // "none" | "preview" | "lossless"
bool ParseRecordImages(std::string_view text, RecordImages* images);

struct RecordingRequest {
  RecordImages images = RecordImages::kNone;
  std::vector<std::string> cameras;  // whose images to record; empty: all rig cameras
  // Images per second and camera. Lossless: 0 = every frame set; preview: 0 = 5 Hz.
  double image_rate_hz = 0.0;
  // Also Foxglove's channels (foxglove/foxglove.h): the 3D scene, /tf and each camera's
  // calibration, and with previews /<camera>/image/compressed.
  bool foxglove = true;

  Status Check() const;
};

// kStopping: stop asked for, the writer finishing the file; kRecovered: a file never closed (a
// killed server), readable up to its last chunk.
enum class RecorderState { kRecording, kStopped, kFailed, kStopping, kRecovered };
// "recording" | "stopped" | "failed" | "stopping" | "recovered"
std::string_view RecorderStateName(RecorderState state);

struct RecorderStats {
  std::string id;
  std::string path;
  RecorderState state = RecorderState::kRecording;
  int64_t start_ns = 0;   // host realtime, ns since the Unix epoch
  int64_t stop_ns = 0;    // 0 while recording
  uint64_t bytes = 0;     // in the file so far
  uint64_t messages = 0;  // written to the file (images and frame-set records included)
  uint64_t images = 0;
  uint64_t images_dropped = 0;
  double write_rate_bps = 0.0;  // bytes per second over the last second
  std::string message;          // why it failed, or that it cannot keep up
  RecordImages images_mode = RecordImages::kNone;
  std::vector<std::string> cameras;  // whose images are recorded
};

// Fills the /recording message (and GET /api/recordings) from the stats.
void FillRecordingStatus(const RecorderStats& stats, ttvision::v1::RecordingStatus* status);

// What a recording file on disk holds (for listing finished recordings): its "recording" and
// "recording_end" metadata and statistics. state: kStopped when the file is complete, kRecovered
// when it was never closed (a killed server; `message` says where it ends). The stats' rate is 0.
Result<RecorderStats> ReadRecordingStats(const std::string& path);

class Recorder {
 public:
  // Creates dir/<id>.mcap (dir is created when missing; an existing file is not overwritten) and
  // writes the rig as the attachment "rig.yaml" (core/rig.h FormatRig) and the metadata record
  // "recording" (id, server version, start time, cameras, roles, pixel formats, frame rate,
  // image mode, image cameras and rate). Errors name the file or the request field.
  static Result<std::unique_ptr<Recorder>> Start(const std::string& dir,
                                                 const std::string& id,
                                                 const RecordingRequest& request,
                                                 const Rig& rig,
                                                 const McapWriterOptions& options = {},
                                                 size_t max_queue_bytes = size_t{256} << 20);
  // Stops (as Stop) if still recording.
  ~Recorder();
  Recorder(const Recorder&) = delete;
  Recorder& operator=(const Recorder&) = delete;

  // A stream message (any Envelope payload) on its topic (msg/json.h TopicOf), logged now.
  // Image previews are kept only in preview mode, for the chosen cameras, at image_rate_hz.
  void Write(std::shared_ptr<const ttvision::v1::Envelope> envelope);
  // A processed frame set, in processing order: a FrameSetRecord on /frame_sets and, in lossless
  // mode, the chosen cameras' images (one per rig camera, empty where none; CV_8UC3 or CV_8UC1)
  // as RAW CameraImages on /<camera>/image, at image_rate_hz by received_ns.
  void WriteFrameSet(uint64_t frame,
                     const std::vector<cv::Mat>& images,
                     const std::vector<int64_t>& timestamps_ns,
                     int64_t received_ns);

  // Writes what is queued, then the metadata record "recording_end", the summary and the footer,
  // and closes the file. Returns the recording's error, if it failed. Idempotent.
  Status Stop();

  RecorderStats stats() const;
  const std::string& id() const;
  const std::string& path() const;
  const RecordingRequest& request() const;
  // True in preview mode: the stream's /<camera>/image previews are wanted.
  bool wants_previews() const { return request().images == RecordImages::kPreview; }

 private:
  struct Impl;
  explicit Recorder(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace ttv
