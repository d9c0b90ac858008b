// How well the tracker predicts recorded flights (ball/flight_set.h): `ttvision predict
// --flights DIR` and the cross-validation of `ttvision fit-flight`.
//
// Each flight runs through a fresh BallTracker, row by row, as `ttvision predict
// --observations` does. A prediction is issued at the sample nearest each horizon before each
// recorded bounce (within sample_tolerance_s, after the previous bounce), from the samples up
// to then; it is scored by the xy distance of its next_bounce from the recorded one (landing)
// and the difference of their instants (bounce time), and whether the landing lies inside its
// 95 % ellipse. The path is scored against the recorded positions (interpolated) at each lead
// after every sample with a prediction; the spin of every state before the first bounce
// against the measured spin, binned by the observed flight time (since the flight's first
// sample). Deterministic.
#pragma once

#include <Eigen/Core>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "ball/flight_set.h"
#include "ball/forecast.h"
#include "ball/tracker.h"
#include "core/status.h"

namespace ttv::ball {

struct FlightScoringOptions {
  std::vector<double> horizons_s = {0.1, 0.2, 0.3};   // before each bounce
  std::vector<double> path_leads_s = {0.1, 0.2, 0.3};  // ahead of each prediction
  double sample_tolerance_s = 0.005;
  double position_sigma_m = 0.0015;  // each coordinate of each row, as `predict`
  std::vector<double> spin_bins_s = {0.0, 0.05, 0.1, 0.2, 0.3};  // lower edges of flight time
  // One tracker for all the flights, in their order, a second apart, as a live session sees
  // one rig's balls: what it learns (noise, drag, table, spin prior) carries to the next
  // flights. Otherwise each flight starts a fresh tracker, as `predict --observations` does.
  bool session = false;

  Status Check() const;
};

struct HorizonScore {
  double horizon_s = 0.0;
  int bounces = 0;         // recorded bounces with a sample at this horizon
  int no_track = 0;        // ... where the tracker had no track yet (too few samples)
  int no_bounce = 0;       // ... where the forecast had no bounce
  int low_confidence = 0;  // predictions flagged low-confidence
  int covered = 0;         // landings inside the prediction's 95 % ellipse
  std::vector<double> landing_m;  // per predicted bounce
  std::vector<double> time_s;     // |predicted - recorded| instant
  // How long the ball had been seen when each prediction was issued: since the flight's first
  // sample, or since the previous bounce (s).
  std::vector<double> observed_s;
};

// The landing errors of the predictions issued after at least `seen_s` of observation.
std::vector<double> LandingSeenFor(const HorizonScore& horizon, double seen_s);

struct PathScore {
  double lead_s = 0.0;
  std::vector<double> error_m;  // 3D
};

struct SpinBin {
  double from_s = 0.0, to_s = 0.0;  // observed flight time
  std::vector<double> magnitude_error;  // | |w| - |w_measured| | / |w_measured|
  std::vector<double> direction_deg;    // angle between w and w_measured
  // The same for the parts perpendicular to the velocity (the Magnus force sees only those).
  std::vector<double> perpendicular_magnitude_error;
  std::vector<double> perpendicular_direction_deg;
};

struct FlightScores {
  int flights = 0;
  int bounces = 0;
  std::vector<HorizonScore> horizons;
  std::vector<PathScore> paths;
  std::vector<SpinBin> spin;
};

// A prediction issued at a horizon, for plots.
struct HorizonPrediction {
  double horizon_s = 0.0;
  size_t bounce = 0;  // index into the flight's bounces
  double t = 0.0;     // the sample's time, s
  BallForecast forecast;
};
struct FlightTrace {
  std::string name;
  std::vector<HorizonPrediction> predictions;
};

// Adds `other`'s samples to `scores` (the folds of a cross-validation).
void MergeScores(const FlightScores& other, FlightScores* scores);

// `progress(done)` after each flight, if set.
Result<FlightScores> ScoreFlights(const BallTrackerOptions& tracker,
                                  const FlightScoringOptions& options,
                                  const std::vector<RecordedFlight>& flights,
                                  std::vector<FlightTrace>* traces = nullptr,
                                  const std::function<void(int)>& progress = {});

double MedianOf(std::vector<double> values);  // NaN when empty

// The scores as JSON (medians, 90th percentiles, counts, coverage), one object.
std::string FlightScoresJson(const FlightScores& scores);
// A human summary, a few lines.
std::string FlightScoresText(const FlightScores& scores);

// An SVG picture of up to `max_flights` flights that have predictions: per flight a top view
// (x-y) and a side view (x-z) with the recorded samples, the recorded bounces, and each
// horizon's predicted path, predicted bounce and 95 % ellipse.
std::string FlightPlotSvg(const std::vector<RecordedFlight>& flights,
                          const std::vector<FlightTrace>& traces,
                          int max_flights);

// An SVG picture of the scores alone (no recorded positions): per horizon the cumulative
// distribution of the landing errors (0-100 mm), all predictions and those seen for 0.1 s or
// more, with the medians and the 95 % ellipses' coverage in the legend.
std::string FlightErrorPlotSvg(const FlightScores& scores, const std::string& title);

}  // namespace ttv::ball
