#include "sim/stroke.h"

#include <cmath>

#include "core/enum_names.h"
#include "stroke/contact.h"

namespace ttv::sim {
namespace {

double Uniform(std::mt19937_64& rng, double lo, double hi) {
  return std::uniform_real_distribution<double>(lo, hi)(rng);
}

// Rotates `v` by small random angles (normal, sigma `jitter`) about two axes perpendicular to it.
Eigen::Vector3d Jitter(const Eigen::Vector3d& v, double jitter, std::mt19937_64& rng) {
  std::normal_distribution<double> angle(0.0, jitter);
  const Eigen::Vector3d a = v.unitOrthogonal();
  const Eigen::Vector3d b = v.cross(a).normalized();
  return (Eigen::AngleAxisd(angle(rng), a) * Eigen::AngleAxisd(angle(rng), b) * v).normalized();
}

// Minimum-jerk blend 0 -> 1 over s in [0, 1].
double MinJerk(double s) {
  s = std::clamp(s, 0.0, 1.0);
  return s * s * s * (10.0 + s * (-15.0 + 6.0 * s));
}

Eigen::Quaterniond FromTipAndNormal(const Eigen::Vector3d& tip, const Eigen::Vector3d& normal) {
  const Eigen::Vector3d z = normal.normalized();
  const Eigen::Vector3d x = (tip - tip.dot(z) * z).normalized();
  Eigen::Matrix3d r;
  r.col(0) = x;
  r.col(1) = z.cross(x);
  r.col(2) = z;
  return Eigen::Quaterniond(r).normalized();
}

}  // namespace

namespace {
// The proto's names, and the short ones the CLI also takes.
constexpr auto kStrokeTypes = MakeEnumNames<StrokeType>({{StrokeType::kCounterHit, "STROKE_TYPE_COUNTER_HIT"},
                                                         {StrokeType::kLeftSpin, "STROKE_TYPE_LEFT_SPIN"},
                                                         {StrokeType::kRightSpin, "STROKE_TYPE_RIGHT_SPIN"},
                                                         {StrokeType::kTopSpin, "STROKE_TYPE_TOP_SPIN"},
                                                         {StrokeType::kBackSpin, "STROKE_TYPE_BACK_SPIN"}});
constexpr auto kStrokeShortNames = MakeEnumNames<StrokeType>({{StrokeType::kCounterHit, "counter_hit"},
                                                              {StrokeType::kLeftSpin, "left_spin"},
                                                              {StrokeType::kRightSpin, "right_spin"},
                                                              {StrokeType::kTopSpin, "top_spin"},
                                                              {StrokeType::kBackSpin, "back_spin"}});
}  // namespace

const char* StrokeTypeName(StrokeType type) { return kStrokeTypes.Name(type, "STROKE_TYPE_UNSPECIFIED").data(); }

bool ParseStrokeType(const std::string& text, StrokeType* type) {
  return kStrokeTypes.Parse(text, type) || kStrokeShortNames.Parse(text, type);
}

Result<PlayerProfile> MakePlayerProfile(const std::string& name) {
  PlayerProfile p;
  p.name = name;
  if (name == "club") return p;
  if (name == "pro") {
    p.left_handed_fraction = 0.3;
    p.penhold_fraction = 0.4;
    p.speed_min_mps = 5.0;
    p.speed_max_mps = 10.0;
    p.backswing_min_m = 0.35;
    p.backswing_max_m = 0.65;
    p.follow_min_m = 0.3;
    p.follow_max_m = 0.6;
    p.direction_jitter_rad = 0.09;
    p.face_jitter_rad = 0.08;
    p.tremor_m = 0.001;
    p.ready_jitter_m = 0.12;
    return p;
  }
  p.widened = true;
  if (name == "junior") {  // small, quick and short
    p.left_handed_fraction = 0.2;
    p.penhold_fraction = 0.2;
    p.body_scale_min = 0.75;
    p.body_scale_max = 0.85;
    p.speed_min_mps = 2.5;
    p.speed_max_mps = 5.0;
    p.backswing_min_m = 0.15;
    p.backswing_max_m = 0.3;
    p.follow_min_m = 0.12;
    p.follow_max_m = 0.3;
    p.tempo_min = 1.1;
    p.tempo_max = 1.3;
    p.direction_jitter_rad = 0.18;
    p.arc_min_per_m = 0.0;
    p.arc_max_per_m = 0.4;
    p.contact_dz_min_m = -0.1;
    p.contact_dz_max_m = 0.0;
    return p;
  }
  if (name == "tall") {  // long levers, slow tempo
    p.body_scale_min = 1.15;
    p.body_scale_max = 1.3;
    p.speed_min_mps = 4.0;
    p.speed_max_mps = 8.0;
    p.backswing_min_m = 0.4;
    p.backswing_max_m = 0.7;
    p.follow_min_m = 0.35;
    p.follow_max_m = 0.6;
    p.tempo_min = 0.8;
    p.tempo_max = 0.95;
    p.contact_dz_min_m = 0.0;
    p.contact_dz_max_m = 0.15;
    p.contact_dx_min_m = -0.3;
    p.contact_dx_max_m = 0.0;
    return p;
  }
  if (name == "penhold") {  // all penhold, wristy
    p.penhold_fraction = 1.0;
    p.left_handed_fraction = 0.1;
    p.backswing_min_m = 0.2;
    p.backswing_max_m = 0.4;
    p.arc_min_per_m = 0.2;
    p.arc_max_per_m = 0.6;
    p.roll_min_per_m = -0.6;
    p.roll_max_per_m = 0.6;
    p.face_turn_min_per_m = 0.4;
    p.face_turn_max_per_m = 0.8;
    return p;
  }
  if (name == "lefty") {  // left-handed shakehand
    p.left_handed_fraction = 1.0;
    p.penhold_fraction = 0.1;
    p.speed_min_mps = 3.5;
    p.speed_max_mps = 8.0;
    p.contact_dx_min_m = -0.15;
    p.contact_dx_max_m = 0.15;
    return p;
  }
  if (name == "looper") {  // big curved swings with a looping back-swing
    p.speed_min_mps = 5.0;
    p.speed_max_mps = 9.0;
    p.backswing_min_m = 0.35;
    p.backswing_max_m = 0.6;
    p.arc_min_per_m = 0.3;
    p.arc_max_per_m = 0.8;
    p.loop_min_m = 0.08;
    p.loop_max_m = 0.2;
    p.face_turn_min_per_m = 0.5;
    p.face_turn_max_per_m = 0.9;
    p.contact_dx_min_m = -0.35;
    p.contact_dx_max_m = -0.1;
    return p;
  }
  if (name == "compact") {  // short, fast, close to the table
    p.speed_min_mps = 3.0;
    p.speed_max_mps = 6.0;
    p.backswing_min_m = 0.12;
    p.backswing_max_m = 0.25;
    p.follow_min_m = 0.1;
    p.follow_max_m = 0.22;
    p.tempo_min = 1.2;
    p.tempo_max = 1.5;
    p.arc_min_per_m = -0.2;
    p.arc_max_per_m = 0.2;
    p.contact_dx_min_m = 0.1;
    p.contact_dx_max_m = 0.25;
    return p;
  }
  if (name == "veteran") {  // slow, loose technique
    p.speed_min_mps = 2.0;
    p.speed_max_mps = 4.5;
    p.tempo_min = 0.75;
    p.tempo_max = 0.9;
    p.direction_jitter_rad = 0.2;
    p.face_jitter_rad = 0.18;
    p.tremor_m = 0.003;
    p.arc_min_per_m = -0.2;
    p.arc_max_per_m = 0.3;
    p.contact_dz_min_m = -0.05;
    p.contact_dz_max_m = 0.1;
    return p;
  }
  std::string known;
  for (const std::string& style : PlayerStyleNames()) known += (known.empty() ? "" : " | ") + style;
  return Status::BadField("player", StrCat("unknown player profile \"", name, "\" (", known, ")"));
}

const std::vector<std::string>& PlayerStyleNames() {
  static const std::vector<std::string> kNames = {"club", "pro", "junior", "tall", "penhold", "lefty", "looper", "compact", "veteran"};
  return kNames;
}

Eigen::Vector3d TypicalContactPoint(std::mt19937_64& rng, bool left_handed) {
  const double side = left_handed ? 1.0 : -1.0;
  return {Uniform(rng, -1.9, -1.55), side * Uniform(rng, 0.1, 0.45), Uniform(rng, 0.1, 0.35)};
}

Stroke PlanStroke(StrokeType type,
                  const PlayerProfile& player,
                  double contact_time_s,
                  const Eigen::Vector3d& contact_position,
                  std::mt19937_64& rng) {
  Stroke s;
  s.type = type;
  s.planned = type;
  s.left_handed = Uniform(rng, 0.0, 1.0) < player.left_handed_fraction;
  s.grip = Uniform(rng, 0.0, 1.0) < player.penhold_fraction ? Grip::kPenhold : Grip::kShakehand;
  s.contact_time_s = contact_time_s;
  s.contact_position = contact_position;
  double speed_scale = 1.0;
  Eigen::Vector3d direction = Eigen::Vector3d::UnitX();
  Eigen::Vector3d normal = Eigen::Vector3d::UnitX();
  const double face = Uniform(rng, 0.4, 0.8);  // face tilt for the spins, rad
  switch (type) {
    case StrokeType::kCounterHit:
      direction = Eigen::Vector3d(1.0, 0.0, Uniform(rng, 0.0, 0.2));
      normal = Eigen::Vector3d(1.0, 0.0, -Uniform(rng, 0.0, 0.15));
      speed_scale = 0.8;
      s.arc_per_m = 0.1;
      break;
    case StrokeType::kLeftSpin:
      direction = Eigen::Vector3d(Uniform(rng, 0.3, 0.6), 1.0, Uniform(rng, -0.05, 0.15));
      normal = Eigen::AngleAxisd(Uniform(rng, 0.2, 0.5), Eigen::Vector3d::UnitZ()) *
               Eigen::Vector3d::UnitX();
      break;
    case StrokeType::kRightSpin:
      direction = Eigen::Vector3d(Uniform(rng, 0.3, 0.6), -1.0, Uniform(rng, -0.05, 0.15));
      normal = Eigen::AngleAxisd(-Uniform(rng, 0.2, 0.5), Eigen::Vector3d::UnitZ()) *
               Eigen::Vector3d::UnitX();
      break;
    case StrokeType::kTopSpin:
      direction = Eigen::Vector3d(1.0, 0.0, Uniform(rng, 0.6, 1.4));
      normal = Eigen::Vector3d(std::cos(face), 0.0, -std::sin(face));  // closed face
      break;
    case StrokeType::kBackSpin:
      direction = Eigen::Vector3d(1.0, 0.0, -Uniform(rng, 0.4, 1.0));
      normal = Eigen::Vector3d(std::cos(face), 0.0, std::sin(face));  // open face
      speed_scale = 0.55;
      break;
  }
  s.direction = Jitter(direction.normalized(), player.direction_jitter_rad, rng);
  s.normal = Jitter(normal.normalized(), player.face_jitter_rad, rng);
  const double hand = s.left_handed ? 1.0 : -1.0;  // the player's playing side is -y if right-handed
  s.tip = s.grip == Grip::kShakehand ? Eigen::Vector3d(0.0, 0.75 * hand, 0.65)
                                     : Eigen::Vector3d(0.0, 0.35 * hand, -0.95);
  s.speed_mps = speed_scale * Uniform(rng, player.speed_min_mps, player.speed_max_mps);
  s.backswing_m = Uniform(rng, player.backswing_min_m, player.backswing_max_m);
  s.follow_m = Uniform(rng, player.follow_min_m, player.follow_max_m);
  s.backswing_duration_s = Uniform(rng, 0.25, 0.45);
  s.return_duration_s = Uniform(rng, 0.35, 0.55);
  s.ready_position = contact_position + Eigen::Vector3d(-0.25, 0.15 * hand, -0.05) +
                     player.ready_jitter_m *
                         Eigen::Vector3d(Uniform(rng, -1, 1), Uniform(rng, -1, 1),
                                         Uniform(rng, -0.5, 0.5));
  s.tremor_phase = {Uniform(rng, 0, 2 * M_PI), Uniform(rng, 0, 2 * M_PI), Uniform(rng, 0, 2 * M_PI)};
  s.tremor_m = player.tremor_m;
  if (player.widened) {
    const double body = Uniform(rng, player.body_scale_min, player.body_scale_max);
    const double tempo = Uniform(rng, player.tempo_min, player.tempo_max);
    s.backswing_m *= body;
    s.follow_m *= body;
    s.ready_position = contact_position + body * (s.ready_position - contact_position);
    s.backswing_duration_s /= tempo;
    s.return_duration_s /= tempo;
    s.arc_per_m = Uniform(rng, player.arc_min_per_m, player.arc_max_per_m);
    s.face_turn_per_m = Uniform(rng, player.face_turn_min_per_m, player.face_turn_max_per_m);
    s.roll_per_m = Uniform(rng, player.roll_min_per_m, player.roll_max_per_m);
    s.loop_m = Uniform(rng, player.loop_min_m, player.loop_max_m);
    // The loop bulges away from the swing's plane side: down for a rising swing, up else.
    const Eigen::Vector3d side = s.direction.unitOrthogonal();
    s.loop_axis = Eigen::Vector3d(0.0, 0.0, s.direction.z() > 0.3 ? -1.0 : 1.0) + 0.5 * side;
    s.loop_axis = (s.loop_axis - s.loop_axis.dot(s.direction) * s.direction).normalized();
    s.contact_offset = {Uniform(rng, player.contact_dx_min_m, player.contact_dx_max_m), 0.0,
                        Uniform(rng, player.contact_dz_min_m, player.contact_dz_max_m)};
  }
  LabelStroke(&s);
  return s;
}

void LabelStroke(Stroke* s) {
  const int defined = stroke::DefinedStrokeType(stroke::ContactOptions{}, s->At(s->contact_time_s).velocity);
  s->type = defined != 0 ? static_cast<StrokeType>(defined) : s->planned;
}

namespace {

double AccelerationDuration(const Stroke& s) { return 2.0 * s.backswing_m / s.speed_mps; }
double FollowDuration(const Stroke& s) { return 2.0 * s.follow_m / s.speed_mps; }

// Signed travel along the swing path relative to the contact (m), during the swing proper.
double Travel(const Stroke& s, double t) {
  const double t_acc = AccelerationDuration(s);
  const double tau = t - s.contact_time_s;
  if (tau <= 0.0) {
    const double from_start = std::max(0.0, tau + t_acc);
    return -s.backswing_m + 0.5 * (s.speed_mps / t_acc) * from_start * from_start;
  }
  const double t_f = FollowDuration(s);
  const double into = std::min(tau, t_f);
  return s.speed_mps * into - 0.5 * (s.speed_mps / t_f) * into * into;
}

Eigen::Vector3d PathPoint(const Stroke& s, double u) {
  Eigen::Vector3d up = Eigen::Vector3d::UnitZ() - s.direction.z() * s.direction;
  if (up.norm() < 0.2) up = s.normal - s.normal.dot(s.direction) * s.direction;
  return s.contact_position + s.direction * u + s.arc_per_m * u * u * up.normalized();
}

Eigen::Quaterniond PathOrientation(const Stroke& s, double u) {
  // The face turns slowly along the path (not for a counter hit, which keeps its angle).
  const double turn = s.planned == StrokeType::kCounterHit ? 0.0 : s.face_turn_per_m * u;
  const Eigen::Vector3d axis = s.direction.cross(s.normal);
  Eigen::Vector3d normal =
      axis.norm() > 1e-6 ? Eigen::AngleAxisd(turn, axis.normalized()) * s.normal : s.normal;
  Eigen::Vector3d tip = s.tip;
  if (s.roll_per_m != 0.0) {
    const Eigen::AngleAxisd roll(s.roll_per_m * u, s.direction);
    normal = roll * normal;
    tip = roll * tip;
  }
  return FromTipAndNormal(tip, normal);
}

Eigen::Quaterniond ReadyOrientation(const Stroke& s) {
  return FromTipAndNormal(s.tip, (s.normal + Eigen::Vector3d(0.0, 0.0, 0.3)).normalized());
}

struct Pose {
  Eigen::Vector3d position;
  Eigen::Quaterniond orientation;
};

// The ready position with a gentle sway (a few cm at under 1 Hz), as a waiting player has.
Eigen::Vector3d ReadyPosition(const Stroke& s, double t) {
  return s.ready_position + Eigen::Vector3d(0.015 * std::sin(2.1 * t + s.tremor_phase.x()),
                                            0.02 * std::sin(1.3 * t + s.tremor_phase.y()),
                                            0.01 * std::sin(3.1 * t + s.tremor_phase.z()));
}

Eigen::Vector3d Tremor(const Stroke& s, double t) {
  return s.tremor_m * Eigen::Vector3d(std::sin(2 * M_PI * 9.0 * t + s.tremor_phase.x()),
                                      std::sin(2 * M_PI * 11.0 * t + s.tremor_phase.y()),
                                      std::sin(2 * M_PI * 7.0 * t + s.tremor_phase.z()));
}

Pose PoseAt(const Stroke& s, double t) {
  const double swing_start = s.contact_time_s - AccelerationDuration(s);
  const double swing_end = s.contact_time_s + FollowDuration(s);
  Pose pose;
  if (t < swing_start) {
    const double blend = MinJerk((t - (swing_start - s.backswing_duration_s)) /
                                 s.backswing_duration_s);
    const Eigen::Vector3d ready = ReadyPosition(s, t);
    pose.position = ready + blend * (PathPoint(s, -s.backswing_m) - ready);
    if (s.loop_m != 0.0) pose.position += s.loop_m * std::sin(M_PI * blend) * s.loop_axis;
    pose.orientation = ReadyOrientation(s).slerp(blend, PathOrientation(s, -s.backswing_m));
  } else if (t <= swing_end) {
    const double u = Travel(s, t);
    pose.position = PathPoint(s, u);
    pose.orientation = PathOrientation(s, u);
  } else {
    const double blend = MinJerk((t - swing_end) / s.return_duration_s);
    const Eigen::Vector3d end = PathPoint(s, s.follow_m);
    pose.position = end + blend * (ReadyPosition(s, t) - end);
    pose.orientation = PathOrientation(s, s.follow_m).slerp(blend, ReadyOrientation(s));
  }
  pose.position += Tremor(s, t);
  return pose;
}

}  // namespace

double Stroke::start_time_s() const {
  return contact_time_s - AccelerationDuration(*this) - backswing_duration_s;
}

double Stroke::end_time_s() const {
  return contact_time_s + FollowDuration(*this) + return_duration_s;
}

RacketState Stroke::At(double t) const {
  if (t < start_time_s() || t > end_time_s()) return ReadyPose(*this, t);
  const Pose pose = PoseAt(*this, t);
  constexpr double h = 1e-5;
  RacketState state;
  state.position = pose.position;
  state.orientation = pose.orientation;
  state.velocity = (PoseAt(*this, t + h).position - PoseAt(*this, t - h).position) / (2 * h);
  return state;
}

RacketState ReadyPose(const Stroke& stroke, double t) {
  auto position = [&](double time) -> Eigen::Vector3d {
    return ReadyPosition(stroke, time) + Tremor(stroke, time);
  };
  RacketState state;
  state.position = position(t);
  state.orientation = ReadyOrientation(stroke);
  state.velocity = (position(t + 1e-5) - position(t - 1e-5)) / 2e-5;
  return state;
}

}  // namespace ttv::sim
