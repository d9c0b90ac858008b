// Fits the flight model to a segment of observed ball positions (no contact inside it): the
// state (position, velocity, spin) at a reference instant that best explains the positions, by
// Gauss-Newton. Used for the spin estimate from the trajectory's curvature (the Magnus
// acceleration (k_m / m) w x v bends the path) and for the velocities on each side of a bounce
// (ball/bounce_fit.h).
//
// Observability: the Magnus force has no component from the spin along the velocity, so that
// component is seen only through the slow turn of the velocity under gravity and drag, i.e.
// barely. The fit therefore takes a Gaussian prior on the spin (mean and covariance), which
// holds the unobservable part at its prior mean (zero for a new track); the posterior
// covariance says which components the data determine. A caller that reports spin should judge
// its confidence on the components perpendicular to the velocity (SpinConfidenceSigma).
#pragma once

#include <Eigen/Core>
#include <optional>
#include <vector>

#include "ball/flight_model.h"

namespace ttv::ball {

struct TimedObservation {
  double time_s = 0.0;                                 // any origin, shared by the segment
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  // ball centre, m, table frame
  // Inverse of the position covariance's Cholesky factor (residuals are whitened by it), 1/m.
  Eigen::Matrix3d sqrt_information = Eigen::Matrix3d::Identity() * 1000.0;
};

// sqrt_information for an isotropic sigma, or for a covariance (m^2).
Eigen::Matrix3d SqrtInformation(double sigma_m);
Eigen::Matrix3d SqrtInformation(const Eigen::Matrix3d& covariance);

struct FlightFit {
  BallState state;                         // at the reference instant
  Eigen::Matrix<double, 9, 9> covariance;  // of (position, velocity, spin)
  double rms_m = 0.0;                      // RMS of the unwhitened position residuals
  double chi2 = 0.0;                       // sum of the whitened squared residuals
  int observations = 0;
};

// Minimises sum |W_i (p_i - x(t_i))|^2 + (w - w0)^T C^-1 (w - w0) over the state at `time_s`,
// starting from `initial` (its spin included), for `iterations` Gauss-Newton steps. Flight only
// (no bounce): the observations must come from one contact-free segment. nullopt with fewer
// than 3 observations or a singular system.
std::optional<FlightFit> FitFlight(const AeroOptions& aero,
                                   const std::vector<TimedObservation>& observations,
                                   double time_s,
                                   const BallState& initial,
                                   const Eigen::Vector3d& spin_prior_mean,
                                   const Eigen::Matrix3d& spin_prior_covariance,
                                   int iterations);

// Largest standard deviation (rad/s) of the spin components perpendicular to `velocity`.
double SpinConfidenceSigma(const Eigen::Matrix3d& spin_covariance, const Eigen::Vector3d& velocity);

}  // namespace ttv::ball
