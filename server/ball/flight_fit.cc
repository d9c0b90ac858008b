#include "ball/flight_fit.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <array>
#include <cmath>
#include <numeric>

namespace ttv::ball {
namespace {

constexpr double kMaxStepS = 0.01;

// Ball positions at every observation's time from `state` at `time_s` (integrating outwards
// from the reference instant, backwards for earlier observations).
void Positions(const AeroOptions& aero,
               const std::vector<TimedObservation>& observations,
               const std::vector<size_t>& before,
               const std::vector<size_t>& after,
               double time_s,
               const BallState& state,
               std::vector<Eigen::Vector3d>* out) {
  out->resize(observations.size());
  for (const std::vector<size_t>* order : {&before, &after}) {
    BallState s = state;
    double t = time_s;
    for (size_t i : *order) {
      const double dt = observations[i].time_s - t;
      const int steps = std::max(1, static_cast<int>(std::ceil(std::abs(dt) / kMaxStepS)));
      const double h = dt / steps;
      for (int k = 0; k < steps && h != 0.0; ++k) s = Rk4Step(aero, s, h);
      t = observations[i].time_s;
      (*out)[i] = s.position;
    }
  }
}

}  // namespace

Eigen::Matrix3d SqrtInformation(double sigma_m) { return Eigen::Matrix3d::Identity() / sigma_m; }

Eigen::Matrix3d SqrtInformation(const Eigen::Matrix3d& covariance) {
  const Eigen::LLT<Eigen::Matrix3d> llt(covariance);
  const Eigen::Matrix3d l = llt.matrixL();
  return l.inverse();
}

std::optional<FlightFit> FitFlight(const AeroOptions& aero,
                                   const std::vector<TimedObservation>& observations,
                                   double time_s,
                                   const BallState& initial,
                                   const Eigen::Vector3d& spin_prior_mean,
                                   const Eigen::Matrix3d& spin_prior_covariance,
                                   int iterations) {
  if (observations.size() < 3) return std::nullopt;
  using Matrix9d = Eigen::Matrix<double, 9, 9>;
  using Vector9d = Eigen::Matrix<double, 9, 1>;
  // Earlier observations in decreasing time, later ones in increasing time.
  std::vector<size_t> before, after;
  for (size_t i = 0; i < observations.size(); ++i) {
    (observations[i].time_s <= time_s ? before : after).push_back(i);
  }
  std::sort(before.begin(), before.end(),
            [&](size_t a, size_t b) { return observations[a].time_s > observations[b].time_s; });
  std::sort(after.begin(), after.end(),
            [&](size_t a, size_t b) { return observations[a].time_s < observations[b].time_s; });
  const Eigen::Matrix3d prior_information = spin_prior_covariance.inverse();

  BallState state = initial;
  std::vector<Eigen::Vector3d> base;
  std::vector<std::array<Eigen::Vector3d, 6>> columns(observations.size());
  std::vector<Eigen::Vector3d> moved;
  Matrix9d normal;
  for (int iteration = 0; iteration < std::max(iterations, 1); ++iteration) {
    Positions(aero, observations, before, after, time_s, state, &base);
    // d x(t_i) / d position is the identity (the forces do not depend on position); the
    // velocity and spin columns by forward differences.
    for (int k = 0; k < 6; ++k) {
      BallState perturbed = state;
      const double step = k < 3 ? 1e-6 : 1e-3;
      (k < 3 ? perturbed.velocity : perturbed.spin)[k % 3] += step;
      Positions(aero, observations, before, after, time_s, perturbed, &moved);
      for (size_t i = 0; i < observations.size(); ++i) {
        columns[i][static_cast<size_t>(k)] = (moved[i] - base[i]) / step;
      }
    }
    normal.setZero();
    Vector9d gradient = Vector9d::Zero();
    for (size_t i = 0; i < observations.size(); ++i) {
      Eigen::Matrix<double, 3, 9> j;
      j.leftCols<3>().setIdentity();
      for (int k = 0; k < 6; ++k) j.col(3 + k) = columns[i][static_cast<size_t>(k)];
      const Eigen::Matrix<double, 3, 9> wj = observations[i].sqrt_information * j;
      const Eigen::Vector3d wr =
          observations[i].sqrt_information * (observations[i].position - base[i]);
      normal.noalias() += wj.transpose() * wj;
      gradient.noalias() += wj.transpose() * wr;
    }
    normal.bottomRightCorner<3, 3>() += prior_information;
    gradient.tail<3>() -= prior_information * (state.spin - spin_prior_mean);
    const Eigen::LDLT<Matrix9d> ldlt(normal);
    if (ldlt.info() != Eigen::Success || !ldlt.isPositive()) return std::nullopt;
    const Vector9d delta = ldlt.solve(gradient);
    if (!delta.allFinite()) return std::nullopt;
    state.position += delta.head<3>();
    state.velocity += delta.segment<3>(3);
    state.spin += delta.tail<3>();
  }
  FlightFit fit;
  fit.state = state;
  fit.covariance = normal.inverse();  // of the last linearisation: close enough at convergence
  Positions(aero, observations, before, after, time_s, state, &base);
  double sum = 0.0;
  for (size_t i = 0; i < observations.size(); ++i) {
    sum += (observations[i].position - base[i]).squaredNorm();
    fit.chi2 += (observations[i].sqrt_information * (observations[i].position - base[i])).squaredNorm();
  }
  fit.rms_m = std::sqrt(sum / static_cast<double>(observations.size()));
  fit.observations = static_cast<int>(observations.size());
  return fit;
}

double SpinConfidenceSigma(const Eigen::Matrix3d& spin_covariance,
                           const Eigen::Vector3d& velocity) {
  const double speed = velocity.norm();
  Eigen::Matrix3d projector = Eigen::Matrix3d::Identity();
  if (speed > 1e-9) projector -= velocity * velocity.transpose() / (speed * speed);
  const Eigen::Matrix3d perpendicular = projector * spin_covariance * projector;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(perpendicular, Eigen::EigenvaluesOnly);
  return std::sqrt(std::max(0.0, eigen.eigenvalues().maxCoeff()));
}

}  // namespace ttv::ball
