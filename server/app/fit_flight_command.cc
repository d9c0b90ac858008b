// ttvision fit-flight --flights DIR [--out FILE.yaml]
//
// Fits the flight model's drag and Magnus coefficients, the spin prior and the forecast's
// model error to recorded flights (ball/flight_set.h) by cross-validation: every grid point
// scores every flight once (ball/flight_scoring.h); each fold picks the grid point best on the
// other folds and is scored with it; the cross-validated figures are the held-out folds'
// predictions pooled. The objective is the sum over the horizons of the median landing error
// over the horizon (m per s of lead). The coefficients written are the best on all flights.
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <iostream>
#include <limits>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "app/cli.h"
#include "app/commands.h"
#include "ball/flight_scoring.h"
#include "ball/flight_set.h"
#include "ball/tracker_config.h"
#include "core/file_util.h"

namespace ttv {
namespace {

Result<std::vector<double>> ParseList(const std::string& name, const std::string& text) {
  std::vector<double> values;
  for (const std::string& cell : SplitCsvLine(text)) {
    char* end = nullptr;
    const double value = std::strtod(cell.c_str(), &end);
    if (cell.empty() || *end != '\0' || !std::isfinite(value) || !(value >= 0.0)) {
      return Status::Invalid(
          StrCat("--", name, ": expected non-negative numbers separated by commas, got \"",
                 cell, "\""));
    }
    values.push_back(value);
  }
  if (values.empty()) return Status::Invalid(StrCat("--", name, ": empty"));
  return values;
}

double Objective(const ball::FlightScores& scores) {
  double sum = 0.0;
  for (const ball::HorizonScore& h : scores.horizons) {
    const double median = ball::MedianOf(h.landing_m);
    sum += std::isfinite(median) ? median / h.horizon_s : 1.0;
  }
  return sum;
}

double Coverage(const ball::FlightScores& scores) {
  int covered = 0, total = 0;
  for (const ball::HorizonScore& h : scores.horizons) {
    covered += h.covered;
    total += static_cast<int>(h.landing_m.size());
  }
  return total ? static_cast<double>(covered) / total : std::numeric_limits<double>::quiet_NaN();
}

struct Grid {
  double drag_kd = 0.0, magnus_km = 0.0, spin_sigma = 0.0;
};

ball::FlightScores Merge(const std::vector<ball::FlightScores>& per_flight,
                         const std::vector<int>& folds,
                         int fold,
                         bool inside) {
  ball::FlightScores merged;
  for (size_t i = 0; i < per_flight.size(); ++i) {
    if ((folds[i] == fold) == inside) ball::MergeScores(per_flight[i], &merged);
  }
  return merged;
}

std::string Mm(double metres) {
  char text[32];
  std::snprintf(text, sizeof text, "%.1f", metres * 1000.0);
  return text;
}

std::string Line(const ball::FlightScores& scores) {
  std::ostringstream out;
  for (const ball::HorizonScore& h : scores.horizons) {
    out << "  " << static_cast<int>(std::lround(h.horizon_s * 1000)) << " ms: "
        << Mm(ball::MedianOf(h.landing_m)) << " mm / " << Mm(ball::MedianOf(h.time_s)) << " ms";
  }
  char coverage[32];
  std::snprintf(coverage, sizeof coverage, "%.1f", 100.0 * Coverage(scores));
  out << "  coverage " << coverage << " %";
  return out.str();
}

}  // namespace

int RunFitFlight(const std::vector<std::string>& args) {
  ArgParser parser(
      "fit-flight",
      "Fit the flight model (drag_kd, magnus_km), the spin prior and the forecast's model "
      "error to recorded flights by k-fold cross-validation, and write them as tracker "
      "options (what `predict --config` and the server's ball.tracker section read). DIR holds "
      "index.json and one CSV per flight (`predict --flights`). Prints per fold the grid point "
      "chosen on the other folds and its held-out figures, the pooled cross-validated figures "
      "beside those of the configured model, and the coefficients fitted on all flights.");
  parser.Option("flights", "DIR", "recorded flights: DIR/index.json and DIR/NAME.csv");
  parser.Option("out", "FILE.yaml", "write the fitted options, atomically");
  parser.Option("config", "FILE", "base tracker options YAML (the grid overrides its keys)");
  parser.Option("folds", "K", "cross-validation folds (flight i in fold i mod K)", "5");
  parser.Option("drag-kd", "LIST", "drag coefficients to try, kg/m",
                "4.2e-4,4.5e-4,4.8e-4,5.1e-4");
  parser.Option("magnus-km", "LIST", "Magnus coefficients to try, kg/rad",
                "4.86e-6,7e-6,8e-6,9e-6,1e-5");
  parser.Option("spin-sigma", "LIST", "spin prior standard deviations to try, rad/s",
                "150,200,300");
  parser.Option("model-sigma", "LIST",
                "the forecast's model error to try (m/s^2); chosen for 95 % coverage",
                "0,0.1,0.25,0.5,1,2");
  if (auto exit = parser.Parse(args)) return *exit;
  if (!parser.Has("flights")) return parser.BadInput("--flights DIR is required");
  ball::BallTrackerOptions base;
  if (parser.Has("config")) {
    Result<ball::BallTrackerOptions> loaded = ball::LoadBallTrackerOptions(parser.Get("config"));
    if (!loaded.ok()) return parser.BadInput(loaded.status().ToString());
    base = *loaded;
  }
  std::vector<double> lists[4];
  const char* names[4] = {"drag-kd", "magnus-km", "spin-sigma", "model-sigma"};
  for (int i = 0; i < 4; ++i) {
    Result<std::vector<double>> list = ParseList(names[i], parser.Get(names[i]));
    if (!list.ok()) return parser.BadInput(list.status().message());
    lists[i] = *list;
  }
  int folds = 0;
  {
    char* end = nullptr;
    const long value = std::strtol(parser.Get("folds").c_str(), &end, 10);
    if (*end != '\0' || value < 2 || value > 20) {
      return parser.BadInput("--folds: expected a whole number from 2 to 20");
    }
    folds = static_cast<int>(value);
  }
  const Result<std::vector<ball::RecordedFlight>> flights =
      ball::ReadFlightSet(parser.Get("flights"));
  if (!flights.ok()) return parser.BadInput(flights.status().ToString());
  if (static_cast<int>(flights->size()) < folds) {
    return parser.BadInput(StrCat(parser.Get("flights"), ": ", flights->size(),
                                  " flights, fewer than --folds ", folds));
  }
  std::vector<int> fold_of(flights->size());
  for (size_t i = 0; i < flights->size(); ++i) fold_of[i] = static_cast<int>(i % folds);

  const bool tty = ::isatty(STDERR_FILENO) != 0;
  const ball::FlightScoringOptions scoring;
  // Every flight scored alone under `options`.
  const auto score_each = [&](const ball::BallTrackerOptions& options,
                              const std::string& label) -> Result<std::vector<ball::FlightScores>> {
    std::vector<ball::FlightScores> out;
    out.reserve(flights->size());
    for (size_t i = 0; i < flights->size(); ++i) {
      Result<ball::FlightScores> one = ball::ScoreFlights(options, scoring, {(*flights)[i]});
      if (!one.ok()) return one.status();
      out.push_back(std::move(*one));
      if (tty && i % 16 == 0) {
        std::fprintf(stderr, "\rfit-flight: %s, flight %zu/%zu      ", label.c_str(), i + 1,
                     flights->size());
      }
    }
    return out;
  };
  std::vector<Grid> grid;
  for (double kd : lists[0]) {
    for (double km : lists[1]) {
      for (double sigma : lists[2]) grid.push_back({kd, km, sigma});
    }
  }
  const auto options_for = [&](const Grid& g, double model_sigma) {
    ball::BallTrackerOptions options = base;
    options.model.aero.drag_kd = g.drag_kd;
    options.model.aero.magnus_km = g.magnus_km;
    options.spin_prior_sigma_rad_s = g.spin_sigma;
    options.forecast_model_sigma_mps2 = model_sigma;
    return options;
  };
  std::vector<std::vector<ball::FlightScores>> scored(grid.size());
  for (size_t g = 0; g < grid.size(); ++g) {
    Result<std::vector<ball::FlightScores>> s =
        score_each(options_for(grid[g], base.forecast_model_sigma_mps2),
                   StrCat("grid point ", g + 1, "/", grid.size()));
    if (!s.ok()) return parser.BadInput(s.status().ToString());
    scored[g] = std::move(*s);
  }
  Result<std::vector<ball::FlightScores>> configured = score_each(base, "the configured model");
  if (!configured.ok()) return parser.BadInput(configured.status().ToString());
  if (tty) std::fprintf(stderr, "\r%70s\r", "");

  // Grid point `g` with model error `sigma`, each pair scored once (folds often agree).
  std::map<std::pair<size_t, double>, std::vector<ball::FlightScores>> with_sigma;
  const auto scored_with = [&](size_t g, double sigma) -> Result<const std::vector<ball::FlightScores>*> {
    auto it = with_sigma.find({g, sigma});
    if (it == with_sigma.end()) {
      Result<std::vector<ball::FlightScores>> s =
          score_each(options_for(grid[g], sigma), StrCat("model error ", sigma));
      if (!s.ok()) return s.status();
      it = with_sigma.emplace(std::pair{g, sigma}, std::move(*s)).first;
    }
    return &it->second;
  };
  // The model error for 95 % coverage of `g` on the flights outside `fold` (-1: all).
  const auto best_model_sigma = [&](size_t g, int fold) -> Result<double> {
    double best = lists[3].front(), best_gap = std::numeric_limits<double>::infinity();
    for (double sigma : lists[3]) {
      const Result<const std::vector<ball::FlightScores>*> s = scored_with(g, sigma);
      if (!s.ok()) return s.status();
      const double gap = std::abs(Coverage(Merge(**s, fold_of, fold, false)) - 0.95);
      if (gap < best_gap) best_gap = gap, best = sigma;
    }
    return best;
  };
  // The grid point best on the flights outside `fold` (-1: all).
  const auto best_point = [&](int fold) {
    size_t best = 0;
    double best_objective = std::numeric_limits<double>::infinity();
    for (size_t g = 0; g < grid.size(); ++g) {
      const double objective = Objective(Merge(scored[g], fold_of, fold, false));
      if (objective < best_objective) best_objective = objective, best = g;
    }
    return best;
  };
  std::cout << "cross-validation over " << flights->size() << " flights, " << folds
            << " folds, " << grid.size() << " grid points (landing median / bounce time median "
            << "per horizon; 95 % ellipse coverage)\n";
  ball::FlightScores pooled, pooled_configured;
  for (int fold = 0; fold < folds; ++fold) {
    const size_t best = best_point(fold);
    const Result<double> sigma = best_model_sigma(best, fold);
    if (!sigma.ok()) return parser.BadInput(sigma.status().ToString());
    const Result<const std::vector<ball::FlightScores>*> held = scored_with(best, *sigma);
    if (!held.ok()) return parser.BadInput(held.status().ToString());
    const ball::FlightScores out = Merge(**held, fold_of, fold, true);
    ball::MergeScores(out, &pooled);
    ball::MergeScores(Merge(*configured, fold_of, fold, true), &pooled_configured);
    std::cout << "fold " << fold + 1 << ": drag_kd " << grid[best].drag_kd << ", magnus_km "
              << grid[best].magnus_km << ", spin prior " << grid[best].spin_sigma
              << " rad/s, model error " << *sigma << " m/s^2 ->" << Line(out) << "\n";
  }
  if (tty) std::fprintf(stderr, "\r%70s\r", "");
  std::cout << "cross-validated:" << Line(pooled) << "\n";
  std::cout << "configured model on the same folds:" << Line(pooled_configured) << "\n";

  const size_t best = best_point(-1);
  const Result<double> sigma = best_model_sigma(best, -1);
  if (!sigma.ok()) return parser.BadInput(sigma.status().ToString());
  if (tty) std::fprintf(stderr, "\r%70s\r", "");
  std::ostringstream yaml;
  yaml << "# ttvision fit-flight --flights " << parser.Get("flights") << ": " << flights->size()
       << " flights\n# cross-validated (" << folds << " folds):" << Line(pooled)
       << "\n# configured model:" << Line(pooled_configured) << "\n";
  yaml << "drag_kd: " << grid[best].drag_kd << "\nmagnus_km: " << grid[best].magnus_km
       << "\nspin_prior_sigma_rad_s: " << grid[best].spin_sigma
       << "\nforecast_model_sigma_mps2: " << *sigma << "\n";
  std::cout << "fitted on all flights:\n" << yaml.str().substr(yaml.str().find("drag_kd"));
  if (parser.Has("out")) {
    const Status written = WriteFileAtomically(parser.Get("out"), yaml.str());
    if (!written.ok()) return parser.Failure(written.message());
    std::cout << "wrote " << parser.Get("out") << "\n";
  }
  return kExitOk;
}

}  // namespace ttv
