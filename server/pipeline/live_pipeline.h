// The live pipeline of `ttvision serve`: a capture thread reads frame sets from a FrameSource
// into a bounded queue; a processing thread runs the Pipeline on them (cameras detected in
// parallel inside it) and publishes each result's Envelopes, with JPEG camera previews at a
// reduced rate and size. When processing falls behind a live source, the capture thread drops
// whole frame sets (the oldest queued) and counts them, so latency never grows; a file source
// read with realtime = false is blocked instead, so nothing is dropped.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "capture/frame_source.h"
#include "core/status.h"
#include "pipeline/pipeline.h"

namespace ttvision::v1 {
class Envelope;
}

namespace ttv {

// Where the live pipeline's messages go. No Beast here: the network hub implements it.
class Publisher {
 public:
  virtual ~Publisher() = default;
  // Called from the pipeline's thread; must not block. The envelope's seq is left 0.
  virtual void Publish(std::shared_ptr<const ttvision::v1::Envelope> envelope) = 0;
  // Whether anyone listens to a topic ("preview"), so that unwanted work is skipped.
  virtual bool Wants(std::string_view topic) const = 0;
};

// Where a recording's frame sets and messages go (the app adapts record/recorder.h to it).
class RecordingSink {
 public:
  virtual ~RecordingSink() = default;
  // Each processed frame set, in processing order, before its messages. Must not block.
  virtual void WriteFrameSet(uint64_t frame, const std::vector<cv::Mat>& images,
                             const std::vector<int64_t>& timestamps_ns, int64_t received_ns) = 0;
  // Every message, observations and previews included. Must not block.
  virtual void Write(std::shared_ptr<const ttvision::v1::Envelope> envelope) = 0;
  virtual bool wants_previews() const = 0;
};

struct LivePipelineOptions {
  int queue_frame_sets = 2;     // frame sets waiting for processing; more are dropped (live)
  double preview_rate_hz = 5.0; // camera previews (topic "preview"), per camera
  int preview_width = 320;      // pixels
  int preview_quality = 70;     // JPEG quality
  int latency_window = 2048;    // samples behind the p50 / p99 figures
  // The capture and processing threads' nice level: ahead of the network threads (lowering it
  // needs root or CAP_SYS_NICE; where not permitted it stays as it is).
  int nice = -5;
  // The cameras' clocks count as in sync while the 99th percentile of the spread of a frame
  // set's end-of-exposure times (newest - oldest) stays at or below this, s.
  double max_sync_spread_s = 0.001;

  Status Check() const;
};

// Percentiles over the latest samples, seconds.
struct LatencyFigures {
  double p50_s = 0.0;
  double p99_s = 0.0;
};

// One camera's clock against the others' (LiveStats::sync).
struct CameraSync {
  // |its end of exposure - the frame set's mean over the cameras|, over the latest sets, s.
  LatencyFigures offset;
  // RMS of its stamps about a regular frame clock (ball/frame_clock.h), s: jitter of the
  // camera's (or the host's) timestamping.
  double jitter_s = 0.0;
};

struct LiveStats {
  double uptime_s = 0.0;
  double fps = 0.0;                  // frame sets processed over the last second
  uint64_t frame_sets_read = 0;      // from the source
  uint64_t frame_sets_processed = 0;
  uint64_t frame_sets_dropped = 0;   // dropped because processing fell behind
  uint64_t frame_sets_failed = 0;    // the pipeline refused (wrong image size or format)
  LatencyFigures latency;            // newest end of exposure of a set to its publication
  LatencyFigures capture_latency;    // newest end of exposure to entering the pipeline
  LatencyFigures processing;         // Pipeline::Process and message building
  bool source_ended = false;
  // Per rig camera: what the motion method learnt of the ball (absent: another method, or the
  // camera sees no ball).
  std::vector<std::optional<ball::LearntAppearance>> learnt;
  // Per rig camera: what the racket detector learnt of the rubber's colour (racket cameras).
  std::vector<std::optional<racket::LearntRubberColour>> rubber;
  std::optional<racket::LearntRacketShape> racket_shape;  // racket rigs
  // Clock-sync health: per rig camera, and the spread (newest - oldest end of exposure) of the
  // latest frame sets with two or more images; in_sync against max_sync_spread_s.
  std::vector<CameraSync> sync;
  LatencyFigures sync_spread;
  bool clocks_in_sync = true;
};

// The source's rig with the camera models (intrinsics, distortion, cam_from_table) of the
// calibration's cameras of the same name; roles, pixel formats and sources stay the source's.
// Fails when a camera's image size differs or the calibration names none of the cameras.
Result<Rig> MergeCalibration(const Rig& source_rig, const Rig& calibration);

class LivePipeline {
 public:
  // Starts the threads. The pipeline is built for the source's rig (rebuilt when the rig
  // changes, e.g. a new simulated scenario).
  // `calibration`, when given, replaces the source's camera models (see MergeCalibration).
  static Result<std::unique_ptr<LivePipeline>> Start(const LivePipelineOptions& options,
                                                     const PipelineOptions& pipeline,
                                                     std::unique_ptr<FrameSource> source,
                                                     Publisher* publisher,
                                                     std::optional<Rig> calibration = std::nullopt);
  ~LivePipeline();

  void Stop();
  LiveStats stats() const;
  FrameSource& source() { return *source_; }
  PipelineOptions pipeline_options() const;
  // New pipeline options: a new pipeline is built with them here, on the caller's thread, and
  // takes over at the next frame set (tracks and background models restart). Checked here.
  Status Reconfigure(const PipelineOptions& options);
  // The live options of `options` (CopyLiveOptions: thresholds, the hitting plane, ...) for the
  // running stages, taken over at the next frame set without a rebuild: tracks, background
  // models and learnt values are kept. Checked here.
  Status UpdateLive(const PipelineOptions& options);
  // Every processed frame set and published message also goes to the recorder (nullptr: none).
  // restart_pipeline: the pipeline starts afresh at the first frame set recorded, so that a
  // replay of a lossless recording (which starts afresh too) gives exactly the same results.
  void SetRecorder(std::shared_ptr<RecordingSink> recorder, bool restart_pipeline = false);
  // The rig the pipeline runs on: the source's, with the calibration in use.
  Rig rig() const;
  // A new calibration (nullopt: the source's own): checked and built here, taken over at the
  // next frame set without stopping (tracks restart). Errors leave the one in use untouched.
  Status SetCalibration(std::optional<Rig> calibration);
  // Called with every frame set the pipeline takes, on its thread, before processing; must not
  // block (a calibration session). Empty: none.
  void SetFrameTap(std::function<void(const SourceFrameSet&)> tap);

 private:
  struct Impl;
  explicit LivePipeline(std::unique_ptr<Impl> impl, std::unique_ptr<FrameSource> source);
  std::unique_ptr<Impl> impl_;
  std::unique_ptr<FrameSource> source_;
};

}  // namespace ttv
