// Bounce coefficients from observed bounces (the ball seed paper, section 4.4, Figure 6 and
// Table 2): find the bounces in a trajectory, estimate the velocity just before and just after
// each by fitting the flight model (ball/flight_fit.h: position, velocity and spin) to the
// positions on each side, then fit the linear model of ball/flight_model.h by least squares,
// one axis at a time:
//   x: vx' = Kx vx + Bx sign(vx)   (regressors vx, sign(vx))
//   y: vy' = Ky vy                 (regressor vy)
//   z: vz' = -Kz vz + Bz           (regressors -vz, 1)
// Standard errors are sqrt(diag((X^T X)^-1) s^2) with s^2 = RSS / (n - p).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "ball/flight_model.h"
#include "core/status.h"

namespace ttv::ball {

struct BouncePair {
  double time_s = 0.0;                                     // instant of the contact
  Eigen::Vector3d position = Eigen::Vector3d::Zero();      // ball centre at the contact, m
  Eigen::Vector3d velocity_in = Eigen::Vector3d::Zero();   // just before, m/s
  Eigen::Vector3d velocity_out = Eigen::Vector3d::Zero();  // just after, m/s
  Eigen::Vector3d spin_in = Eigen::Vector3d::Zero();       // the incoming fit's, rad/s
};

struct LinearBounceFit {
  LinearBounceOptions coefficients;
  LinearBounceOptions standard_errors;                // NaN where n - p = 0
  Eigen::Vector3d rms_mps = Eigen::Vector3d::Zero();  // residual RMS per axis, m/s
  size_t bounces = 0;
};

// Least squares over the pairs; at least 3. An error when the x regressors cannot be separated
// (all |vx| alike with one sign) or a coefficient comes out non-finite.
Result<LinearBounceFit> FitLinearBounce(const std::vector<BouncePair>& pairs);

struct TrajectoryPoint {
  double time_s = 0.0;
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  // ball centre, m, table frame
  uint32_t track_id = 0;                               // points of one track form a trajectory
};

struct BounceFindOptions {
  double window_s = 0.1;             // positions on each side that the flight fits use, s
  int min_side_points = 5;           // fewer on a side: the bounce is skipped
  double max_gap_s = 0.05;           // a larger gap splits a track's trajectory, s
  double near_table_m = 0.03;        // a minimum of z at most this above the radius is a bounce
  double position_sigma_m = 0.0015;  // position noise assumed by the fits, m
  double spin_prior_sigma_rad_s = 150.0;
  // Positions closer than this to a known contact are used by neither side (the ball is in
  // contact or the stamp is off): 0 for exact simulated positions, a few ms for real ones.
  double contact_guard_s = 0.0;

  Status Check() const;
};

// Bounces in `points`. With `known_bounce_times_s` (e.g. a dataset's truth events) those are
// the contacts; otherwise the local minima of z near the surface over the table (the point at
// the minimum is used by neither side, and the contact is where the incoming fit reaches the
// radius). Side windows end at any time of `boundaries_s` (other contacts: net, racket).
std::vector<BouncePair> FindBounces(const FlightModel& model,
                                    const BounceFindOptions& options,
                                    std::vector<TrajectoryPoint> points,
                                    const std::vector<double>* known_bounce_times_s,
                                    const std::vector<double>& boundaries_s = {});

// Bounce models compared by k-fold cross-validation on observed bounces: each held-out pair's
// outgoing velocity is predicted from its incoming velocity (and, for the physical model, the
// incoming fit's spin: real bounces trade spin for speed), and the error is |v_out - predicted|.
// The candidates: the configured physical model; the physical model with restitution and
// friction fitted (a grid minimising the mean error); the seed's Table 2 linear model as
// configured; the linear model fitted by least squares (FitLinearBounce). Fitted models are
// fitted on the other folds for their scores, and on all pairs for the coefficients reported.
struct BounceModelScore {
  std::string name;
  FlightModel model;  // the configured model with this candidate's bounce
  bool fitted = false;
  double median_mps = 0.0;  // of the held-out errors
  double p90_mps = 0.0;
};

struct BounceModelComparison {
  std::vector<BounceModelScore> models;  // the configured physical model first
  size_t best = 0;                       // the lowest median; 0 when nothing beats it
  size_t bounces = 0;
  int folds = 0;
};

// `fold_of[i]` in [0, folds) is the fold of pairs[i] (keep one flight's bounces in one fold).
// An error with fewer than 3 pairs per training set or a fold without pairs.
Result<BounceModelComparison> CompareBounceModels(const FlightModel& configured,
                                                  const std::vector<BouncePair>& pairs,
                                                  const std::vector<int>& fold_of,
                                                  int folds);
// Predicted outgoing velocity of `pair` under `model` (ApplyBounce at the contact).
Eigen::Vector3d PredictBounce(const FlightModel& model, const BouncePair& pair);
std::string FormatBounceComparison(const BounceModelComparison& comparison);
// Tracker options (what predict --config and ball.tracker read) for the best model.
std::string FormatBounceModelYaml(const BounceModelComparison& comparison,
                                  const std::string& source);

// A table like the seed's Table 2: coefficients, standard errors, bounces and residual RMS.
std::string FormatBounceTable(const LinearBounceFit& fit);
// The YAML that ReadLinearBounceFile (ball/flight_model.h) reads; `source` goes in a comment.
std::string FormatBounceYaml(const LinearBounceFit& fit, const std::string& source);

}  // namespace ttv::ball
