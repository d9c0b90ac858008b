// Frame sources: where `ttvision serve` gets its frame sets. The simulated rig, Aravis cameras
// (GigE Vision / USB3 Vision), datasets, videos, image folders and MCAP recordings are
// interchangeable behind FrameSource::Create. A source hands out whole frame sets, one image per
// rig camera (empty where that camera had none), each stamped with the end of its exposure on the
// host's realtime clock (CONTRACTS.md "Time").
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "core/enum_names.h"
#include "core/rig.h"
#include "core/status.h"

namespace ttv {

enum class SourceType { kSim, kDataset, kAravis, kVideo, kImages, kReplay };
inline constexpr auto kSourceTypes = MakeEnumNames<SourceType>(
    {{SourceType::kSim, "sim"}, {SourceType::kDataset, "dataset"}, {SourceType::kAravis, "aravis"},
     {SourceType::kVideo, "video"}, {SourceType::kImages, "images"}, {SourceType::kReplay, "replay"}});
std::string_view SourceTypeName(SourceType type);

// One Aravis camera of the rig (source type aravis).
struct AravisCameraOptions {
  std::string name;        // the rig camera (rig.yaml) this device feeds
  std::string address;     // GigE Vision: the camera's IP address; or
  std::string serial;      //   its serial number; or
  std::string device_id;   //   Aravis's device id ("Vendor-Model-Serial")
  std::string pixel_format;  // GenICam name: Mono8, BayerRG8, RGB8Packed, BGR8; empty: as set
  double exposure_s = 0.0;   // 0: as set on the camera
  double gain_db = -1.0;     // < 0: as set
  double frame_rate = 0.0;   // 0: the rig's frame rate
  std::string trigger = "free";  // free (free-running) | software | line0 (hardware)
  int packet_size = 8000;    // GigE Vision stream packet size, bytes (jumbo frames)
  int buffers = 32;          // stream buffers
  int roi_x = 0;             // sensor region of interest; width/height 0: the full sensor
  int roi_y = 0;
  int roi_width = 0;
  int roi_height = 0;
  int binning = 1;           // horizontal and vertical binning

  Status Check() const;
};

struct SourceOptions {
  SourceType type = SourceType::kSim;
  std::string scenario = "rally";  // simulated rig: scenario name or file
  std::string rig = "corners4";    // simulated rig preset, or a rig.yaml (aravis, video, images)
  std::string path;                // dataset folder, video, image folder or recording
  int64_t seed = 1;                // simulator seed
  // Simulated rig image size. 480x384 keeps the live simulator at about 17 % of two cores at
  // 150 fps (~1.2 ms per 4-camera frame set), leaving the rest to the pipeline.
  int image_width = 480;
  int image_height = 384;
  double frame_rate = 0.0;         // simulated rig: 0 keeps the scenario's (150 Hz)
  // File sources (dataset, video, images, replay): true paces them at their frame rate and
  // stamps them on the host clock as if live; false hands frame sets out as fast as they are
  // taken, with their recorded timestamps (nothing is ever dropped then).
  bool realtime = true;
  bool loop = true;                // file sources start again at their end
  std::vector<AravisCameraOptions> cameras;  // type aravis

  Status Check() const;
};

enum class CameraState { kStarting, kStreaming, kStalled, kDisconnected, kError };
std::string_view CameraStateName(CameraState state);

// One camera's health, for /api/status and the /status topic.
struct CameraHealth {
  std::string name;
  CameraState state = CameraState::kStarting;
  double fps = 0.0;                // over the last second
  uint64_t frames = 0;             // received since start
  uint64_t frames_dropped = 0;     // lost by the camera or the transport
  uint64_t frames_incomplete = 0;  // of those: arrived but unusable (missing packets, cut short)
  int64_t last_timestamp_ns = -1;  // end of exposure of the newest frame
  std::string message;             // detail for stalled, disconnected, error
  double exposure_s = 0.0;
  double gain_db = 0.0;
};

struct SourceFrameSet {
  uint64_t frame = 0;                  // the source's frame-set sequence, from 0
  std::vector<cv::Mat> images;         // per rig camera; empty where it had no image
  std::vector<int64_t> timestamps_ns;  // per rig camera, end of exposure; -1 where no image
  int64_t received_ns = 0;             // host realtime when the set was complete
};

// Adds `shift_ns` to every timestamp that is not -1 (onto another clock, a loop, the host).
inline void ShiftTimestamps(std::vector<int64_t>* timestamps_ns, int64_t shift_ns) {
  for (int64_t& t : *timestamps_ns) {
    if (t >= 0) t += shift_ns;
  }
}

// Camera settings that may change while streaming (PATCH /api/config).
struct CameraControl {
  std::optional<double> exposure_s;
  std::optional<double> gain_db;
};

// The simulated rig's calibration board scene for one step of a live calibration session
// (sim/scene.h's calibration_board options).
struct CalibrationSceneRequest {
  std::string step = "intrinsics";  // intrinsics | extrinsics | table
  bool charuco = false;
  // A checkerboard's squares (0: the renderer's 10x7 of 60 mm).
  int board_columns = 0, board_rows = 0;
  double board_square_m = 0.0;
  std::vector<std::string> cameras;  // empty: all
  int intrinsics_views = 14;         // poses per camera
  int extrinsics_views = 24;
  double hold_s = 0.8;               // each pose held still this long
  struct Placement {
    double x_m = 0.0, y_m = 0.0, yaw_deg = 0.0;
  };
  std::vector<Placement> placements;
  double board_thickness_m = 0.003;
  int64_t seed = 1;
};

class FrameSource {
 public:
  enum class Next { kFrameSet, kTimeout, kEnd };

  // Opens the source (cameras connect in the background: a camera that is not there yet shows
  // as disconnected and is retried). Errors name the option or file that is wrong.
  static Result<std::unique_ptr<FrameSource>> Create(const SourceOptions& options);
  virtual ~FrameSource() = default;

  virtual SourceType type() const = 0;
  // The rig now streaming (the simulator's changes with its scenario).
  virtual Rig rig() const = 0;
  // Waits up to timeout_ns for the next frame set. kEnd: a file source without loop is done.
  virtual Next Read(int64_t timeout_ns, SourceFrameSet* out) = 0;
  virtual std::vector<CameraHealth> Health() const = 0;
  // False for file sources read with realtime = false: the reader may block the source instead
  // of dropping frame sets.
  virtual bool live() const = 0;

  // Live camera settings. Sources without them answer kFailedPrecondition with the reason.
  virtual Status SetControl(const std::string& camera, const CameraControl& control);
  // The simulated rig only: switch to another scenario (name or file) and seed. Returns at once
  // (the scene is built in the background and plays from the next frame set after).
  virtual Status SwitchScenario(const std::string& scenario, int64_t seed);
  // The simulated rig only: show the calibration board scene of a session's step (typed
  // options, no scenario file), the same way.
  virtual Status ShowCalibrationScene(const CalibrationSceneRequest& request);
  // A fault drill (the simulated rig only; others: kFailedPrecondition): camera `camera` delivers
  // no frames for `seconds` from now, shows DISCONNECTED after the usual delay, then streams again.
  virtual Status SimulateOutage(const std::string& camera, double seconds);
  // Stops capture threads; Read returns kEnd afterwards. Called by the destructor too.
  virtual void Stop() {}
};

}  // namespace ttv
