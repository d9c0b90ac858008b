// Kalibr's camchain.yaml: what kalibr_calibrate_cameras writes (and the camera part of
// kalibr_calibrate_imu_camera's camchain-imucam.yaml), read into a rig and written from one.
//
//   cam0:
//     camera_model: pinhole
//     intrinsics: [fu, fv, pu, pv]          pixels
//     distortion_model: radtan
//     distortion_coeffs: [k1, k2, r1, r2]   OpenCV's k1 k2 p1 p2
//     resolution: [width, height]
//     rostopic: /cam0/image_raw
//   cam1:
//     T_cn_cnm1: 4x4, X_cam1 = T X_cam0 (metres), each camera from the one before it
//     ...
//
// Kalibr's pixels have the origin at the centre of the top-left pixel, as OpenCV's and ours.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "core/rig.h"
#include "core/status.h"

namespace ttv {

struct KalibrImportOptions {
  double frame_rate = 150.0;  // a camchain does not record it
  // The cameras' names in the file's order (cam0, cam1, ...); empty: Kalibr's keys.
  std::vector<std::string> names;
  // Pose of cam0 relative to the table; identity puts the table frame at cam0 until the table
  // is registered (POST /api/calibration, ttvision calibrate).
  Eigen::Matrix3d rotation_cam0_from_table = Eigen::Matrix3d::Identity();
  Eigen::Vector3d translation_cam0_from_table = Eigen::Vector3d::Zero();

  Status Check() const;
};

// Reads cam0 ... camN-1 (consecutive keys; an IMU's T_cam_imu and timeshift_cam_imu are
// ignored). Only camera_model pinhole with distortion_model radtan (or none) is ttvision's lens
// model; other models (equidistant, omni, ds, eucm, fov) are refused by name. Errors name the
// file, the camera and the key.
Result<Rig> ParseKalibrCamchain(const std::string& yaml_text, const std::string& name,
                                const KalibrImportOptions& options = {});
Result<Rig> ReadKalibrCamchain(const std::string& path, const KalibrImportOptions& options = {});

struct KalibrExportOptions {
  // radtan has no k3: a camera with k3 != 0 gets k1 k2 p1 p2 refitted over its image, refused
  // when that fit is off by more than this anywhere, pixels.
  double max_refit_error_px = 0.1;
  // Each camera's rostopic; "%s" stands for its name.
  std::string rostopic = "/%s/image_raw";

  Status Check() const;
};

// The camchain text of `rig` in its camera order, keys as Kalibr writes them (sorted), numbers
// in their shortest exact form: reading it back gives the same doubles.
Result<std::string> FormatKalibrCamchain(const Rig& rig, const KalibrExportOptions& options = {});
// Written atomically.
Status WriteKalibrCamchain(const Rig& rig, const std::string& path,
                           const KalibrExportOptions& options = {});

// Fits k1 k2 p1 p2 (k3 = 0) to `camera`'s five-coefficient distortion over a grid spanning its
// image and returns the largest pixel error of the fit, infinity when the model cannot be
// inverted over most of the image; `refitted` receives the four coefficients.
double RefitWithoutK3(const CameraModel& camera, std::array<double, 5>* refitted);

}  // namespace ttv
