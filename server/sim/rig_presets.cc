#include "sim/rig_presets.h"

#include <Eigen/Geometry>

namespace ttv::sim {
namespace {

Eigen::Matrix3d LookAt(const Eigen::Vector3d& center, const Eigen::Vector3d& target) {
  const Eigen::Vector3d z = (target - center).normalized();
  const Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ()).normalized();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Matrix3d r;
  r << x.transpose(), y.transpose(), z.transpose();
  return r;
}

RigCamera MakeCamera(const std::string& name, CameraRole role, const Eigen::Vector3d& center,
                     const Eigen::Matrix3d& rotation, double f, double scale,
                     const std::array<double, 5>& distortion, const RigPresetOptions& options) {
  RigCamera camera;
  camera.role = role;
  camera.source = name + "/%06d.png";
  camera.exposure_s = options.exposure_s;
  CameraModel& m = camera.model;
  m.name = name;
  m.image_width = options.image_width;
  m.image_height = options.image_height;
  m.fx = m.fy = f * scale;
  // Principal points a little off centre, as real lenses have.
  m.cx = (640.0 + (name.back() - '0') * 3.0 - 4.5) * scale - 0.5 * (1.0 - scale);
  m.cy = (512.0 - (name.back() - '0') * 2.0 + 2.0) * scale - 0.5 * (1.0 - scale);
  m.distortion = distortion;
  m.rotation_cam_from_table = rotation;
  m.translation_cam_from_table = -rotation * center;
  return camera;
}

}  // namespace

Status RigPresetOptions::Check() const {
  TTV_OPTION_GE(image_width, 64);
  TTV_OPTION_GE(image_height, 36);
  // Each preset keeps its own aspect: 5:4 (1280x1024), or 16:9 (1280x720) for broadcast1.
  const bool wide = name == "broadcast1";
  if (wide ? image_width * 9 != image_height * 16 : image_width * 4 != image_height * 5) {
    return Status::BadField("image_width",
                            wide ? StrCat("broadcast1 is 16:9 (1280x720, 640x360, 320x180), got ",
                                          image_width, "x", image_height)
                                 : StrCat("the presets are 5:4 (1280x1024, 640x512, 320x256), got ",
                                          image_width, "x", image_height));
  }
  TTV_OPTION_GT(frame_rate, 0.0);
  TTV_OPTION_GT(exposure_s, 0.0);
  if (!(exposure_s < 1.0 / frame_rate)) {
    return Status::BadField("exposure_s", StrCat("must be shorter than a frame (", 1.0 / frame_rate,
                                                 " s), got ", exposure_s));
  }
  return Status::Ok();
}

Result<Rig> MakePresetRig(const RigPresetOptions& options) {
  TTV_RETURN_IF_ERROR(options.Check());
  const double scale = options.image_width / 1280.0;
  Rig rig;
  rig.frame_rate = options.frame_rate;
  if (options.name == "corners4") {
    // Racket cameras at the robot's end look at the player's hitting area (x ~ -1.9 m).
    const Eigen::Vector3d racket_target(-1.75, 0.0, 0.25);
    const Eigen::Vector3d ball_target(0.35, 0.0, 0.05);
    const Eigen::Vector3d c0(-2.3, 1.7, 1.5), c1(-2.3, -1.7, 1.5);  // player's end: ball
    const Eigen::Vector3d c2(2.4, 1.6, 1.5), c3(2.4, -1.6, 1.5);    // robot's end: racket
    rig.cameras.push_back(MakeCamera("cam0", CameraRole::kBall, c0, LookAt(c0, ball_target),
                                     1000.0, scale, {-0.11, 0.08, 0.0004, -0.0003, 0.0}, options));
    rig.cameras.push_back(MakeCamera("cam1", CameraRole::kBall, c1, LookAt(c1, ball_target),
                                     1010.0, scale, {-0.10, 0.07, -0.0002, 0.0005, 0.0}, options));
    rig.cameras.push_back(MakeCamera("cam2", CameraRole::kRacket, c2, LookAt(c2, racket_target),
                                     1380.0, scale, {-0.07, 0.04, 0.0003, 0.0002, 0.0}, options));
    rig.cameras.push_back(MakeCamera("cam3", CameraRole::kRacket, c3, LookAt(c3, racket_target),
                                     1390.0, scale, {-0.08, 0.05, -0.0004, 0.0001, 0.0}, options));
  } else if (options.name == "parallel2") {
    // Behind the robot's end, 1.0 m above the surface, pitched down to the table centre.
    const Eigen::Vector3d left(4.37, -0.2, 1.0), right(4.37, 0.2, 1.0);
    const Eigen::Matrix3d rotation = LookAt(Eigen::Vector3d(4.37, 0.0, 1.0),
                                            Eigen::Vector3d(-0.6, 0.0, 0.0));
    // Looking along -x, image right is table +y: cam0 is the left camera (y = -0.2 m).
    rig.cameras.push_back(MakeCamera("cam0", CameraRole::kBoth, left, rotation, 1200.0, scale,
                                     {-0.09, 0.06, 0.0, 0.0, 0.0}, options));
    rig.cameras.push_back(MakeCamera("cam1", CameraRole::kBoth, right, rotation, 1200.0, scale,
                                     {-0.09, 0.06, 0.0, 0.0, 0.0}, options));
  } else if (options.name == "broadcast1") {
    // One camera as match broadcasts film it: an elevated side view from 6.2 m off the table's
    // side, 2.4 m above the surface; f 850 px, so that the ball is about 5 px across at the
    // table's centre. Ball role only (one camera: the 2D track and monocular bounces).
    const Eigen::Vector3d c0(0.3, -6.2, 2.4);
    RigCamera camera = MakeCamera("cam0", CameraRole::kBall, c0, LookAt(c0, Eigen::Vector3d(-0.3, 0.0, -0.15)),
                                  850.0, scale, {-0.03, 0.01, 0.0, 0.0, 0.0}, options);
    camera.model.cy = (360.0 + 1.5) * scale - 0.5 * (1.0 - scale);
    rig.cameras.push_back(camera);
  } else {
    return Status::BadField("rig", StrCat("unknown rig preset \"", options.name,
                                          "\" (corners4 | parallel2 | broadcast1)"));
  }
  TTV_RETURN_IF_ERROR(rig.Check());
  return rig;
}

}  // namespace ttv::sim
