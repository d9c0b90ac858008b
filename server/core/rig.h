// The rig: cameras, their calibration and roles, and the frame rate, as stored in a dataset's
// rig.yaml (OpenCV FileStorage YAML, CONTRACTS.md). Also imports OpenCV's stereo_calib sample
// output and exports a camera as a ROS camera_info YAML.
#pragma once

#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "core/camera.h"
#include "core/status.h"

namespace ttv {

enum class CameraRole { kBall, kRacket, kBoth };
enum class PixelFormat { kBgr8, kMono8, kBayerRg8 };

std::string_view CameraRoleName(CameraRole role);          // "ball" | "racket" | "both"
std::string_view PixelFormatName(PixelFormat format);      // "bgr8" | "mono8" | "bayer_rg8"
bool ParseCameraRole(std::string_view text, CameraRole* role);
bool ParsePixelFormat(std::string_view text, PixelFormat* format);

struct RigCamera {
  CameraModel model;                 // name, size, intrinsics, distortion, cam_from_table
  CameraRole role = CameraRole::kBoth;
  std::string source;                // e.g. "cam0/%06d.png" or "cam0.mkv"; may be empty
  double exposure_s = 0.004;         // seconds
  PixelFormat pixel_format = PixelFormat::kBgr8;

  bool SeesBall() const { return role != CameraRole::kRacket; }
  bool SeesRacket() const { return role != CameraRole::kBall; }
};

struct Rig {
  double frame_rate = 150.0;  // frames per second (nominal; cameras need not be in sync)
  std::vector<RigCamera> cameras;

  // Empty-safe lookup; nullptr if no camera has that name.
  const RigCamera* Find(std::string_view name) const;
  // Names unique and non-empty, sizes and focal lengths positive, rotations orthonormal.
  Status Check() const;
};

// Reads rig.yaml. Errors name the file, the camera and the key.
Result<Rig> ReadRig(const std::string& path);
// Parses rig YAML text; `name` stands for the file in error messages.
Result<Rig> ParseRig(const std::string& yaml_text, const std::string& name = "rig.yaml");
// Writes rig.yaml atomically (temporary file, then rename): no half-written file on failure.
Status WriteRig(const Rig& rig, const std::string& path);
// The YAML text WriteRig writes.
std::string FormatRig(const Rig& rig);

// OpenCV's samples/cpp/stereo_calib.cpp writes intrinsics.yml (M1, D1, M2, D2) and
// extrinsics.yml (R, T: X_cam2 = R X_cam1 + T, in the unit of its square size, and R1, R2,
// P1, P2, Q which are not needed here).
struct StereoCalibImportOptions {
  int image_width = 0;   // pixels; the sample's files do not record the image size
  int image_height = 0;
  std::string name1 = "cam0";
  std::string name2 = "cam1";
  double metres_per_unit = 1.0;  // the square size's unit in metres (e.g. 0.001 for mm)
  double frame_rate = 150.0;
  // The sample calibrates with CALIB_RATIONAL_MODEL; such a D is refitted with k1 k2 p1 p2 k3
  // over the image, and refused when the fit is off by more than this anywhere, pixels.
  double max_refit_error_px = 0.1;
  // Pose of the first camera relative to the table; identity puts the table frame at cam1.
  Eigen::Matrix3d rotation_cam1_from_table = Eigen::Matrix3d::Identity();
  Eigen::Vector3d translation_cam1_from_table = Eigen::Vector3d::Zero();

  Status Check() const;
};

// Fails if a file is missing or malformed, or if D1/D2 use a richer model (rational, thin
// prism) that k1 k2 p1 p2 k3 cannot approximate within max_refit_error_px.
Result<Rig> ImportStereoCalib(const std::string& intrinsics_path,
                              const std::string& extrinsics_path,
                              const StereoCalibImportOptions& options);

// Fits the first `coefficients` (4: k1 k2 p1 p2; 5: and k3) of `camera`'s distortion, the rest 0,
// by linear least squares to (ideal normalised point, pixel) pairs, with its intrinsics held.
// Returns the largest pixel error of the fit (NaN propagates).
double FitDistortion(const std::vector<std::pair<Eigen::Vector2d, Eigen::Vector2d>>& ideal_and_pixel,
                     int coefficients, CameraModel* camera);

// ROS sensor_msgs/CameraInfo YAML (camera_calibration_parsers format, plumb_bob model).
std::string FormatRosCameraInfo(const CameraModel& camera);

}  // namespace ttv
