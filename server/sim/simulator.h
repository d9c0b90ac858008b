// The simulated rig end to end: a scenario (config/scenarios/*.yaml) -> a Scene, a preset rig,
// one CameraRenderer per camera, per-camera timestamps (offsets, jitter, drops), and per frame
// the images plus the truth.jsonl line. Writes CONTRACTS datasets; the server's live source
// uses the same class.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "core/rig.h"
#include "sim/renderer.h"
#include "sim/rig_presets.h"
#include "sim/scene.h"

namespace ttv::sim {

struct SimulatorOptions {
  std::string name = "rally";     // scenario name, for messages
  SceneOptions scene;
  RigPresetOptions rig;
  RenderOptions render;
  double time_offset_max_s = 0.0;       // each camera's clock offset, uniform in [0, max]
  std::vector<double> time_offsets_s;   // or each camera's offset given (cam0 first), seconds
  double timestamp_jitter_s = 20e-6;    // per-frame trigger jitter (sigma)
  double drop_probability = 0.0;        // chance that a camera drops a frame
  int64_t start_time_ns = 1'750'000'000'000'000'000;  // epoch of scene time 0 (fixed: same
                                                      // seed, same dataset)
  Status Check() const;
};

// Reads a scenario: `name_or_file` is a YAML file path, or a name looked up as
// `<scenarios_dir>/<name>.yaml`. Errors are one line naming the file, key and reason.
Result<SimulatorOptions> LoadScenario(const std::string& name_or_file,
                                      const std::string& scenarios_dir = "config/scenarios");

// Whether frames rendered in memory (the live source, `process --scenario`) are the dataset's
// frames: not for H.264, whose encoder needs the whole stream (an error says so).
Status CheckRenderableInMemory(const SimulatorOptions& options);

struct FrameSet {
  uint64_t frame = 0;
  std::vector<cv::Mat> images;         // per camera; empty where the camera dropped the frame
  std::vector<int64_t> timestamps_ns;  // end of exposure per camera; -1 where dropped
};

class Simulator {
 public:
  static Result<std::unique_ptr<Simulator>> Create(const SimulatorOptions& options);

  const Rig& rig() const { return rig_; }
  const Scene& scene() const { return *scene_; }
  const SimulatorOptions& options() const { return options_; }
  uint64_t num_frames() const { return num_frames_; }

  // Deterministic: the same frame index gives the same images and timestamps.
  FrameSet Render(uint64_t frame) const;
  // The same into `set`, reusing its image buffers (a live source recycles them).
  void Render(uint64_t frame, FrameSet* set) const;
  // The truth.jsonl line of a frame (no newline), at cam0's timestamp.
  std::string TruthJson(uint64_t frame) const;
  // The labels_2d.csv rows of a frame, one per camera that has an image (each ends in a
  // newline): the real-video labels' format, `sim,<camera>/NNNNNN.png,visible,u,v,radius_px`,
  // with the ball's centre at mid-exposure (the middle of its streak) projected through the
  // camera's model; visible 1 seen, 0 no ball in the image, -1 not scored: hidden (table, net,
  // racket, player) or not in play (slower than 1.5 m/s: a dead ball dribbling or rolling).
  std::string Labels2dCsv(uint64_t frame) const;
  // End of exposure of `camera`'s frame, scene seconds; nullopt when dropped.
  std::optional<double> ExposureEnd(size_t camera, uint64_t frame) const;

 private:
  Simulator() = default;
  SimulatorOptions options_;
  Rig rig_;
  std::unique_ptr<Scene> scene_;
  std::vector<std::unique_ptr<CameraRenderer>> renderers_;
  std::vector<double> offsets_s_;
  uint64_t num_frames_ = 0;
};

// Writes a calibration_board scene's plan: header `start_s,end_s,step,camera,placement`, one row
// per held-still interval (Scene::calibration_plan()); times in seconds on the frames' clock
// (frames.csv's timestamp_ns / 1e9, nine decimals); `step` intrinsics | extrinsics | table;
// `camera` the camera's name on intrinsics rows, else empty; `placement` the index into
// table_placements on table rows, else -1. What the operator knew, not the board's pose.
Status WriteCalibrationPlan(const Simulator& simulator, const std::string& path);

// Writes a dataset (rig.yaml, <camera>/NNNNNN.png or <camera>.mkv, frames.csv, truth.jsonl,
// labels_2d.csv) into `out_dir`,
// via a temporary folder renamed at the end: no half-written dataset is left behind.
// `progress(done, total)` is called after each frame. Without `images`, only rig.yaml,
// frames.csv and truth.jsonl are written (nothing is rendered): the truth for scoring
// `ttvision process --scenario`, which renders the same frames in memory. A calibration_board
// scenario adds calibration_plan.csv.
Status WriteDataset(const Simulator& simulator, const std::string& out_dir,
                    const std::function<void(uint64_t, uint64_t)>& progress = {},
                    bool images = true);

}  // namespace ttv::sim
