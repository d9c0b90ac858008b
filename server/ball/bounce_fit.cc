#include "ball/bounce_fit.h"

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <map>

#include "ball/flight_fit.h"

namespace ttv::ball {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Flight without contacts, forwards or backwards.
BallState Fly(const AeroOptions& aero, BallState state, double dt) {
  const int steps = std::max(1, static_cast<int>(std::ceil(std::abs(dt) / 0.002)));
  for (int i = 0; i < steps && dt != 0.0; ++i) state = Rk4Step(aero, state, dt / steps);
  return state;
}

struct AxisFit {
  Eigen::VectorXd beta, standard_errors;
  double rms = 0.0;
  bool ok = false;
};

AxisFit LeastSquares(const Eigen::MatrixXd& x, const Eigen::VectorXd& y) {
  AxisFit fit;
  const Eigen::MatrixXd normal = x.transpose() * x;
  const Eigen::FullPivLU<Eigen::MatrixXd> lu(normal);
  if (lu.rank() < normal.rows() || lu.rcond() < 1e-10) return fit;
  fit.beta = lu.solve(x.transpose() * y);
  const Eigen::VectorXd residual = y - x * fit.beta;
  const double n = static_cast<double>(y.size()), p = static_cast<double>(x.cols());
  fit.rms = std::sqrt(residual.squaredNorm() / n);
  const Eigen::MatrixXd inverse = normal.inverse();
  fit.standard_errors.resize(x.cols());
  for (int i = 0; i < x.cols(); ++i) {
    fit.standard_errors[i] =
        n > p ? std::sqrt(inverse(i, i) * residual.squaredNorm() / (n - p)) : kNaN;
  }
  fit.ok = fit.beta.allFinite();
  return fit;
}

// Local quadratic per axis about `t_ref`: the position and velocity there.
BallState QuadraticGuess(const std::vector<TimedObservation>& side, double t_ref) {
  Eigen::MatrixXd a(static_cast<int>(side.size()), 3);
  Eigen::MatrixXd b(static_cast<int>(side.size()), 3);
  for (size_t i = 0; i < side.size(); ++i) {
    const double t = side[i].time_s - t_ref;
    a.row(static_cast<int>(i)) << 1.0, t, 0.5 * t * t;
    b.row(static_cast<int>(i)) = side[i].position.transpose();
  }
  const Eigen::MatrixXd c = (a.transpose() * a).ldlt().solve(a.transpose() * b);
  BallState guess;
  guess.position = c.row(0).transpose();
  guess.velocity = c.row(1).transpose();
  return guess;
}

// The flight fitted to one side, as the state at `t_ref` (a time inside the side).
std::optional<BallState> FitSide(const FlightModel& model,
                                 const BounceFindOptions& options,
                                 const std::vector<TimedObservation>& side,
                                 double t_ref) {
  if (static_cast<int>(side.size()) < options.min_side_points) return std::nullopt;
  const double sigma = options.spin_prior_sigma_rad_s;
  const std::optional<FlightFit> fit =
      FitFlight(model.aero, side, t_ref, QuadraticGuess(side, t_ref), Eigen::Vector3d::Zero(),
                Eigen::Matrix3d::Identity() * sigma * sigma, 6);
  if (!fit || !fit->state.position.allFinite()) return std::nullopt;
  return fit->state;
}

}  // namespace

Status BounceFindOptions::Check() const {
  TTV_OPTION_GT(window_s, 0.0);
  TTV_OPTION_GE(min_side_points, 3);
  TTV_OPTION_GT(max_gap_s, 0.0);
  TTV_OPTION_GT(near_table_m, 0.0);
  TTV_OPTION_GT(position_sigma_m, 0.0);
  TTV_OPTION_GT(spin_prior_sigma_rad_s, 0.0);
  TTV_OPTION_GE(contact_guard_s, 0.0);
  return Status::Ok();
}

Result<LinearBounceFit> FitLinearBounce(const std::vector<BouncePair>& pairs) {
  const int n = static_cast<int>(pairs.size());
  if (n < 3) return Status::Invalid(StrCat("need at least 3 bounces to fit, found ", n));
  Eigen::MatrixXd x_x(n, 2), x_y(n, 1), x_z(n, 2);
  Eigen::VectorXd y_x(n), y_y(n), y_z(n);
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d& in = pairs[static_cast<size_t>(i)].velocity_in;
    const Eigen::Vector3d& out = pairs[static_cast<size_t>(i)].velocity_out;
    x_x.row(i) << in.x(), in.x() >= 0.0 ? 1.0 : -1.0;
    y_x[i] = out.x();
    x_y(i, 0) = in.y();
    y_y[i] = out.y();
    x_z.row(i) << -in.z(), 1.0;
    y_z[i] = out.z();
  }
  const AxisFit fx = LeastSquares(x_x, y_x), fy = LeastSquares(x_y, y_y),
                fz = LeastSquares(x_z, y_z);
  if (!fx.ok) return Status::Invalid("the bounces' vx are too alike to separate Kx from Bx");
  if (!fy.ok) return Status::Invalid("every bounce has vy = 0: Ky is undetermined");
  if (!fz.ok) return Status::Invalid("the bounces' vz are too alike to separate Kz from Bz");
  LinearBounceFit fit;
  fit.bounces = pairs.size();
  fit.coefficients = {fx.beta[0], fy.beta[0], fz.beta[0], fx.beta[1], fz.beta[1]};
  fit.standard_errors = {fx.standard_errors[0], fy.standard_errors[0], fz.standard_errors[0],
                         fx.standard_errors[1], fz.standard_errors[1]};
  fit.rms_mps = {fx.rms, fy.rms, fz.rms};
  return fit;
}

std::vector<BouncePair> FindBounces(const FlightModel& model,
                                    const BounceFindOptions& options,
                                    std::vector<TrajectoryPoint> points,
                                    const std::vector<double>* known_bounce_times_s,
                                    const std::vector<double>& boundaries_s) {
  std::stable_sort(points.begin(), points.end(), [](const auto& a, const auto& b) {
    return a.track_id != b.track_id ? a.track_id < b.track_id : a.time_s < b.time_s;
  });
  // Trajectories: runs of one track without large gaps.
  std::vector<std::vector<TimedObservation>> runs;
  for (size_t i = 0; i < points.size(); ++i) {
    if (i == 0 || points[i].track_id != points[i - 1].track_id ||
        points[i].time_s - points[i - 1].time_s > options.max_gap_s) {
      runs.emplace_back();
    }
    runs.back().push_back(
        {points[i].time_s, points[i].position, SqrtInformation(options.position_sigma_m)});
  }
  std::vector<double> limits = boundaries_s;
  if (known_bounce_times_s) {
    limits.insert(limits.end(), known_bounce_times_s->begin(), known_bounce_times_s->end());
  }
  std::sort(limits.begin(), limits.end());
  // The window on each side of a contact at `tb`, cut at the neighbouring contacts.
  const auto side_of = [&](const std::vector<TimedObservation>& run, double tb, bool before,
                           double exclude_time) {
    double lo = before ? tb - options.window_s : tb;
    double hi = before ? tb : tb + options.window_s;
    for (double limit : limits) {
      if (std::abs(limit - tb) < 1e-9) continue;
      if (limit < tb) lo = std::max(lo, limit);
      if (limit > tb) hi = std::min(hi, limit);
    }
    std::vector<TimedObservation> side;
    for (const TimedObservation& o : run) {
      if (o.time_s == exclude_time) continue;
      if (std::abs(o.time_s - tb) < options.contact_guard_s) continue;
      if (before ? (o.time_s > lo && o.time_s < hi) : (o.time_s > lo && o.time_s < hi)) {
        side.push_back(o);
      }
    }
    return side;
  };
  std::vector<BouncePair> pairs;
  const auto add = [&](const std::vector<TimedObservation>& run, double tb, bool known,
                       double exclude_time) {
    const std::vector<TimedObservation> pre = side_of(run, tb, true, exclude_time);
    const std::vector<TimedObservation> post = side_of(run, tb, false, exclude_time);
    if (static_cast<int>(pre.size()) < options.min_side_points ||
        static_cast<int>(post.size()) < options.min_side_points) {
      return;
    }
    const std::optional<BallState> in = FitSide(model, options, pre, pre.back().time_s);
    const std::optional<BallState> out = FitSide(model, options, post, post.front().time_s);
    if (!in || !out) return;
    double t = tb;
    BallState at_in = Fly(model.aero, *in, t - pre.back().time_s);
    if (!known) {
      // The contact: where the incoming flight reaches the radius (Newton).
      for (int i = 0; i < 8 && at_in.velocity.z() < -1e-6; ++i) {
        t -= (at_in.position.z() - kBallRadius) / at_in.velocity.z();
        at_in = Fly(model.aero, *in, t - pre.back().time_s);
      }
      if (!(std::abs(at_in.position.z() - kBallRadius) < 1e-6) || !(std::abs(t - tb) < 0.05)) {
        return;
      }
    }
    const BallState at_out = Fly(model.aero, *out, t - post.front().time_s);
    if (!(at_in.velocity.z() < 0.0) || !(at_out.velocity.z() > 0.0)) return;
    pairs.push_back({t, at_in.position, at_in.velocity, at_out.velocity, at_in.spin});
  };
  for (const std::vector<TimedObservation>& run : runs) {
    if (run.empty()) continue;
    if (known_bounce_times_s) {
      for (double tb : *known_bounce_times_s) {
        if (tb > run.front().time_s && tb < run.back().time_s) add(run, tb, true, kNaN);
      }
      continue;
    }
    // Local minima of z near the surface, over the table, lowest within the window.
    for (size_t i = 1; i + 1 < run.size(); ++i) {
      const Eigen::Vector3d& p = run[i].position;
      if (p.z() > kBallRadius + options.near_table_m || !OnTable(p.x(), p.y())) continue;
      bool lowest = true;
      for (const TimedObservation& o : run) {
        if (std::abs(o.time_s - run[i].time_s) <= 0.5 * options.window_s && &o != &run[i] &&
            o.position.z() <= p.z()) {
          lowest = false;
          break;
        }
      }
      if (lowest) add(run, run[i].time_s, false, run[i].time_s);
    }
  }
  return pairs;
}

std::string FormatBounceTable(const LinearBounceFit& fit) {
  const auto cell = [](double value) {
    char text[32];
    if (std::isnan(value)) return std::string("     n/a");
    std::snprintf(text, sizeof text, "%8.4f", value);
    return std::string(text);
  };
  const LinearBounceOptions& c = fit.coefficients;
  const LinearBounceOptions& e = fit.standard_errors;
  std::string out = StrCat("bounce coefficients (ball seed paper section 4.4, Table 2), ",
                           fit.bounces, " bounces\n");
  out += "                 Kx       Ky       Kz       Bx       Bz\n";
  out += "estimate   " + cell(c.kx) + " " + cell(c.ky) + " " + cell(c.kz) + " " + cell(c.bx) + " " +
         cell(c.bz) + "\n";
  out += "std error  " + cell(e.kx) + " " + cell(e.ky) + " " + cell(e.kz) + " " + cell(e.bx) + " " +
         cell(e.bz) + "\n";
  char rms[128];
  std::snprintf(rms, sizeof rms, "residual RMS (m/s): vx' %.4f, vy' %.4f, vz' %.4f\n",
                fit.rms_mps.x(), fit.rms_mps.y(), fit.rms_mps.z());
  out += rms;
  out += "model: vx' = Kx vx + Bx sign(vx), vy' = Ky vy, vz' = -Kz vz + Bz (m/s, table frame)\n";
  return out;
}

std::string FormatBounceYaml(const LinearBounceFit& fit, const std::string& source) {
  const auto number = [](double value) {
    return std::isnan(value) ? std::string("null") : StrCat(value);
  };
  const LinearBounceOptions& c = fit.coefficients;
  const LinearBounceOptions& e = fit.standard_errors;
  std::string out;
  out +=
      "# Linear bounce coefficients (ball seed paper section 4.4), fitted by ttvision fit-bounce\n";
  out += "# from " + source + ".\n";
  out += "# vx' = kx vx + bx sign(vx), vy' = ky vy, vz' = -kz vz + bz (m/s, table frame).\n";
  out += "bounce_model: linear\n";
  out += StrCat("bounces: ", fit.bounces, "\n");
  out += "linear:\n";
  out += "  kx: " + number(c.kx) + "\n  ky: " + number(c.ky) + "\n  kz: " + number(c.kz) +
         "\n  bx: " + number(c.bx) + "\n  bz: " + number(c.bz) + "\n";
  out += "standard_errors:\n";
  out += "  kx: " + number(e.kx) + "\n  ky: " + number(e.ky) + "\n  kz: " + number(e.kz) +
         "\n  bx: " + number(e.bx) + "\n  bz: " + number(e.bz) + "\n";
  out += "rms_mps:\n";
  out += "  x: " + number(fit.rms_mps.x()) + "\n  y: " + number(fit.rms_mps.y()) +
         "\n  z: " + number(fit.rms_mps.z()) + "\n";
  return out;
}

namespace {

// Three significant decimals: coefficients as a person reads them.
std::string Short(double value) {
  char text[32];
  std::snprintf(text, sizeof text, "%.3f", value);
  return text;
}

double Quantile(std::vector<double> values, double q) {
  if (values.empty()) return kNaN;
  std::sort(values.begin(), values.end());
  const size_t index = std::min(values.size() - 1, static_cast<size_t>(q * values.size()));
  return values[index];
}

double MeanError(const FlightModel& model, const std::vector<const BouncePair*>& pairs) {
  double sum = 0.0;
  for (const BouncePair* pair : pairs) sum += (PredictBounce(model, *pair) - pair->velocity_out).norm();
  return sum / static_cast<double>(pairs.size());
}

// Restitution and friction of the physical model minimising the mean error: a grid, then a
// finer one around its best.
FlightModel FitPhysical(const FlightModel& configured, const std::vector<const BouncePair*>& pairs) {
  FlightModel best = configured;
  best.bounce_model = BounceModel::kPhysical;
  double best_error = MeanError(best, pairs);
  const auto search = [&](double e_lo, double e_hi, double mu_lo, double mu_hi, double step) {
    const FlightModel centre = best;
    for (double e = e_lo; e <= e_hi + 1e-9; e += step) {
      for (double mu = mu_lo; mu <= mu_hi + 1e-9; mu += step) {
        FlightModel candidate = centre;
        candidate.table.restitution = e;
        candidate.table.friction = mu;
        const double error = MeanError(candidate, pairs);
        if (error < best_error) {
          best_error = error;
          best = candidate;
        }
      }
    }
  };
  search(0.6, 1.0, 0.02, 0.6, 0.02);
  const double e = best.table.restitution, mu = best.table.friction;
  search(std::max(0.5, e - 0.02), std::min(1.0, e + 0.02), std::max(0.005, mu - 0.02), mu + 0.02,
         0.005);
  return best;
}

Result<FlightModel> FitLinear(const FlightModel& configured, const std::vector<const BouncePair*>& pairs) {
  std::vector<BouncePair> copy;
  copy.reserve(pairs.size());
  for (const BouncePair* pair : pairs) copy.push_back(*pair);
  const Result<LinearBounceFit> fit = FitLinearBounce(copy);
  if (!fit.ok()) return fit.status();
  FlightModel model = configured;
  model.bounce_model = BounceModel::kLinear;
  model.linear = fit->coefficients;
  return model;
}

}  // namespace

Eigen::Vector3d PredictBounce(const FlightModel& model, const BouncePair& pair) {
  BallState ball;
  ball.position = pair.position;
  ball.velocity = pair.velocity_in;
  ball.spin = pair.spin_in;
  return ApplyBounce(model, ball).velocity;
}

Result<BounceModelComparison> CompareBounceModels(const FlightModel& configured,
                                                  const std::vector<BouncePair>& pairs,
                                                  const std::vector<int>& fold_of,
                                                  int folds) {
  if (fold_of.size() != pairs.size()) return Status::Invalid("one fold per bounce expected");
  if (folds < 2) return Status::Invalid(StrCat("need at least 2 folds, got ", folds));
  FlightModel physical = configured, linear = configured;
  physical.bounce_model = BounceModel::kPhysical;
  linear.bounce_model = BounceModel::kLinear;
  // Candidate i: a fixed model or a fit to the given pairs.
  using Fit = std::function<Result<FlightModel>(const std::vector<const BouncePair*>&)>;
  struct Candidate {
    std::string name;
    Fit fit;
    bool fitted;  // to the pairs (else a fixed model)
  };
  const std::vector<Candidate> candidates = {
      {"physical, configured", [&](const auto&) -> Result<FlightModel> { return physical; }, false},
      {"physical, restitution and friction fitted",
       [&](const auto& train) -> Result<FlightModel> { return FitPhysical(physical, train); }, true},
      {"linear, configured (seed Table 2)",
       [&](const auto&) -> Result<FlightModel> { return linear; }, false},
      {"linear, least squares", [&](const auto& train) { return FitLinear(linear, train); }, true},
  };
  std::vector<std::vector<double>> errors(candidates.size());
  for (int fold = 0; fold < folds; ++fold) {
    std::vector<const BouncePair*> train, test;
    for (size_t i = 0; i < pairs.size(); ++i) {
      if (fold_of[i] < 0 || fold_of[i] >= folds) return Status::Invalid("fold out of range");
      (fold_of[i] == fold ? test : train).push_back(&pairs[i]);
    }
    if (test.empty()) return Status::Invalid(StrCat("fold ", fold + 1, " has no bounces"));
    if (train.size() < 3) {
      return Status::Invalid(StrCat("fold ", fold + 1, " leaves ", train.size(),
                                    " bounces to fit, fewer than 3"));
    }
    for (size_t c = 0; c < candidates.size(); ++c) {
      const Result<FlightModel> model = candidates[c].fit(train);
      if (!model.ok()) return Status::Invalid(StrCat(candidates[c].name, ": ", model.status().message()));
      for (const BouncePair* pair : test) {
        errors[c].push_back((PredictBounce(*model, *pair) - pair->velocity_out).norm());
      }
    }
  }
  BounceModelComparison out;
  out.bounces = pairs.size();
  out.folds = folds;
  std::vector<const BouncePair*> all;
  for (const BouncePair& pair : pairs) all.push_back(&pair);
  for (size_t c = 0; c < candidates.size(); ++c) {
    const Result<FlightModel> model = candidates[c].fit(all);
    if (!model.ok()) return Status::Invalid(StrCat(candidates[c].name, ": ", model.status().message()));
    BounceModelScore score;
    score.name = candidates[c].name;
    score.model = *model;
    score.fitted = candidates[c].fitted;
    score.median_mps = Quantile(errors[c], 0.5);
    score.p90_mps = Quantile(errors[c], 0.9);
    out.models.push_back(score);
  }
  for (size_t c = 1; c < out.models.size(); ++c) {
    if (out.models[c].median_mps < out.models[out.best].median_mps) out.best = c;
  }
  return out;
}

std::string FormatBounceComparison(const BounceModelComparison& comparison) {
  std::string out = StrCat(comparison.bounces, " bounces, ", comparison.folds,
                           "-fold cross-validation: |v_out - predicted| on held-out bounces\n");
  char line[256];
  for (size_t c = 0; c < comparison.models.size(); ++c) {
    const BounceModelScore& score = comparison.models[c];
    const FlightModel& m = score.model;
    std::string coefficients =
        m.bounce_model == BounceModel::kPhysical
            ? StrCat("restitution ", Short(m.table.restitution), ", friction ", Short(m.table.friction))
            : StrCat("kx ", Short(m.linear.kx), ", ky ", Short(m.linear.ky), ", kz ",
                     Short(m.linear.kz), ", bx ", Short(m.linear.bx), ", bz ", Short(m.linear.bz));
    std::snprintf(line, sizeof line, "  %s %-42s median %.3f m/s, p90 %.3f m/s  (%s%s)\n",
                  c == comparison.best ? "*" : " ", score.name.c_str(), score.median_mps,
                  score.p90_mps, coefficients.c_str(), score.fitted ? ", on all bounces" : "");
    out += line;
  }
  out += comparison.best == 0 ? "nothing beats the configured physical model: it stays\n"
                              : StrCat("best: ", comparison.models[comparison.best].name, "\n");
  return out;
}

std::string FormatBounceModelYaml(const BounceModelComparison& comparison,
                                  const std::string& source) {
  const BounceModelScore& best = comparison.models[comparison.best];
  const FlightModel& m = best.model;
  std::string out = "# Bounce model chosen by ttvision fit-bounce --flights " + source + "\n";
  out += StrCat("# ", comparison.bounces, " bounces, ", comparison.folds,
                "-fold cross-validation; held-out |v_out - predicted| medians:\n");
  for (const BounceModelScore& score : comparison.models) {
    out += StrCat("#   ", score.name, ": ", Short(score.median_mps), " m/s\n");
  }
  out += StrCat("bounce_model: ", BounceModelName(m.bounce_model), "\n");
  if (m.bounce_model == BounceModel::kPhysical) {
    out += StrCat("table_restitution: ", Short(m.table.restitution), "\n");
    out += StrCat("table_friction: ", Short(m.table.friction), "\n");
  } else {
    out += StrCat("linear: {kx: ", Short(m.linear.kx), ", ky: ", Short(m.linear.ky),
                  ", kz: ", Short(m.linear.kz), ", bx: ", Short(m.linear.bx),
                  ", bz: ", Short(m.linear.bz), "}\n");
  }
  return out;
}

}  // namespace ttv::ball
