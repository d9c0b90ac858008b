// Player and racket: a parametric swing for each of the five stroke types (README "Strokes"):
// back-swing, constant acceleration through the contact point (peak speed at contact), constant
// deceleration in the follow-through, return to the ready pose; with per-stroke variation of
// amplitude, speed, face angle, timing, start position, tremor, handedness and grip.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <random>
#include <string>
#include <vector>

#include "core/status.h"

namespace ttv::sim {

enum class StrokeType { kCounterHit = 1, kLeftSpin, kRightSpin, kTopSpin, kBackSpin };
constexpr int kNumStrokeTypes = 5;
const char* StrokeTypeName(StrokeType type);  // "STROKE_TYPE_TOP_SPIN", as in the proto
bool ParseStrokeType(const std::string& text, StrokeType* type);  // name or short ("top_spin")

enum class Grip { kShakehand, kPenhold };

// Ranges a player draws each stroke's parameters from.
struct PlayerProfile {
  std::string name = "club";
  double left_handed_fraction = 0.0;
  double penhold_fraction = 0.3;
  double speed_min_mps = 3.0, speed_max_mps = 7.0;     // racket speed at contact
  double backswing_min_m = 0.25, backswing_max_m = 0.5;
  double follow_min_m = 0.2, follow_max_m = 0.45;
  double direction_jitter_rad = 0.15;  // spread of the swing direction around the type's
  double face_jitter_rad = 0.12;       // spread of the face angle
  double tremor_m = 0.002;             // hand tremor amplitude
  double ready_jitter_m = 0.08;        // spread of the ready position
  // The widened styles (issue 27); the defaults leave club's and pro's strokes as they were
  // (no extra random draws unless `widened`).
  bool widened = false;
  double body_scale_min = 1.0, body_scale_max = 1.0;  // swing lengths, ready offset, reach
  double tempo_min = 1.0, tempo_max = 1.0;            // back-swing and return faster by this
  double arc_min_per_m = 0.25, arc_max_per_m = 0.25;  // path curvature (negative: the other way)
  double face_turn_min_per_m = 0.35, face_turn_max_per_m = 0.35;  // rad per m of travel
  double roll_min_per_m = 0.0, roll_max_per_m = 0.0;  // wrist roll about the swing, rad per m
  double loop_min_m = 0.0, loop_max_m = 0.0;          // the back-swing's loop off the straight way
  double contact_dz_min_m = 0.0, contact_dz_max_m = 0.0;  // contact height off the typical
  double contact_dx_min_m = 0.0, contact_dx_max_m = 0.0;  // and nearer (+) or farther from the table
};

// The player styles `MakePlayerProfile` knows, in order: club and pro (the first design's), then
// the widened ones (junior, tall, penhold, lefty, looper, compact, veteran).
const std::vector<std::string>& PlayerStyleNames();

// "club" and "pro" (faster, longer, tighter technique), and the widened styles of
// PlayerStyleNames, so a classifier can be tested on a player it was not trained on. Fails on an
// unknown name.
Result<PlayerProfile> MakePlayerProfile(const std::string& name);

// The pose of the racket at an instant: position of the red face's centre, table_from_racket
// (racket z = red normal, x = from the handle towards the tip), and velocities.
struct RacketState {
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  // m, table frame
  Eigen::Quaterniond orientation = Eigen::Quaterniond::Identity();
  Eigen::Vector3d velocity = Eigen::Vector3d::Zero();  // m/s
  Eigen::Vector3d normal() const { return orientation * Eigen::Vector3d::UnitZ(); }
  Eigen::Vector3d tip_direction() const { return orientation * Eigen::Vector3d::UnitX(); }
};

// One planned stroke, fully determined by its parameters.
struct Stroke {
  // The label: CONTRACTS.md's definitions applied to the motion at the contact
  // (stroke/contact.h, DefinedStrokeType), which is `planned` unless the drawn swing direction
  // fell into another type's range.
  StrokeType type = StrokeType::kCounterHit;
  StrokeType planned = StrokeType::kCounterHit;  // the type the swing was drawn for
  bool left_handed = false;
  Grip grip = Grip::kShakehand;
  double contact_time_s = 0.0;
  Eigen::Vector3d contact_position = Eigen::Vector3d::Zero();  // red-face centre at contact
  Eigen::Vector3d direction = Eigen::Vector3d::UnitX();        // unit swing direction
  Eigen::Vector3d normal = Eigen::Vector3d::UnitX();           // red normal at contact
  Eigen::Vector3d tip = Eigen::Vector3d::UnitZ();              // handle -> tip at contact
  Eigen::Vector3d ready_position = Eigen::Vector3d::Zero();    // rest pose before and after
  double speed_mps = 5.0;
  double backswing_m = 0.4;
  double follow_m = 0.3;
  double arc_per_m = 0.25;       // path curvature (m of sideways offset per m^2 of travel)
  double backswing_duration_s = 0.35;  // ready -> end of back-swing
  double return_duration_s = 0.45;     // end of follow-through -> ready
  Eigen::Vector3d tremor_phase = Eigen::Vector3d::Zero();
  double tremor_m = 0.002;
  double face_turn_per_m = 0.35;  // the face's turn along the path (not for a counter hit)
  double roll_per_m = 0.0;        // the wrist's roll about the swing direction
  double loop_m = 0.0;            // the back-swing's bulge off the straight way, along loop_axis
  Eigen::Vector3d loop_axis = Eigen::Vector3d::UnitZ();
  Eigen::Vector3d contact_offset = Eigen::Vector3d::Zero();  // off the typical contact point (shadow strokes)

  double start_time_s() const;  // leaves the ready pose
  double end_time_s() const;    // back at the ready pose
  // The racket at `t` (any time; before the start and after the end: the ready pose).
  RacketState At(double t) const;
};

// Draws a stroke of `type` for `player` whose red-face centre passes `contact_position` at
// `contact_time_s` at peak speed.
Stroke PlanStroke(StrokeType type,
                  const PlayerProfile& player,
                  double contact_time_s,
                  const Eigen::Vector3d& contact_position,
                  std::mt19937_64& rng);

// Sets `stroke->type` by CONTRACTS.md's definitions applied to its motion at the contact
// (stroke/contact.h, DefinedStrokeType; `planned` if the motion is no stroke). PlanStroke does
// it; call it again once the stroke's time and place are final.
void LabelStroke(Stroke* stroke);

// A racket at rest in the ready pose of `stroke` (gentle idle motion), for the gaps between
// strokes.
RacketState ReadyPose(const Stroke& stroke, double t);

// The typical contact point of a stroke: in front of the player, behind the table's end.
Eigen::Vector3d TypicalContactPoint(std::mt19937_64& rng, bool left_handed);

}  // namespace ttv::sim
