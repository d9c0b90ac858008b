// Ball tracking from fused 3D observations: an extended Kalman filter on (position, velocity)
// over the flight model of ball/flight_model.h (gravity, quadratic drag, Magnus with the spin
// estimate), table bounces inside the prediction, track start, end and change, outlier gating,
// the spin estimate from the trajectory's curvature, and the forecast (ball/forecast.h).
//
// - Prediction: RK4 over the flight model; when the predicted centre reaches z = kBallRadius
//   descending over the table, the bounce model is applied at that instant and the covariance
//   goes through the Jacobian of the whole step (forward differences, so the bounce's timing
//   is in it), plus bounce_velocity_sigma_mps^2 on the velocity. Process noise: white
//   acceleration of spectral density process_noise_psd (continuous-time, m^2/s^3).
// - Update: the observation's covariance is the measurement noise; an observation whose squared
//   Mahalanobis distance to the prediction exceeds gate_chi2 is rejected as an outlier.
// - Tracks: a new track needs confirm_observations mutually consistent observations (two
//   initialise a filter, each further one must fall in its gate); observations rejected by a
//   live track feed such a candidate, and a confirmed candidate replaces the track under a new
//   track_id: a racket contact (or any gross change) starts a new track, a bounce keeps the id.
//   A track ends after max_coast_s without an accepted observation or when it leaves the play
//   volume.
// - Spin: the observations since the last bounce (at most spin_window of them) are fitted by
//   ball/flight_fit.h (position, velocity and spin at the newest one, with a Gaussian prior on
//   the spin: zero mean and spin_prior_sigma_rad_s for a new track; after a modelled bounce, the
//   bounce model's outgoing spin). The spin along the velocity is unobservable (w x v ignores
//   it): the prior holds it near its mean. The filter and the forecast use the posterior mean;
//   `spin_valid` is set when the components perpendicular to the velocity have a posterior
//   standard deviation below spin_valid_sigma_rad_s. The segment itself keeps up to
//   max(spin_window, adapt_drag_min_observations + 15) observations for the drag's sample.
// - Adaptation (one rig, one table): the tracker learns the bounce, and a scale of the drag,
//   from what it observes, and its filter and forecast use the learnt values (model()). After a
//   modelled bounce, once adapt_after_observations observations lie past the contact, the raw
//   observations on each side (within adapt_window_s of it) are fitted by ball/flight_fit.h,
//   the contact instant is where the incoming fit reaches z = kBallRadius, and both fits give
//   the velocity there (not the filtered states: the model biases those). kPhysical: the
//   restitution from vz' = -e vz; the friction from the tangential velocity change over the
//   normal one, |dv_t| / dv_z, only from bounces that surely slide (the rolling impulse
//   (2/5) |slip| along the direction of travel, a lower bound of |slip| that needs no spin
//   along the velocity, exceeds adapt_friction_margin * friction * dv_z). kLinear: the
//   coefficients of ball/flight_model.h by least squares per axis (as ball/bounce_fit.h). The
//   drag scale (drag_kd over the configured one) comes from each contact-free segment of at
//   least adapt_drag_min_observations, at the bounce that ends it: the minimum of the fit's
//   residual over three scales (a parabola). Every estimate is a weighted mean with exponential
//   forgetting (adapt_forgetting per new sample; weights min(1, (sigma_ref / sigma)^2) from the
//   fits' covariances) whose prior is the configured value with the weight of
//   adapt_prior_samples samples, clamped to its adapt_*_min/max range. The estimates persist
//   across tracks; they are deterministic (no randomness, fixed iteration counts). The spin
//   prior's width for new tracks likewise (adapt_spin_prior): real balls spin 50-500 rad/s
//   (spin_prior_sigma_rad_s, the most it takes), a session's balls often far less; each
//   segment whose spin was valid adds its squared spin across the velocity plus its posterior
//   variance, and the prior is the root of the weighted mean (at least
//   adapt_spin_sigma_min_rad_s).
// - `measured` (CONTRACTS.md): true for the state returned by an accepted observation, false
//   for coasted or predicted states.
//
// Not thread-safe; one tracker per ball stream. Time is the observations' timestamp_ns.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <deque>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "ball/flight_fit.h"
#include "ball/flight_model.h"
#include "ball/forecast.h"
#include "ball/frame_clock.h"
#include "core/status.h"

namespace ttv::ball {

struct BallTrackerOptions {
  FlightModel model;  // the flight and bounce model the filter and the forecast believe
  ForecastOptions forecast;

  double process_noise_psd = 0.02;          // m^2/s^3, white acceleration
  double bounce_velocity_sigma_mps = 0.15;  // added to each velocity component at a bounce
  double gate_chi2 = 16.27;                 // squared Mahalanobis gate (3 dof, 99.9 %)
  int confirm_observations = 3;             // consistent observations that start a track
  double max_init_speed_mps = 40.0;         // two observations farther apart are not one ball
  double max_coast_s = 0.1;                 // a track without observations this long ends
  // The play volume; a track whose ball leaves it ends (m, table frame).
  double min_z_m = -0.6;
  double max_abs_x_m = 4.0;
  double max_abs_y_m = 3.0;

  bool estimate_spin = true;
  // Real balls spin 50-500 rad/s (shared/data/real-flights: median 200); a tighter prior holds
  // the fit's spin near zero until the curvature overrules it and lands topspin balls long.
  double spin_prior_sigma_rad_s = 200.0;  // per component, for a new track
  double bounce_spin_sigma_rad_s = 30.0;  // added to the spin prior at a modelled bounce
  double spin_valid_sigma_rad_s = 40.0;   // spin_valid below this (perpendicular components)
  int spin_window = 30;                   // newest observations of the segment in the fit
  int spin_min_observations = 4;          // no fit on fewer
  int spin_iterations = 1;                // Gauss-Newton steps per update (3 for the first)

  // The observations' timestamps are regularised on the frame clock (ball/frame_clock.h) for
  // the segment's fit, and what timing error is left spreads each observation along the
  // ball's velocity: covariance + s^2 v v^T in the fit with s the smaller of timing_sigma_s
  // and the stamps' jitter about the clock; the filter (which runs on the raw stamps) adds the
  // jitter itself.
  FrameClockOptions clock;
  double timing_sigma_s = 0.0004;
  // The forecast starts from the segment's fit (the flight model through its newest
  // spin_window observations) rather than from the filter, once the fit exists.
  bool forecast_from_fit = true;
  // Forecasts from fewer observations of the track than this are flagged low-confidence
  // (right after a hit the velocity and the spin are barely known).
  int confident_observations = 5;
  // The flight model's own error, as a random acceleration, in the forecast's covariances
  // (ForecastUncertainty): calibrated so that 95 % ellipses hold 95 % of real landings.
  double forecast_model_sigma_mps2 = 0.25;

  // Online adaptation (see the header comment).
  bool adapt_bounce = true;              // restitution (and friction) or linear coefficients
  bool adapt_friction = true;            // kPhysical: also the friction
  bool adapt_drag = true;                // the drag scale
  bool adapt_spin_prior = true;          // the spin prior's width from the session's spins
  // The observations' noise: when the segment fits' whitened residuals say the stated
  // covariances are too small (another rig, a noisier detector), they are scaled up by the
  // root of the weighted mean chi^2 per degree of freedom (at least 1, at most 10).
  bool adapt_noise = true;
  double adapt_spin_sigma_min_rad_s = 30.0;  // ... down to this (up to spin_prior_sigma_rad_s)
  double adapt_forgetting = 0.9;         // weight of the past per new sample, (0, 1]
  double adapt_prior_samples = 0.25;     // the configured values weigh this many samples
  int adapt_after_observations = 12;     // past the contact before the bounce's fit
  int adapt_min_side_observations = 6;   // fewer before the contact: no sample
  double adapt_window_s = 0.2;           // observations within this of the contact, s
  double adapt_max_rms_m = 0.005;        // a side fit with a larger RMS residual is not used
  double adapt_friction_margin = 1.3;    // sliding test (header comment)
  int adapt_drag_min_observations = 30;  // shorter segments give no drag sample
  double adapt_restitution_min = 0.6;
  double adapt_restitution_max = 1.0;
  double adapt_friction_min = 0.05;
  double adapt_friction_max = 0.6;
  double adapt_drag_scale_min = 0.7;
  double adapt_drag_scale_max = 1.4;
  double adapt_linear_k_max = 1.2;  // kx, ky, kz in [0, this]
  double adapt_linear_b_max = 1.5;  // |bx|, |bz| at most this, m/s

  Status Check() const;
};

// One fused 3D measurement.
struct BallObservation {
  uint64_t frame = 0;
  int64_t timestamp_ns = 0;                                         // instant it refers to
  Eigen::Vector3d position_in_table = Eigen::Vector3d::Zero();      // m
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Identity() * 1e-6;  // m^2
  int num_cameras = 0;
  double reprojection_rms_px = 0.0;
};

// What the tracker has learnt (BallTracker::adaptation()).
struct BallAdaptation {
  int bounces = 0;           // bounce samples used
  int friction_samples = 0;  // of those, sliding ones used for the friction (kPhysical)
  int drag_samples = 0;      // segments used for the drag scale
  double drag_scale = 1.0;   // drag_kd in use over the configured one
  int spin_samples = 0;      // segments whose spin set the spin prior
  double noise_scale = 1.0;  // the observations' standard deviations in use over the stated
  double spin_prior_sigma_rad_s = 0.0;  // in use for new tracks
};

// Maps 1:1 onto ttvision.v1.BallState (ball/messages.h).
struct BallTrackState {
  uint64_t frame = 0;
  int64_t timestamp_ns = 0;
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  // m, table frame
  Eigen::Vector3d velocity = Eigen::Vector3d::Zero();  // m/s
  Eigen::Vector3d spin = Eigen::Vector3d::Zero();      // rad/s; meaningful when spin_valid
  bool spin_valid = false;
  bool measured = false;
  uint32_t track_id = 0;
  Eigen::Matrix3d position_covariance = Eigen::Matrix3d::Zero();  // m^2
  Eigen::Matrix3d velocity_covariance = Eigen::Matrix3d::Zero();  // (m/s)^2
  int num_cameras = 0;                                            // 0 when not measured
  double reprojection_rms_px = 0.0;
  // The modelled instant of a table bounce since the previous state of this track, if any.
  std::optional<int64_t> bounce_timestamp_ns;
};

class BallTracker {
 public:
  static Result<std::unique_ptr<BallTracker>> Create(const BallTrackerOptions& options);

  // Observations in time order (equal or later timestamps). Returns the state after the
  // update, or nullopt while a new track is still being confirmed (or the observation was
  // rejected as an outlier).
  std::optional<BallTrackState> Update(const BallObservation& observation);
  // A frame with no observation: the predicted state (measured=false) while a track lives,
  // else nullopt.
  std::optional<BallTrackState> Coast(uint64_t frame, int64_t timestamp_ns);
  // The current track's state predicted to `timestamp_ns` without changing the filter; nullopt
  // if no track.
  std::optional<BallTrackState> PredictTo(int64_t timestamp_ns) const;
  // Prediction from the current state: next bounce, path, hitting plane; nullopt if no track.
  std::optional<BallForecast> Forecast() const;

  bool has_track() const { return track_.has_value(); }
  // Ends the track and forgets the candidate and the frame clock: the next observation starts
  // afresh (time went back). What the session learnt (restitution, drag, spin prior) stays.
  void Restart();
  // New forecast options (hitting plane, path horizon) for the next forecasts; the track stays.
  void SetForecastOptions(const ForecastOptions& forecast) { options_.forecast = forecast; }
  const BallTrackerOptions& options() const { return options_; }
  // The flight and bounce model in use: options().model with the adapted coefficients.
  const FlightModel& model() const { return model_; }
  const BallAdaptation& adaptation() const { return adaptation_; }

 private:
  using Vector6d = Eigen::Matrix<double, 6, 1>;
  using Matrix6d = Eigen::Matrix<double, 6, 6>;

  struct Filter {
    int64_t timestamp_ns = 0;
    Vector6d x = Vector6d::Zero();  // position, velocity
    Matrix6d p = Matrix6d::Zero();
    Eigen::Vector3d spin = Eigen::Vector3d::Zero();
    std::optional<int64_t> bounce_ns;  // a bounce in the last prediction
  };
  struct ClockStamp {
    int64_t index = 0;
    int64_t ns = 0;
  };
  struct Candidate {
    std::vector<BallObservation> observations;  // consistent so far; a filter from two on
    std::vector<ClockStamp> stamps;
    std::optional<Filter> filter;
  };
  struct Track {
    uint32_t id = 0;
    Filter filter;
    uint64_t frame = 0;
    int64_t last_measured_ns = 0;
    int num_cameras = 0;
    double reprojection_rms_px = 0.0;
    bool measured = false;
    bool spin_valid = false;
    Eigen::Matrix3d spin_covariance = Eigen::Matrix3d::Identity();
    std::optional<int64_t> pending_bounce_ns;  // reported with the next state
    // The contact-free segment since the last bounce, for the spin fit; times relative to
    // origin_ns.
    int64_t origin_ns = 0;
    std::deque<TimedObservation> segment;
    std::deque<ClockStamp> stamps;  // the segment's frame indices and raw stamps
    bool segment_fitted = false;
    int observations = 0;  // accepted in this track
    // The newest fit of the segment: the state at its newest observation's regularised instant.
    struct Fitted {
      int64_t filter_ns = 0;     // the filter instant it belongs to
      int64_t reference_ns = 0;  // the state's instant
      FlightFit fit;
    };
    std::optional<Fitted> fitted;
    Eigen::Vector3d spin_prior_mean = Eigen::Vector3d::Zero();
    Eigen::Matrix3d spin_prior_covariance = Eigen::Matrix3d::Identity();
    // The latest spin fit's posterior (the incoming spin prior of a bounce's fit).
    std::optional<Eigen::Vector3d> fitted_spin;
    // A modelled bounce awaiting its outgoing observations (adaptation).
    struct Bounce {
      double time_s = 0.0;  // modelled contact, relative to origin_ns
      std::vector<TimedObservation> before;
      Eigen::Vector3d spin_in_mean = Eigen::Vector3d::Zero();
      Eigen::Matrix3d spin_in_covariance = Eigen::Matrix3d::Identity();
      Eigen::Vector3d spin_out_mean = Eigen::Vector3d::Zero();
      Eigen::Matrix3d spin_out_covariance = Eigen::Matrix3d::Identity();
    };
    std::optional<Bounce> bounce;
  };
  // A weighted mean with exponential forgetting and a prior (see the header comment).
  struct Estimate {
    double sum = 0.0;     // of weight * value
    double weight = 0.0;  // total
    void Add(double value, double w, double forgetting) {
      sum = forgetting * sum + w * value;
      weight = forgetting * weight + w;
    }
  };
  // Weighted least squares with forgetting and a prior, y = x^T beta (the linear model's axes).
  template <int N>
  struct Regression {
    Eigen::Matrix<double, N, N> information = Eigen::Matrix<double, N, N>::Zero();
    Eigen::Matrix<double, N, 1> vector = Eigen::Matrix<double, N, 1>::Zero();
    void Add(const Eigen::Matrix<double, N, 1>& x, double y, double w, double forgetting) {
      information = forgetting * information + w * x * x.transpose();
      vector = forgetting * vector + w * y * x;
    }
  };

  explicit BallTracker(const BallTrackerOptions& options);

  void Predict(Filter* filter, int64_t timestamp_ns) const;
  // Squared Mahalanobis distance of `observation` from the (predicted) filter.
  double Distance(const Filter& filter, const BallObservation& observation) const;
  // The observation's covariance and the stamps' jitter (frame clock) along the velocity.
  Eigen::Matrix3d MeasurementCovariance(const Filter& filter,
                                        const BallObservation& observation) const;
  void Correct(Filter* filter, const BallObservation& observation) const;
  // Feeds the candidate; returns true when it is confirmed.
  bool FeedCandidate(const BallObservation& observation, const ClockStamp& stamp);
  // The segment's times from the frame clock.
  void RefreshSegmentTimes(Track* track) const;
  void StartTrack(const BallObservation& observation);
  void AfterPredict(Track* track);
  void FitSpin(Track* track);
  // The spin prior's adaptation: a segment's fitted spin (at a bounce or the track's end).
  void SampleSpin(const Track& track);
  void EndTrack();
  // Adaptation: a bounce's fit once enough observations follow it, a segment's drag sample.
  void FitBounce(Track* track);
  void FitDrag(const std::vector<TimedObservation>& segment, const Track& track);
  std::optional<FlightFit> FitSide(const std::vector<TimedObservation>& side,
                                   double time_s,
                                   const Eigen::Vector3d& spin_mean,
                                   const Eigen::Matrix3d& spin_covariance,
                                   const AeroOptions& aero) const;
  void UpdateModel();
  bool InPlay(const Filter& filter) const;
  BallTrackState StateOf(const Track& track, const Filter& filter) const;
  // StateOf the current track, reporting (and clearing) its pending bounce.
  BallTrackState TakeState();

  BallTrackerOptions options_;
  FlightModel model_;  // options_.model with the adapted values
  BallAdaptation adaptation_;
  Estimate restitution_, friction_, drag_scale_, spin_variance_, noise_variance_;
  Regression<2> linear_x_, linear_z_;
  Regression<1> linear_y_;
  std::optional<Track> track_;
  Candidate candidate_;
  FrameClock clock_;
  uint32_t next_id_ = 1;
};

}  // namespace ttv::ball
