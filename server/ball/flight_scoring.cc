#include "ball/flight_scoring.h"

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>

namespace ttv::ball {
namespace {

constexpr double kChi2Two95 = 5.991;  // 95 % of a 2-dof chi-square

double Quantile(std::vector<double> values, double q) {
  if (values.empty()) return std::numeric_limits<double>::quiet_NaN();
  std::sort(values.begin(), values.end());
  const size_t i = std::min(values.size() - 1, static_cast<size_t>(q * static_cast<double>(values.size())));
  return values[i];
}

// The recorded position at `t` (linear between the neighbouring samples), if recorded.
std::optional<Eigen::Vector3d> RecordedAt(const RecordedFlight& flight, double t) {
  const auto it = std::lower_bound(flight.t.begin(), flight.t.end(), t);
  if (it == flight.t.end()) return std::nullopt;
  const size_t k = static_cast<size_t>(it - flight.t.begin());
  if (flight.t[k] == t) return flight.position[k];
  if (k == 0) return std::nullopt;
  const double t0 = flight.t[k - 1], t1 = flight.t[k];
  if (t1 - t0 > 0.02) return std::nullopt;
  const double f = (t - t0) / (t1 - t0);
  return flight.position[k - 1] + f * (flight.position[k] - flight.position[k - 1]);
}

// The forecast path at `t` ns (linear between its points), if within it.
std::optional<Eigen::Vector3d> PathAt(const BallForecast& forecast, int64_t t_ns) {
  const std::vector<TimedPosition>& path = forecast.path;
  for (size_t i = 0; i + 1 < path.size(); ++i) {
    if (path[i].timestamp_ns <= t_ns && t_ns <= path[i + 1].timestamp_ns) {
      const double f = static_cast<double>(t_ns - path[i].timestamp_ns) /
                       static_cast<double>(path[i + 1].timestamp_ns - path[i].timestamp_ns);
      return path[i].position + f * (path[i + 1].position - path[i].position);
    }
  }
  return std::nullopt;
}

double AngleDeg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  const double n = a.norm() * b.norm();
  if (!(n > 0.0)) return 180.0;
  return std::acos(std::clamp(a.dot(b) / n, -1.0, 1.0)) * 180.0 / M_PI;
}

std::string Number(double value, const char* format = "%.6g") {
  if (!std::isfinite(value)) return "null";
  char text[48];
  std::snprintf(text, sizeof text, format, value);
  return text;
}

}  // namespace

Status FlightScoringOptions::Check() const {
  for (double h : horizons_s) {
    if (!(h > 0.0)) return Status::BadField("horizons_s", "must be positive");
  }
  for (double h : path_leads_s) {
    if (!(h > 0.0)) return Status::BadField("path_leads_s", "must be positive");
  }
  TTV_OPTION_GT(sample_tolerance_s, 0.0);
  TTV_OPTION_GT(position_sigma_m, 0.0);
  if (spin_bins_s.empty() || !std::is_sorted(spin_bins_s.begin(), spin_bins_s.end())) {
    return Status::BadField("spin_bins_s", "must be increasing lower edges");
  }
  return Status::Ok();
}

double MedianOf(std::vector<double> values) { return Quantile(std::move(values), 0.5); }

std::vector<double> LandingSeenFor(const HorizonScore& horizon, double seen_s) {
  std::vector<double> out;
  for (size_t i = 0; i < horizon.landing_m.size() && i < horizon.observed_s.size(); ++i) {
    if (horizon.observed_s[i] >= seen_s) out.push_back(horizon.landing_m[i]);
  }
  return out;
}

void MergeScores(const FlightScores& other, FlightScores* scores) {
  if (scores->horizons.empty()) {
    *scores = other;
    return;
  }
  scores->flights += other.flights;
  scores->bounces += other.bounces;
  for (size_t i = 0; i < scores->horizons.size() && i < other.horizons.size(); ++i) {
    HorizonScore& a = scores->horizons[i];
    const HorizonScore& b = other.horizons[i];
    a.bounces += b.bounces;
    a.no_track += b.no_track;
    a.no_bounce += b.no_bounce;
    a.low_confidence += b.low_confidence;
    a.covered += b.covered;
    a.landing_m.insert(a.landing_m.end(), b.landing_m.begin(), b.landing_m.end());
    a.time_s.insert(a.time_s.end(), b.time_s.begin(), b.time_s.end());
    a.observed_s.insert(a.observed_s.end(), b.observed_s.begin(), b.observed_s.end());
  }
  for (size_t i = 0; i < scores->paths.size() && i < other.paths.size(); ++i) {
    std::vector<double>& e = scores->paths[i].error_m;
    e.insert(e.end(), other.paths[i].error_m.begin(), other.paths[i].error_m.end());
  }
  for (size_t i = 0; i < scores->spin.size() && i < other.spin.size(); ++i) {
    SpinBin& a = scores->spin[i];
    const SpinBin& b = other.spin[i];
    for (auto [to, from] : {std::pair{&a.magnitude_error, &b.magnitude_error},
                            std::pair{&a.direction_deg, &b.direction_deg},
                            std::pair{&a.perpendicular_magnitude_error,
                                      &b.perpendicular_magnitude_error},
                            std::pair{&a.perpendicular_direction_deg,
                                      &b.perpendicular_direction_deg}}) {
      to->insert(to->end(), from->begin(), from->end());
    }
  }
}

Result<FlightScores> ScoreFlights(const BallTrackerOptions& tracker_options,
                                  const FlightScoringOptions& options,
                                  const std::vector<RecordedFlight>& flights,
                                  std::vector<FlightTrace>* traces,
                                  const std::function<void(int)>& progress) {
  TTV_RETURN_IF_ERROR(options.Check());
  FlightScores scores;
  for (double h : options.horizons_s) scores.horizons.push_back(HorizonScore{h});
  for (double lead : options.path_leads_s) scores.paths.push_back(PathScore{lead, {}});
  for (size_t i = 0; i < options.spin_bins_s.size(); ++i) {
    SpinBin bin;
    bin.from_s = options.spin_bins_s[i];
    bin.to_s = i + 1 < options.spin_bins_s.size() ? options.spin_bins_s[i + 1]
                                                   : std::numeric_limits<double>::infinity();
    scores.spin.push_back(bin);
  }
  const double variance = options.position_sigma_m * options.position_sigma_m;
  int done = 0;
  std::unique_ptr<BallTracker> tracker_of_session;
  double offset_s = 0.0;  // the session's clock minus the flight's
  double session_end_s = -std::numeric_limits<double>::infinity();
  uint64_t frame = 0;
  for (const RecordedFlight& flight : flights) {
    if (!options.session || !tracker_of_session) {
      Result<std::unique_ptr<BallTracker>> created = BallTracker::Create(tracker_options);
      if (!created.ok()) return created.status();
      tracker_of_session = std::move(*created);
    }
    BallTracker& tracker = *tracker_of_session;
    if (options.session && !flight.t.empty()) {
      offset_s = std::max(0.0, session_end_s + 1.0 - flight.t.front());
      session_end_s = flight.t.back() + offset_s;
    }
    std::vector<std::optional<BallForecast>> forecasts(flight.t.size());
    const double first_bounce =
        flight.bounces.empty() ? std::numeric_limits<double>::infinity() : flight.bounces[0].t;
    for (size_t i = 0; i < flight.t.size(); ++i) {
      BallObservation observation;
      observation.frame = frame++;
      observation.timestamp_ns = static_cast<int64_t>(std::llround((flight.t[i] + offset_s) * 1e9));
      observation.position_in_table = flight.position[i];
      observation.covariance = Eigen::Matrix3d::Identity() * variance;
      std::optional<BallTrackState> state = tracker.Update(observation);
      if (!state && tracker.has_track()) state = tracker.PredictTo(observation.timestamp_ns);
      if (!state) continue;
      forecasts[i] = tracker.Forecast();
      // Spin against the measured one, before the first bounce.
      if (flight.spin && flight.spin->norm() > 1.0 && flight.t[i] < first_bounce - 0.005) {
        const double flown = flight.t[i] - flight.t.front();
        for (SpinBin& bin : scores.spin) {
          if (flown < bin.from_s || flown >= bin.to_s) continue;
          const Eigen::Vector3d& w = state->spin;
          const Eigen::Vector3d& m = *flight.spin;
          bin.magnitude_error.push_back(std::abs(w.norm() - m.norm()) / m.norm());
          bin.direction_deg.push_back(AngleDeg(w, m));
          const Eigen::Vector3d u = state->velocity.normalized();
          const Eigen::Vector3d wp = w - w.dot(u) * u, mp = m - m.dot(u) * u;
          if (mp.norm() > 1.0) {
            bin.perpendicular_magnitude_error.push_back(std::abs(wp.norm() - mp.norm()) / mp.norm());
            bin.perpendicular_direction_deg.push_back(AngleDeg(wp, mp));
          }
        }
      }
    }
    ++scores.flights;
    scores.bounces += static_cast<int>(flight.bounces.size());
    FlightTrace trace;
    trace.name = flight.name;
    for (size_t b = 0; b < flight.bounces.size(); ++b) {
      const RecordedBounce& bounce = flight.bounces[b];
      const double previous = b == 0 ? -std::numeric_limits<double>::infinity()
                                     : flight.bounces[b - 1].t;
      for (HorizonScore& horizon : scores.horizons) {
        const double target = bounce.t - horizon.horizon_s;
        size_t j = 0;
        double best = std::numeric_limits<double>::infinity();
        for (size_t i = 0; i < flight.t.size(); ++i) {
          if (std::abs(flight.t[i] - target) < best) {
            best = std::abs(flight.t[i] - target);
            j = i;
          }
        }
        if (flight.t.empty() || best > options.sample_tolerance_s || flight.t[j] <= previous) {
          continue;
        }
        ++horizon.bounces;
        if (!forecasts[j]) {
          ++horizon.no_track;
          continue;
        }
        const BallForecast& forecast = *forecasts[j];
        if (!forecast.next_bounce) {
          ++horizon.no_bounce;
          continue;
        }
        horizon.low_confidence += forecast.low_confidence ? 1 : 0;
        const Eigen::Vector2d d = forecast.next_bounce->position.head<2>() - bounce.position.head<2>();
        horizon.landing_m.push_back(d.norm());
        horizon.time_s.push_back(
            std::abs(static_cast<double>(forecast.next_bounce->timestamp_ns) * 1e-9 - offset_s -
                     bounce.t));
        horizon.observed_s.push_back(flight.t[j] - std::max(previous, flight.t.front()));
        const Eigen::Matrix2d c = forecast.next_bounce_covariance.topLeftCorner<2, 2>();
        const Eigen::Matrix2d ci = c.inverse();
        if (c.determinant() > 0.0 && d.dot(ci * d) <= kChi2Two95) ++horizon.covered;
        trace.predictions.push_back({horizon.horizon_s, b, flight.t[j], forecast});
      }
    }
    for (size_t j = 0; j < flight.t.size(); ++j) {
      if (!forecasts[j]) continue;
      for (PathScore& path : scores.paths) {
        const std::optional<Eigen::Vector3d> recorded = RecordedAt(flight, flight.t[j] + path.lead_s);
        const std::optional<Eigen::Vector3d> predicted = PathAt(
            *forecasts[j], forecasts[j]->timestamp_ns + static_cast<int64_t>(std::llround(path.lead_s * 1e9)));
        if (recorded && predicted) path.error_m.push_back((*recorded - *predicted).norm());
      }
    }
    if (traces) traces->push_back(std::move(trace));
    if (progress) progress(++done);
  }
  return scores;
}

std::string FlightScoresJson(const FlightScores& scores) {
  std::ostringstream out;
  out << "{\"flights\": " << scores.flights << ", \"bounces\": " << scores.bounces
      << ", \"horizons\": [";
  for (size_t i = 0; i < scores.horizons.size(); ++i) {
    const HorizonScore& h = scores.horizons[i];
    const int predicted = static_cast<int>(h.landing_m.size());
    out << (i ? ", " : "") << "{\"horizon_s\": " << Number(h.horizon_s)
        << ", \"bounces\": " << h.bounces << ", \"predicted\": " << predicted
        << ", \"no_track\": " << h.no_track << ", \"no_bounce\": " << h.no_bounce
        << ", \"low_confidence\": " << h.low_confidence
        << ", \"landing_median_m\": " << Number(MedianOf(h.landing_m))
        << ", \"landing_p90_m\": " << Number(Quantile(h.landing_m, 0.9))
        << ", \"bounce_time_median_s\": " << Number(MedianOf(h.time_s))
        << ", \"bounce_time_p90_s\": " << Number(Quantile(h.time_s, 0.9))
        << ", \"coverage_95\": "
        << Number(predicted ? static_cast<double>(h.covered) / predicted : NAN)
        << ", \"seen_0_1_s\": {\"predicted\": " << LandingSeenFor(h, 0.1).size()
        << ", \"landing_median_m\": " << Number(MedianOf(LandingSeenFor(h, 0.1))) << "}}";
  }
  out << "], \"paths\": [";
  for (size_t i = 0; i < scores.paths.size(); ++i) {
    const PathScore& p = scores.paths[i];
    out << (i ? ", " : "") << "{\"lead_s\": " << Number(p.lead_s)
        << ", \"samples\": " << p.error_m.size()
        << ", \"median_m\": " << Number(MedianOf(p.error_m))
        << ", \"p90_m\": " << Number(Quantile(p.error_m, 0.9)) << "}";
  }
  out << "], \"spin\": [";
  for (size_t i = 0; i < scores.spin.size(); ++i) {
    const SpinBin& s = scores.spin[i];
    out << (i ? ", " : "") << "{\"from_s\": " << Number(s.from_s)
        << ", \"to_s\": " << Number(s.to_s) << ", \"samples\": " << s.magnitude_error.size()
        << ", \"magnitude_error_median\": " << Number(MedianOf(s.magnitude_error))
        << ", \"direction_median_deg\": " << Number(MedianOf(s.direction_deg))
        << ", \"perpendicular_magnitude_error_median\": "
        << Number(MedianOf(s.perpendicular_magnitude_error))
        << ", \"perpendicular_direction_median_deg\": "
        << Number(MedianOf(s.perpendicular_direction_deg)) << "}";
  }
  out << "]}";
  return out.str();
}

std::string FlightScoresText(const FlightScores& scores) {
  std::ostringstream out;
  out << scores.flights << " flights, " << scores.bounces << " recorded bounces\n";
  for (const HorizonScore& h : scores.horizons) {
    const size_t n = h.landing_m.size();
    out << "  " << Number(h.horizon_s * 1000, "%.0f") << " ms before the bounce: " << n
        << " of " << h.bounces << " predicted (" << h.no_track << " no track yet, "
        << h.no_bounce << " no bounce); landing median "
        << Number(MedianOf(h.landing_m) * 1000, "%.1f") << " mm (p90 "
        << Number(Quantile(h.landing_m, 0.9) * 1000, "%.1f") << "), bounce time median "
        << Number(MedianOf(h.time_s) * 1000, "%.1f") << " ms; 95 % ellipse holds "
        << Number(n ? 100.0 * h.covered / static_cast<double>(n) : NAN, "%.1f")
        << " %; seen for 0.1 s or more: " << LandingSeenFor(h, 0.1).size() << ", landing median "
        << Number(MedianOf(LandingSeenFor(h, 0.1)) * 1000, "%.1f") << " mm\n";
  }
  for (const PathScore& p : scores.paths) {
    out << "  path +" << Number(p.lead_s, "%.1f") << " s: median "
        << Number(MedianOf(p.error_m) * 1000, "%.1f") << " mm (p90 "
        << Number(Quantile(p.error_m, 0.9) * 1000, "%.1f") << ", " << p.error_m.size()
        << " samples)\n";
  }
  for (const SpinBin& s : scores.spin) {
    if (s.magnitude_error.empty()) continue;
    out << "  spin after " << Number(s.from_s, "%.2f")
        << (std::isfinite(s.to_s) ? "-" + Number(s.to_s, "%.2f") : std::string(" s or more"))
        << (std::isfinite(s.to_s) ? " s" : "") << " of flight: magnitude error median "
        << Number(MedianOf(s.magnitude_error) * 100, "%.0f") << " %, direction "
        << Number(MedianOf(s.direction_deg), "%.0f") << " deg (perpendicular to the velocity: "
        << Number(MedianOf(s.perpendicular_magnitude_error) * 100, "%.0f") << " %, "
        << Number(MedianOf(s.perpendicular_direction_deg), "%.0f") << " deg; "
        << s.magnitude_error.size() << " states)\n";
  }
  return out.str();
}

std::string FlightPlotSvg(const std::vector<RecordedFlight>& flights,
                          const std::vector<FlightTrace>& traces,
                          int max_flights) {
  // Flights with a prediction at every horizon first, then the rest, up to max_flights.
  std::vector<size_t> chosen;
  for (int pass = 0; pass < 2; ++pass) {
    for (size_t i = 0; i < traces.size() && static_cast<int>(chosen.size()) < max_flights; ++i) {
      const size_t n = traces[i].predictions.size();
      if ((pass == 0 && n >= 3) || (pass == 1 && n > 0 && n < 3)) chosen.push_back(i);
    }
  }
  const int panel_w = 420, panel_h = 200, margin = 30;
  const int width = 2 * panel_w + 3 * margin;
  const int height = static_cast<int>(chosen.size()) * (2 * panel_h + 2 * margin) + margin + 20;
  std::ostringstream svg;
  svg << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << width << "\" height=\"" << height
      << "\" font-family=\"sans-serif\" font-size=\"11\">\n<rect width=\"100%\" height=\"100%\" "
         "fill=\"white\"/>\n";
  const char* colours[] = {"#d62728", "#2ca02c", "#1f77b4", "#9467bd"};
  svg << "<text x=\"" << margin << "\" y=\"16\">Recorded samples (grey), recorded bounces (black "
         "+); predictions 100 ms (red), 200 ms (green), 300 ms (blue) before the bounce: path, "
         "bounce (o) and 95 % ellipse. Left: top view x-y, right: side view x-z (m).</text>\n";
  for (size_t row = 0; row < chosen.size(); ++row) {
    const FlightTrace& trace = traces[chosen[row]];
    const RecordedFlight* flight = nullptr;
    for (const RecordedFlight& f : flights) {
      if (f.name == trace.name) flight = &f;
    }
    if (!flight) continue;
    const int top = 30 + static_cast<int>(row) * (2 * panel_h + 2 * margin);
    // Bounds over the samples.
    double x0 = 1e9, x1 = -1e9, y0 = 1e9, y1 = -1e9, z0 = 0.0, z1 = -1e9;
    for (const Eigen::Vector3d& p : flight->position) {
      x0 = std::min(x0, p.x()), x1 = std::max(x1, p.x());
      y0 = std::min(y0, p.y()), y1 = std::max(y1, p.y());
      z1 = std::max(z1, p.z());
    }
    x0 -= 0.1, x1 += 0.1, y0 -= 0.1, y1 += 0.1, z1 += 0.05;
    for (int view = 0; view < 2; ++view) {
      const int left = margin + view * (panel_w + margin);
      const double v0 = view == 0 ? y0 : z0, v1 = view == 0 ? y1 : z1;
      const double scale = std::min(panel_w / (x1 - x0), 2.0 * panel_h / (v1 - v0));
      const auto px = [&](double x) { return left + (x - x0) * scale; };
      const auto py = [&](double v) { return top + 2 * panel_h - (v - v0) * scale; };
      const auto coordinate = [&](const Eigen::Vector3d& p) { return view == 0 ? p.y() : p.z(); };
      svg << "<rect x=\"" << left << "\" y=\"" << top << "\" width=\"" << panel_w
          << "\" height=\"" << 2 * panel_h << "\" fill=\"none\" stroke=\"#ccc\"/>\n";
      svg << "<text x=\"" << left + 4 << "\" y=\"" << top + 12 << "\">" << trace.name
          << (view == 0 ? " top (x-y)" : " side (x-z)") << "</text>\n";
      for (const Eigen::Vector3d& p : flight->position) {
        svg << "<circle cx=\"" << Number(px(p.x()), "%.1f") << "\" cy=\""
            << Number(py(coordinate(p)), "%.1f") << "\" r=\"1.5\" fill=\"#999\"/>\n";
      }
      for (const RecordedBounce& b : flight->bounces) {
        const double cx = px(b.position.x()), cy = py(coordinate(b.position));
        svg << "<path d=\"M" << Number(cx - 5, "%.1f") << " " << Number(cy, "%.1f") << "h10M"
            << Number(cx, "%.1f") << " " << Number(cy - 5, "%.1f")
            << "v10\" stroke=\"black\" stroke-width=\"1.5\"/>\n";
      }
      for (const HorizonPrediction& p : trace.predictions) {
        const int c = std::clamp(static_cast<int>(std::lround(p.horizon_s * 10)) - 1, 0, 3);
        svg << "<polyline fill=\"none\" stroke=\"" << colours[c] << "\" stroke-width=\"1\" points=\"";
        const int64_t end_ns = p.forecast.next_bounce
                                   ? p.forecast.next_bounce->timestamp_ns + 100'000'000
                                   : p.forecast.timestamp_ns + 400'000'000;
        for (const TimedPosition& q : p.forecast.path) {
          if (q.timestamp_ns > end_ns) break;
          svg << Number(px(q.position.x()), "%.1f") << "," << Number(py(coordinate(q.position)), "%.1f")
              << " ";
        }
        svg << "\"/>\n";
        if (p.forecast.next_bounce) {
          const Eigen::Vector3d& b = p.forecast.next_bounce->position;
          svg << "<circle cx=\"" << Number(px(b.x()), "%.1f") << "\" cy=\""
              << Number(py(coordinate(b)), "%.1f") << "\" r=\"3\" fill=\"none\" stroke=\""
              << colours[c] << "\"/>\n";
          if (view == 0) {
            // The 95 % ellipse of (x, y).
            const Eigen::Matrix2d cov = p.forecast.next_bounce_covariance.topLeftCorner<2, 2>();
            const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eigen(cov);
            if (eigen.info() == Eigen::Success && eigen.eigenvalues().minCoeff() > 0.0) {
              const double k = std::sqrt(kChi2Two95);
              const Eigen::Vector2d axis = eigen.eigenvectors().col(1);
              const double angle = std::atan2(-axis.y(), axis.x()) * 180.0 / M_PI;
              svg << "<ellipse cx=\"" << Number(px(b.x()), "%.1f") << "\" cy=\""
                  << Number(py(b.y()), "%.1f") << "\" rx=\""
                  << Number(k * std::sqrt(eigen.eigenvalues()[1]) * scale, "%.1f") << "\" ry=\""
                  << Number(k * std::sqrt(eigen.eigenvalues()[0]) * scale, "%.1f")
                  << "\" transform=\"rotate(" << Number(angle, "%.1f") << " "
                  << Number(px(b.x()), "%.1f") << " " << Number(py(b.y()), "%.1f")
                  << ")\" fill=\"none\" stroke=\"" << colours[c] << "\" stroke-dasharray=\"3,2\"/>\n";
            }
          }
        }
      }
    }
  }
  svg << "</svg>\n";
  return svg.str();
}

std::string FlightErrorPlotSvg(const FlightScores& scores, const std::string& title) {
  const int width = 1040, height = 400, left = 60, right = 420, top = 40, bottom = 50;
  const double max_mm = 100.0;
  const int plot_w = width - left - right, plot_h = height - top - bottom;
  const auto px = [&](double mm) { return left + std::min(mm, max_mm) / max_mm * plot_w; };
  const auto py = [&](double fraction) { return top + (1.0 - fraction) * plot_h; };
  std::ostringstream svg;
  svg << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << width << "\" height=\"" << height
      << "\" font-family=\"sans-serif\" font-size=\"12\">\n<rect width=\"100%\" height=\"100%\" "
         "fill=\"white\"/>\n";
  svg << "<text x=\"" << left << "\" y=\"22\" font-size=\"14\">" << title << "</text>\n";
  for (int k = 0; k <= 10; ++k) {
    const double mm = k * 10.0, f = k / 10.0;
    svg << "<line x1=\"" << px(mm) << "\" y1=\"" << top << "\" x2=\"" << px(mm) << "\" y2=\""
        << top + plot_h << "\" stroke=\"#eee\"/>\n<line x1=\"" << left << "\" y1=\"" << py(f)
        << "\" x2=\"" << left + plot_w << "\" y2=\"" << py(f) << "\" stroke=\"#eee\"/>\n";
    svg << "<text x=\"" << px(mm) << "\" y=\"" << top + plot_h + 16
        << "\" text-anchor=\"middle\">" << static_cast<int>(mm) << "</text>\n";
    svg << "<text x=\"" << left - 6 << "\" y=\"" << py(f) + 4 << "\" text-anchor=\"end\">"
        << Number(f, "%.1f") << "</text>\n";
  }
  svg << "<rect x=\"" << left << "\" y=\"" << top << "\" width=\"" << plot_w << "\" height=\""
      << plot_h << "\" fill=\"none\" stroke=\"#888\"/>\n";
  svg << "<text x=\"" << left + plot_w / 2 << "\" y=\"" << height - 12
      << "\" text-anchor=\"middle\">landing error, mm (xy distance of the predicted bounce from the "
         "recorded one)</text>\n";
  svg << "<text transform=\"rotate(-90)\" x=\"" << -(top + plot_h / 2) << "\" y=\"16\" "
         "text-anchor=\"middle\">fraction of predictions</text>\n";
  const char* colours[] = {"#d62728", "#2ca02c", "#1f77b4", "#9467bd", "#8c564b"};
  int legend = 0;
  for (size_t i = 0; i < scores.horizons.size(); ++i) {
    const HorizonScore& h = scores.horizons[i];
    const char* colour = colours[i % 5];
    for (int seen = 0; seen < 2; ++seen) {
      std::vector<double> errors = seen ? LandingSeenFor(h, 0.1) : h.landing_m;
      if (errors.empty()) continue;
      std::sort(errors.begin(), errors.end());
      svg << "<polyline fill=\"none\" stroke=\"" << colour << "\" stroke-width=\"2\""
          << (seen ? " stroke-dasharray=\"5,3\"" : "") << " points=\"" << px(0) << "," << py(0);
      for (size_t k = 0; k < errors.size(); ++k) {
        const double mm = errors[k] * 1000.0;
        svg << " " << Number(px(mm), "%.1f") << "," << Number(py(static_cast<double>(k) / errors.size()), "%.1f")
            << " " << Number(px(mm), "%.1f") << ","
            << Number(py(static_cast<double>(k + 1) / errors.size()), "%.1f");
      }
      svg << "\"/>\n";
      const int y = top + 18 + 16 * legend++;
      const size_t n = h.landing_m.size();
      svg << "<line x1=\"" << left + plot_w + 10 << "\" y1=\"" << y - 4 << "\" x2=\""
          << left + plot_w + 35 << "\" y2=\"" << y - 4 << "\" stroke=\"" << colour
          << "\" stroke-width=\"2\"" << (seen ? " stroke-dasharray=\"5,3\"" : "") << "/>\n";
      svg << "<text x=\"" << left + plot_w + 40 << "\" y=\"" << y << "\">"
          << Number(h.horizon_s * 1000, "%.0f") << " ms before"
          << (seen ? ", seen >= 0.1 s" : "") << ": median "
          << Number(MedianOf(errors) * 1000, "%.1f") << " mm (" << errors.size() << ")";
      if (!seen && n) {
        svg << ", 95 % ellipse " << Number(100.0 * h.covered / static_cast<double>(n), "%.0f") << " %";
      }
      svg << "</text>\n";
    }
  }
  svg << "</svg>\n";
  return svg.str();
}

}  // namespace ttv::ball
