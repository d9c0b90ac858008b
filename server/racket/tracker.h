// Racket pose tracking: the discrete Kalman filter of the racket seed paper, section 3.3, over
// the 15 states of eq. (15), X = [p, p_dot, p_ddot, n, n_dot], from one 3D pose measurement
// per frame (the racket's pose from the stereo detector, fused over the cameras).
//
// - p: the centre of the red face (m, table frame); n = (a, b, c): the unit normal out of the
//   red face (CONTRACTS.md "Racket"). Time is the measurements' timestamp_ns; the step dt is
//   variable (any timestamps, in order).
// - Prediction, eqs. (16)-(18): p' = p + p_dot dt + p_ddot dt^2 / 2, p_dot' = p_dot + p_ddot dt,
//   p_ddot' = p_ddot, n' = n + n_dot dt, n_dot' = n_dot. Process noise, the exact
//   continuous-time discretisation: white jerk of spectral density jerk_psd (m^2/s^5) on each
//   position axis (Q = q [dt^5/20 dt^4/8 dt^3/6; dt^4/8 dt^3/3 dt^2/2; dt^3/6 dt^2/2 dt]) and
//   white d^2n/dt^2 of density normal_accel_psd (1/s^3) on each normal component
//   (Q = q [dt^3/3 dt^2/2; dt^2/2 dt]).
// - Update: z = [p, n] with the measurement's own position_sigma_m and normal_sigma_rad
//   (isotropic per axis). Before it (on the prediction) and after it, n is renormalised, n_dot
//   loses its component along n, and the covariance goes through the same map's Jacobian.
// - Tracks: a measurement starts a new track (new track_id, the state = the measurement, zero
//   velocity and acceleration with initial_*_sigma) when there is no live track, when the last
//   accepted measurement is more than max_coast_s old, or when it fails the gate: its position
//   is more than max_position_jump_m from the prediction, its normal more than
//   max_normal_jump_deg from the predicted one, or the squared Mahalanobis distance of the
//   6-vector innovation [p, n] (covariance H P H^T + R) exceeds gate_chi2. A racket that is
//   seen again after an occlusion of up to max_coast_s keeps its track.
// - Order: a measurement older than the filter's state is ignored (the filter is unchanged);
//   Update then returns the live track's state at the measurement's instant with
//   measured = false (or, with no live track, an empty state with track_id = 0). So is a
//   measurement with non-finite values or a normal of (near) zero length. Equal timestamps are
//   accepted (dt = 0).
// - Tip and full orientation: the tip is not in the filter. A measured tip (re-orthogonalised
//   against the filtered normal) replaces the carried one; without one, the carried tip turns
//   with the normal by the minimal rotation that takes the previous normal to the new one (also
//   in Coast and PredictTo). orientation_valid holds while a tip is carried and the last
//   measured one is at most max_coast_s old; orientation = table_from_racket with z = normal,
//   x = tip, y = z x x (CONTRACTS.md).
// - Outputs: normal is unit (a coasted n is reported normalised), normal_rate is d n / dt of
//   that unit normal (perpendicular to it), angular_velocity = n x n_dot, the rotation rate
//   that moves n (the spin about n is unobservable). `measured` (CONTRACTS.md): true only for
//   the state returned by an accepted measurement. Coasted and predicted states have
//   num_cameras = 0, face = kUnknown and the last accepted measurement's confidence.
//
// Not thread-safe; one tracker per racket stream.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <memory>
#include <optional>

#include "core/status.h"

namespace ttv::racket {

// Which side of the racket the cameras see; values as ttvision.v1.RacketFace.
enum class RacketFace { kUnknown = 0, kRed = 1, kBlack = 2 };
// How a measured pose was found (ttvision.v1.RacketPoseMethod).
enum class RacketPoseMethod { kNone = 0, kModelFit = 1, kPaperMatching = 2 };

// One fused 3D pose measurement.
struct RacketMeasurement {
  uint64_t frame = 0;
  int64_t timestamp_ns = 0;                            // the instant it refers to
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  // m, table frame
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();   // unit, out of the red face
  std::optional<Eigen::Vector3d> tip;  // unit, perpendicular to normal: handle -> tip, if known
  double position_sigma_m = 0.002;     // 1-sigma per axis
  double normal_sigma_rad = 0.02;      // 1-sigma per axis of the normal
  int num_cameras = 0;
  float confidence = 1.f;
  RacketFace face = RacketFace::kRed;
  RacketPoseMethod method = RacketPoseMethod::kModelFit;
  int colour = 0;  // the coloured face's rubber colour (racket::RubberColourName)
};

// Maps onto ttvision.v1.RacketPose.
struct RacketTrackState {
  uint64_t frame = 0;
  int64_t timestamp_ns = 0;
  Eigen::Vector3d position = Eigen::Vector3d::Zero();          // m, table frame
  Eigen::Vector3d velocity = Eigen::Vector3d::Zero();          // m/s
  Eigen::Vector3d acceleration = Eigen::Vector3d::Zero();      // m/s^2
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();           // unit, out of the red face
  Eigen::Vector3d normal_rate = Eigen::Vector3d::Zero();       // d n / dt, 1/s, perpendicular to n
  Eigen::Vector3d angular_velocity = Eigen::Vector3d::Zero();  // rad/s, n x n_dot
  bool orientation_valid = false;  // a tip direction is known (measured now or carried)
  Eigen::Quaterniond orientation = Eigen::Quaterniond::Identity();  // table_from_racket, if valid
  Eigen::Matrix3d position_covariance = Eigen::Matrix3d::Zero();    // m^2
  bool measured = false;  // true for the state returned by an accepted measurement
  uint32_t track_id = 0;  // 1, 2, ...; 0: no track
  int num_cameras = 0;    // 0 when not measured
  float confidence = 0.f;
  RacketFace face = RacketFace::kUnknown;
  RacketPoseMethod method = RacketPoseMethod::kNone;  // kNone when not measured
  int colour = -1;  // of the coloured face when measured from it, else -1
};

struct RacketTrackerOptions {
  // Process noise, tuned on sim/stroke.h strokes ("club", "pro") and static poses at 150 fps
  // with 1 mm per axis and 0.6 deg per axis of noise: filtered / raw RMS error 0.87 (position)
  // and 0.82 (normal) for static poses held 0.2 s, 0.92 and 0.81 at racket speeds >= 3 m/s.
  // A lower jerk_psd smooths a still racket more but lags through a stroke (1e3: 0.81 static,
  // 1.4 at >= 3 m/s); a lower normal_accel_psd lags a fast turn of the face (300 keeps a
  // 400 rad/s^2 turn to 20 rad/s at the raw error).
  double jerk_psd = 1e4;            // m^2/s^5, white jerk per position axis
  double normal_accel_psd = 300.0;  // 1/s^3, white d^2 n / dt^2 per normal component
  // Gate (header comment): any of the three starts a new track.
  double max_position_jump_m = 0.25;
  double max_normal_jump_deg = 60.0;
  // Squared Mahalanobis distance of the 6-vector innovation [p, n]. The simulator's strokes
  // stay below about 100; a still racket (1 mm, 0.6 deg noise) that jumps 5 cm or turns 25 deg
  // exceeds 400 (smaller jumps are followed within the track).
  double gate_chi2 = 400.0;
  double max_coast_s = 0.1;  // no accepted measurement for this long: the track ends
  // A new track's prior, per axis (its position and normal are the measurement's).
  double initial_velocity_sigma_mps = 3.0;
  double initial_acceleration_sigma_mps2 = 30.0;
  double initial_normal_rate_sigma_per_s = 5.0;

  Status Check() const;
};

class RacketTracker {
 public:
  static Result<std::unique_ptr<RacketTracker>> Create(const RacketTrackerOptions& options);

  // Accepts the measurement (or starts a new track from it); returns the filtered state at its
  // instant with measured = true. An ignored measurement (header comment) gives measured = false.
  RacketTrackState Update(const RacketMeasurement& measurement);
  // A frame without a measurement: the prediction at `timestamp_ns` (the filter advances to it)
  // with measured = false; nullopt when there is no track, or when the last accepted
  // measurement is more than max_coast_s old (the track ends). A `timestamp_ns` older than the
  // filter's state leaves the filter as it is.
  std::optional<RacketTrackState> Coast(uint64_t frame, int64_t timestamp_ns);
  // The live track's state predicted (or, for an earlier instant, extrapolated back) to
  // `timestamp_ns` without changing the filter; nullopt when there is no live track then.
  std::optional<RacketTrackState> PredictTo(int64_t timestamp_ns) const;

  // A track exists (one that outlived max_coast_s ends at the next Update or Coast).
  bool has_track() const { return track_.has_value(); }
  // Ends the track; the next one gets a new track_id.
  void Reset() { track_.reset(); }
  const RacketTrackerOptions& options() const { return options_; }

 private:
  using Vector15d = Eigen::Matrix<double, 15, 1>;
  using Matrix15d = Eigen::Matrix<double, 15, 15>;

  struct Filter {
    int64_t timestamp_ns = 0;
    Vector15d x = Vector15d::Zero();  // [p, p_dot, p_ddot, n, n_dot], eq. (15)
    Matrix15d p = Matrix15d::Identity();
  };
  struct Track {
    uint32_t id = 0;
    Filter filter;
    uint64_t frame = 0;
    int64_t last_measured_ns = 0;
    float confidence = 0.f;
    // The carried tip, perpendicular to tip_normal (the filter's unit normal it was turned to).
    std::optional<Eigen::Vector3d> tip;
    Eigen::Vector3d tip_normal = Eigen::Vector3d::UnitZ();
    int64_t last_tip_ns = 0;
  };

  explicit RacketTracker(const RacketTrackerOptions& options) : options_(options) {}

  void Predict(Filter* filter, int64_t timestamp_ns) const;
  // Puts n back onto the unit sphere (header comment).
  static void Normalize(Filter* filter);
  void Correct(Filter* filter, const RacketMeasurement& measurement) const;
  // Whether the measurement passes the gate of the filter predicted to its instant.
  bool InGate(const Filter& predicted, const RacketMeasurement& measurement) const;
  void StartTrack(const RacketMeasurement& measurement);
  bool Live(const Track& track, int64_t timestamp_ns) const;
  // The carried tip turned to the filter's normal, if it is still valid at the filter's time.
  std::optional<Eigen::Vector3d> TipAt(const Track& track, const Filter& filter) const;
  // Turns the track's tip to its filter's normal (or drops it when it expired).
  void CarryTip(Track* track) const;
  RacketTrackState StateOf(const Track& track, const Filter& filter) const;

  RacketTrackerOptions options_;
  std::optional<Track> track_;
  uint32_t next_id_ = 1;
};

}  // namespace ttv::racket
