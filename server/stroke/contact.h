// What a stroke type is, in numbers (issue 27): the racket's motion at the contact, measured
// from its poses, and the five types of CONTRACTS.md applied to it as a rule.
//
// Frame: the table frame, the player facing +x (CONTRACTS.md), so "forward" is +x, the player's
// left +y, up +z.
//
// - Velocity and normal at the contact: least-squares quadratics in time through the poses
//   within half_width_s of the instant (both sides when they are there; the online classifier
//   decides after the peak, so it has some of the follow-through), the normal renormalised.
// - Face angle: the normal's elevation, degrees; negative is a closed face (turned down),
//   positive an open one.
// - Face turn rate: how fast the normal turns, deg/s (a counter hit "keeps its angle"), and the
//   wrist's roll rate, deg/s: the part along the swing direction of the least rotation that turns
//   the normal so (n x dn/dt; a roll at w about d shows as w sin^2 of the angle between n and d,
//   the rotation about the normal itself being unseen from the normal), signed right-handed.
//
// The rule (DefinedStrokeType), from the swing direction d = v / |v| at the contact:
//   |d_y| >= max(|d_x|, |d_z|)       -> left spin (d_y > 0) or right spin (d_y < 0)
//   else d_x <= 0                    -> no stroke (0): the racket moves back
//   else elevation atan2(d_z, d_x) >= top_min_elevation_deg    -> top spin
//        elevation <= back_max_elevation_deg                    -> back spin
//        otherwise                                              -> counter hit
// The face is not part of the rule: CONTRACTS.md gives it for top spin (closed) and back spin
// (open) as what goes with the motion, and a stroke's label must not flip on a few degrees of
// face. The simulator labels its strokes with this rule applied to the generated motion, so
// that a stroke between two types is labelled by definition, not by the type it was planned as.
#pragma once

#include <Eigen/Core>
#include <array>
#include <optional>
#include <span>

#include "stroke/window.h"

namespace ttv::stroke {

struct ContactQuantities {
  double speed_mps = 0.0;
  double forward_mps = 0.0;   // +x
  double lateral_mps = 0.0;   // +y, the player's left
  double vertical_mps = 0.0;  // +z
  double direction_azimuth_deg = 0.0;    // atan2(v_y, v_x): 0 forward, +90 to the left
  double direction_elevation_deg = 0.0;  // asin(v_z / |v|)
  double face_angle_deg = 0.0;           // asin(n_z): < 0 closed, > 0 open
  double face_azimuth_deg = 0.0;         // atan2(n_y, n_x)
  double face_turn_rate_dps = 0.0;       // |dn/dt|
  double roll_rate_dps = 0.0;            // (n x dn/dt) . d
  Eigen::Vector3d velocity = Eigen::Vector3d::Zero();
  Eigen::Vector3d normal = Eigen::Vector3d::UnitX();
};

struct ContactOptions {
  double half_width_s = 0.02;  // poses within this of the instant
  int min_poses = 3;
  double top_min_elevation_deg = 20.0;
  double back_max_elevation_deg = -12.0;
};

// The quantities at `t_ns` from poses in time order; empty with fewer than min_poses within
// half_width_s of it.
std::optional<ContactQuantities> MeasureContact(const ContactOptions& options,
                                                std::span<const PoseSample> poses,
                                                int64_t t_ns);
// The same from a velocity and a normal (and the normal's rate, 1/s), as the simulator knows them.
ContactQuantities ContactFromMotion(const Eigen::Vector3d& velocity,
                                    const Eigen::Vector3d& normal,
                                    const Eigen::Vector3d& normal_rate = Eigen::Vector3d::Zero());

// The header's rule: 1..5 (ttvision.v1.StrokeType), 0 for a racket moving back.
int DefinedStrokeType(const ContactOptions& options, const Eigen::Vector3d& velocity);

// The classifier's extra inputs (kContactFeatures of window.h): the swing direction (3), the
// speed, m/s, the normal (3), the face turn rate, rad/s, and the rule's axes: the elevation
// atan2(d_z, d_x), rad, and the lateral lead |d_y| - max(|d_x|, |d_z|).
std::array<float, kContactFeatures> ContactFeatures(const ContactQuantities& q);

}  // namespace ttv::stroke
