// Bounces from one camera: where the ball lands on the table and how fast it moves along it,
// from the camera's 2D ball track alone (a coach's single phone or broadcast camera).
//
// One camera gives no depth, but a bounce pins it: at the contact the ball's centre is on the
// plane z = ball radius, and before and after it the ball flies under gravity and drag, whose
// accelerations are known in metres. So the marks on either side of a candidate contact (the
// ball at mid-exposure, from the motion method's 2D track) are fitted with one contact point
// (x, y on the table), one contact time and one velocity before and one after it: nine unknowns
// from two equations per mark. A linear solve without drag over a grid of contact times starts
// a Gauss-Newton refinement with drag (RK4). The fit is a bounce when it reprojects within a
// few pixels, lands on the table, comes down and goes up again with a plausible restitution,
// and keeps its horizontal direction (a racket hit reverses it; the net stops it). Each
// candidate contact is tried once, when enough marks after it are in; of neighbouring
// candidates the best fit is kept. The uncertainty is the fit's covariance at the larger of
// its residual and a pixel noise floor.
//
// The camera must be registered to the table (its pose in the table frame: calibrated, or from
// the table's corners, calib/table_corners.h). The estimates are marked monocular: they rest on
// the flight model (no spin: a heavy top or back spin curves the flight and biases them).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <map>
#include <optional>
#include <vector>

#include "core/ball_physics.h"
#include "core/camera.h"
#include "core/status.h"

namespace ttv::ball {

struct MonocularOptions {
  bool enabled = true;
  double before_s = 0.16;  // marks used before the contact, seconds
  double after_s = 0.2;    // marks used after it: the bounce is published this late
  int min_before = 2;      // at least this many marks on each side (more are used when there)
  int min_after = 3;
  double max_rms_px = 2.0;       // reprojection RMS of a bounce's fit
  double table_margin_m = 0.0;   // contact points this far outside the table still count
  double max_turn_rad = 0.6;     // horizontal direction change at a bounce
  double min_vertical_ratio = 0.3;  // -vz after / vz before
  double max_vertical_ratio = 1.2;
  double min_speed_ratio = 0.4;  // horizontal speed after / before
  double max_speed_ratio = 1.3;
  double pixel_sigma_px = 1.2;   // floor of a mark's noise, for the uncertainty
  // The flight model's own error (no spin), added to the fit's: position, and speed as a
  // fraction of it.
  double model_position_sigma_m = 0.015;
  double model_speed_fraction = 0.02;
  double max_position_sigma_m = 0.08;  // a less certain contact point is not published
  // A weak prior on the bounce: velocity after = (ratio x, ratio y, -ratio z) x before, within
  // the sigmas (friction and spin change the horizontal speed, restitution the vertical).
  double prior_horizontal_ratio = 0.8;
  double prior_horizontal_sigma_mps = 2.0;
  double prior_vertical_ratio = 0.85;
  double prior_vertical_sigma_mps = 1.0;

  Status Check() const;
};

struct MonocularBounce {
  uint32_t track_id = 0;      // the 2D track of the first mark after the contact
  int64_t timestamp_ns = 0;   // the contact
  Eigen::Vector3d position = Eigen::Vector3d::Zero();         // ball centre, table frame, z = radius
  Eigen::Vector2d position_sigma_m = Eigen::Vector2d::Zero();  // x, y standard deviations
  Eigen::Vector3d velocity_in = Eigen::Vector3d::Zero();      // just before the contact, m/s
  Eigen::Vector3d velocity_out = Eigen::Vector3d::Zero();     // just after
  double speed_in_mps = 0.0;   // along the table (horizontal), before and after
  double speed_out_mps = 0.0;
  double speed_in_sigma_mps = 0.0;
  double speed_out_sigma_mps = 0.0;
  double rms_px = 0.0;
  int marks_before = 0, marks_after = 0;
};

// Whether `camera` is registered to the table as the monocular fit needs: its centre above the
// playing surface and the table's centre in front of it, inside the image.
bool RegisteredToTable(const CameraModel& camera);

// One camera's bounce finder: marks in, bounces out. Frames in increasing order.
class MonocularBounceFinder {
 public:
  MonocularBounceFinder(const CameraModel& camera, const MonocularOptions& options,
                        const AeroOptions& aero, double frame_rate_hz);

  // The ball's mark in frame `frame`: its image position at mid-exposure (the streak's middle)
  // and that instant. A later mark of the same frame (a revision) replaces it.
  void AddMark(uint64_t frame, int64_t mid_exposure_ns, const Eigen::Vector2d& pixel, uint32_t track_id);
  // After frame `frame`'s marks: the bounces decided now (at most one).
  std::vector<MonocularBounce> Update(uint64_t frame);

  // The fit of one candidate contact between marks: those before it and those after it (each in
  // time order). nullopt when it is not a bounce. Exposed for tests.
  struct Mark {
    uint64_t frame = 0;
    int64_t t_ns = 0;
    Eigen::Vector2d pixel = Eigen::Vector2d::Zero();
    uint32_t track_id = 0;
  };
  std::optional<MonocularBounce> Fit(const std::vector<Mark>& before, const std::vector<Mark>& after) const;

 private:
  CameraModel camera_;
  MonocularOptions options_;
  AeroOptions aero_;
  double frame_rate_hz_;
  int before_frames_, after_frames_;
  uint64_t merge_frames_, gap_frames_;
  std::map<uint64_t, Mark> marks_;
  std::optional<std::pair<uint64_t, MonocularBounce>> pending_;  // split frame, its bounce
  uint64_t last_published_split_ = 0;
};

}  // namespace ttv::ball
