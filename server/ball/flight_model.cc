#include "ball/flight_model.h"

#include <algorithm>
#include <cmath>

#include "core/config_reader.h"

namespace ttv::ball {

Status FlightModel::Check() const {
  TTV_RETURN_IF_ERROR(aero.Check());
  TTV_RETURN_IF_ERROR(table.Check().WithPrefix("table"));
  TTV_OPTION_GE(linear.kx, 0.0);
  TTV_OPTION_GE(linear.ky, 0.0);
  TTV_OPTION_GT(linear.kz, 0.0);
  TTV_OPTION_GT(max_step_s, 0.0);
  TTV_OPTION_LE(max_step_s, 0.02);
  return Status::Ok();
}

const char* BounceModelName(BounceModel model) {
  return model == BounceModel::kLinear ? "linear" : "physical";
}

bool ParseBounceModel(std::string_view text, BounceModel* model) {
  if (text == "physical") {
    *model = BounceModel::kPhysical;
  } else if (text == "linear") {
    *model = BounceModel::kLinear;
  } else {
    return false;
  }
  return true;
}

BallState ApplyBounce(const FlightModel& model, const BallState& ball) {
  BallState at = ball;
  at.position.z() = kBallRadius;
  return model.bounce_model == BounceModel::kPhysical
             ? Collide(model.table, at, Eigen::Vector3d::UnitZ())
             : LinearBounce(model.linear, at);
}

bool BouncesNow(const BallState& ball) {
  return ball.position.z() < kBallRadius && ball.velocity.z() < 0.0 &&
         OnTable(ball.position.x(), ball.position.y());
}

PropagateResult Propagate(const FlightModel& model,
                          const BallState& start,
                          double dt_s,
                          int max_bounces) {
  PropagateResult out;
  BallState s = start;
  if (dt_s < 0.0) {
    const int steps = static_cast<int>(std::ceil(-dt_s / model.max_step_s - 1e-9));
    const double h = dt_s / std::max(steps, 1);
    for (int i = 0; i < steps; ++i) s = Rk4Step(model.aero, s, h);
    out.state = s;
    return out;
  }
  constexpr double r = kBallRadius;
  int bounces = 0;
  double t = 0.0;
  const auto record = [&](double when, const BallState& after) {
    if (!out.bounce_dt_s) {
      out.bounce_dt_s = when;
      out.at_bounce = after;
    }
    ++bounces;
  };
  while (t < dt_s - 1e-12) {
    if (bounces < max_bounces && BouncesNow(s)) {
      s = ApplyBounce(model, s);
      record(t, s);
    }
    const double h = std::min(model.max_step_s, dt_s - t);
    BallState e = Rk4Step(model.aero, s, h);
    if (bounces < max_bounces && s.position.z() >= r && e.position.z() < r) {
      // Newton on z(tc) = r from the step's start; the linear guess is within a fraction of mm.
      double tc = h * (s.position.z() - r) / (s.position.z() - e.position.z());
      BallState m = Rk4Step(model.aero, s, tc);
      for (int i = 0; i < 3 && m.velocity.z() < 0.0; ++i) {
        tc = std::clamp(tc - (m.position.z() - r) / m.velocity.z(), 0.0, h);
        m = Rk4Step(model.aero, s, tc);
      }
      if (m.velocity.z() < 0.0 && OnTable(m.position.x(), m.position.y())) {
        m = ApplyBounce(model, m);
        record(t + tc, m);
        e = Rk4Step(model.aero, m, h - tc);
      }
    }
    s = e;
    t += h;
  }
  out.state = s;
  return out;
}

Result<LinearBounceOptions> ReadLinearBounceFile(const std::string& path) {
  Result<ConfigReader> reader = ConfigReader::FromFile(path);
  if (!reader.ok()) return reader.status();
  ConfigSection root = reader->Root();
  BounceModel model = BounceModel::kLinear;
  root.GetEnum("bounce_model", {{"linear", BounceModel::kLinear}}, &model);
  int bounces = 0;
  root.Get("bounces", &bounces);
  for (const char* informative : {"standard_errors", "rms_mps"}) {
    ConfigSection section = root.Section(informative);
    double ignored = 0.0;
    for (const char* key : {"kx", "ky", "kz", "bx", "bz", "x", "y", "z"}) {
      section.Get(key, &ignored);
    }
  }
  if (!root.Has("linear")) root.Fail("linear", "missing: the coefficients kx, ky, kz, bx, bz");
  ConfigSection linear = root.Section("linear");
  LinearBounceOptions options;
  for (const auto& [key, value] :
       std::initializer_list<std::pair<const char*, double*>>{{"kx", &options.kx},
                                                              {"ky", &options.ky},
                                                              {"kz", &options.kz},
                                                              {"bx", &options.bx},
                                                              {"bz", &options.bz}}) {
    if (!linear.Has(key)) linear.Fail(key, "missing");
    linear.Get(key, value);
  }
  if (!(options.kx >= 0.0)) linear.Fail("kx", StrCat("must be >= 0, got ", options.kx));
  if (!(options.ky >= 0.0)) linear.Fail("ky", StrCat("must be >= 0, got ", options.ky));
  if (!(options.kz > 0.0)) linear.Fail("kz", StrCat("must be > 0, got ", options.kz));
  TTV_RETURN_IF_ERROR(reader->Finish());
  return options;
}

}  // namespace ttv::ball
