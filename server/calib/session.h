// A calibration session of `ttvision serve` (POST /api/calibration): it watches the live frame
// sets, keeps a view whenever the board is found, held still and in a pose not yet seen (or
// on request), reports its progress, and solves: intrinsics per camera, extrinsics of all
// cameras jointly, the table registration from the board laid flat at known places, or all.
//
// Steps. Mode intrinsics has one step (the board in front of each camera in turn), extrinsics
// one (the board where several cameras see it at once), table one (the board flat at each
// placement in turn); full runs the three in that order, moving on when a step has what it
// needs. The current step is in the progress; a simulated rig shows the matching scene.
//
// Threads: Offer() is called from the pipeline's thread and never blocks; detection and solves
// run on the session's own worker thread, which takes the newest frame set and skips the rest.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "calib/board.h"
#include "calib/calibration.h"
#include "capture/frame_source.h"
#include "core/rig.h"
#include "core/status.h"

namespace ttv::calib {

enum class SessionMode { kIntrinsics, kExtrinsics, kTable, kFull };
enum class SessionStep { kIntrinsics, kExtrinsics, kTable, kDone };
enum class SessionState { kCollecting, kSolving, kSolved, kApplied, kFailed, kCancelled };

std::string_view SessionModeName(SessionMode mode);     // "intrinsics" | ... | "full"
std::string_view SessionStepName(SessionStep step);     // "intrinsics" | ... | "done"
std::string_view SessionStateName(SessionState state);  // "collecting" | ... | "cancelled"
bool ParseSessionMode(std::string_view text, SessionMode* mode);

struct SessionOptions {
  SessionMode mode = SessionMode::kFull;
  BoardSpec board = SimCheckerboard();
  std::vector<std::string> cameras;  // rig camera names; empty: every camera
  bool auto_capture = true;          // keep views by themselves (else only on Capture())
  int intrinsics_views = 12;         // per camera, before the intrinsics step is complete
  double intrinsics_coverage = 0.5;  // fraction of the image's 8x8 cells with a corner
  int extrinsics_views = 10;         // board poses seen by two or more cameras
  int table_views = 3;               // frame sets per placement
  std::vector<TablePlacement> placements = DefaultTablePlacements();
  double still_px = 0.8;             // mean corner motion between two looks, for "held still"
  double new_pose_px = 0.06;         // a view must differ from every kept one by this fraction
                                     // of the image width (mean corner distance)
  double max_rms_px = 1.0;           // a solution with a larger RMS is refused
  double time_limit_s = 600.0;       // a live session still collecting after this long fails
  BoardDetectorOptions detector;
  IntrinsicsOptions intrinsics;
  BundleOptions bundle;
  Status Check() const;
};

struct CameraProgress {
  std::string name;
  int views = 0;             // kept views (all steps)
  int views_rejected = 0;    // by the solve, or found but not kept (moving)
  double coverage = 0.0;     // 0..1, intrinsics step
  double rms_px = 0.0;       // latest solve (intrinsics step: a quick per-camera solve)
  bool board_visible = false;
};

struct SessionProgress {
  std::string id;
  SessionMode mode = SessionMode::kFull;
  SessionState state = SessionState::kCollecting;
  SessionStep step = SessionStep::kIntrinsics;
  std::vector<CameraProgress> cameras;
  int extrinsics_views = 0;          // board poses seen by two or more cameras
  std::vector<int> placement_views;  // per placement
  double rms_px = 0.0;
  std::string message;               // what to do next, or why it failed
  uint64_t frame_sets_seen = 0;
  uint64_t frame_sets_examined = 0;  // the worker looked at them (the rest were skipped)
};

// The quality report of a solve, as JSON text (per camera, pairs, views, rejected with reason).
struct SessionSolution {
  Rig rig;                   // the calibrated rig (cameras not in the session unchanged)
  double rms_px = 0.0;
  std::string report_json;
};

class CalibrationSession {
 public:
  // `rig`: the calibration in use (names, image sizes, pixel formats, starting intrinsics).
  static Result<std::unique_ptr<CalibrationSession>> Create(std::string id, const SessionOptions& options,
                                                            const Rig& rig);
  ~CalibrationSession();

  const std::string& id() const { return id_; }
  const SessionOptions& options() const { return options_; }

  // A live frame set (images in rig camera order). Never blocks; skipped while the worker is
  // busy or the session is not collecting.
  void Offer(const SourceFrameSet& set);
  // Keeps the views of the next frame set in which the board is found (held still or not).
  // Waits up to timeout_s; answers with the cameras that got a view, or why none did.
  Result<std::vector<std::string>> Capture(double timeout_s);
  // Starts the solve on the worker (state solving, then solved or failed).
  Status Solve();
  // Marks the solution applied (the server wrote it and switched the pipeline to it).
  Status MarkApplied();
  void Cancel();
  // Ends a session that is still collecting as failed, with the reason (e.g. its time limit).
  void Fail(const std::string& reason);

  SessionProgress progress() const;
  // The solution, once solved (kFailedPrecondition before).
  Result<SessionSolution> solution() const;
  // Called from the worker whenever the progress changes (views, step, state).
  void SetListener(std::function<void(const SessionProgress&)> listener);

  struct Impl;

 private:
  CalibrationSession(std::string id, const SessionOptions& options, std::unique_ptr<Impl> impl);
  std::string id_;
  SessionOptions options_;
  std::unique_ptr<Impl> impl_;
};

// The offline counterpart (ttvision calibrate): views from image sets, then the same solve.
// `views` as the session keeps them; `steps` says which solves run.
Result<SessionSolution> SolveViews(const SessionOptions& options, const Rig& rig,
                                   const std::vector<View>& views);

}  // namespace ttv::calib
