// The flight and bounce model the tracker and the prediction believe in (table frame, SI):
// core/ball_physics.h's flight model (gravity, quadratic drag, Magnus) integrated by RK4, and a
// table bounce by one of two models:
//
// - kPhysical: the impulse model of core/ball_physics.h (restitution, Coulomb friction at the
//   contact point coupling spin and tangential velocity; the spin changes too).
// - kLinear: the ball seed paper's section 4.4 model. Our reading of its Figure 6 and Table 2:
//   each component of the outgoing velocity is a straight line (slope K, intercept B) of the
//   same component of the incoming velocity, fitted separately per axis:
//       vx' = Kx vx + Bx sign(vx),   vy' = Ky vy,   vz' = -Kz vz + Bz.
//   The paper's balls all travel one way, so its x intercept is along the direction of travel;
//   sign(vx) makes the model symmetric for balls travelling +x or -x. There is no y intercept
//   (Table 2 has none; by symmetry it is 0). Table 2's header is garbled ("Kx Kx Kx Bx Bz"); we
//   read it as Kx, Ky, Kz, Bx, Bz = 0.78, 0.63, 0.78, 0.14, 0.18. Spin is kept as it is.
//
// A bounce is the ball centre reaching z = kBallRadius while descending, above the playing
// surface. The net is not modelled here.
#pragma once

#include <optional>
#include <string>

#include "core/ball_physics.h"
#include "core/status.h"

namespace ttv::ball {

struct FlightModel {
  AeroOptions aero;
  BounceModel bounce_model = BounceModel::kPhysical;
  // kPhysical. Fitted to 178 real bounces (shared/data/real-flights) by `ttvision fit-bounce
  // --flights`: restitution 1.0 and friction 0.175 predict the outgoing velocity better than the
  // textbook ball's 0.89 / 0.25 of core/ball_physics.h (held-out median error 0.46 against
  // 0.54 m/s). The simulator keeps the textbook ball; the tracker learns each session's table
  // from its bounces (adapt_bounce).
  ContactOptions table{1.0, 0.175};
  LinearBounceOptions linear;  // kLinear
  double max_step_s = 0.01;    // RK4 steps are at most this long

  Status Check() const;
};

// "physical" | "linear".
const char* BounceModelName(BounceModel model);
bool ParseBounceModel(std::string_view text, BounceModel* model);

// The ball right after a table contact (position kept, z set to the radius).
BallState ApplyBounce(const FlightModel& model, const BallState& ball);

// True when `ball` at the start of a step is touching or below the surface while descending over
// the table: the bounce is applied at once.
bool BouncesNow(const BallState& ball);

struct PropagateResult {
  BallState state;                    // at the end
  std::optional<double> bounce_dt_s;  // time of the first table bounce from the start, if any
  BallState at_bounce;                // the ball just after that bounce (when bounce_dt_s)
};

// Integrates `dt_s` seconds (>= 0, or < 0 backwards in flight without bounces) in RK4 steps of
// at most max_step_s, applying table bounces at their time (Newton on the step's RK4 for the
// instant the centre reaches the radius). At most `max_bounces` bounces are applied.
PropagateResult Propagate(const FlightModel& model,
                          const BallState& start,
                          double dt_s,
                          int max_bounces = 4);

// Linear bounce coefficients from a YAML file (what `ttvision fit-bounce --out` writes):
//   bounce_model: linear
//   linear: {kx: .., ky: .., kz: .., bx: .., bz: ..}
// and optionally `bounces: N` and `standard_errors: {...}`, `rms_mps: {...}` (informative).
// Errors name the file, line and key.
Result<LinearBounceOptions> ReadLinearBounceFile(const std::string& path);

}  // namespace ttv::ball
