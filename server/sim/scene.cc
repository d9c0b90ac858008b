#include "sim/scene.h"

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>
#include <random>

namespace ttv::sim {
namespace {

constexpr double kSampleStep = 0.001;  // s, dense ball samples within a segment

double Uniform(std::mt19937_64& rng, double lo, double hi) {
  return std::uniform_real_distribution<double>(lo, hi)(rng);
}

double MinJerk(double s) {
  s = std::clamp(s, 0.0, 1.0);
  return s * s * s * (10.0 + s * (-15.0 + 6.0 * s));
}

// Pure flight (no contacts) for `duration` seconds.
BallState FlyFree(const AeroOptions& aero, BallState state, double duration) {
  const int steps = std::max(1, static_cast<int>(std::ceil(duration / kSampleStep)));
  const double dt = duration / steps;
  for (int i = 0; i < steps; ++i) state = Rk4Step(aero, state, dt);
  return state;
}

// The launch velocity that brings the ball from `start` to `target` in `duration` (Newton on
// the flight model, finite-difference Jacobian).
Eigen::Vector3d SolveLaunch(const AeroOptions& aero, const Eigen::Vector3d& start,
                            const Eigen::Vector3d& spin, const Eigen::Vector3d& target,
                            double duration) {
  Eigen::Vector3d v = (target - start) / duration;
  v.z() += 0.5 * aero.gravity * duration;
  auto land = [&](const Eigen::Vector3d& velocity) {
    BallState s;
    s.position = start;
    s.velocity = velocity;
    s.spin = spin;
    return FlyFree(aero, s, duration).position;
  };
  for (int iteration = 0; iteration < 8; ++iteration) {
    const Eigen::Vector3d error = land(v) - target;
    if (error.norm() < 1e-6) break;
    Eigen::Matrix3d jacobian;
    for (int k = 0; k < 3; ++k) {
      Eigen::Vector3d dv = v;
      dv[k] += 1e-4;
      jacobian.col(k) = (land(dv) - land(v)) / 1e-4;
    }
    v -= jacobian.partialPivLu().solve(error);
  }
  return v;
}

// Moves a planned stroke so that its red face's centre is at `contact` at contact time.
void MoveStroke(Stroke* stroke, const Eigen::Vector3d& contact) {
  const Eigen::Vector3d shift = contact - stroke->contact_position;
  stroke->contact_position += shift;
  stroke->ready_position += shift;
}

std::vector<StrokeType> BalancedTypes(const std::vector<StrokeType>& allowed,
                                      std::mt19937_64& rng) {
  std::vector<StrokeType> round = allowed;
  if (round.empty()) {
    for (int i = 1; i <= kNumStrokeTypes; ++i) round.push_back(static_cast<StrokeType>(i));
  }
  std::shuffle(round.begin(), round.end(), rng);
  return round;
}

}  // namespace

const char* ScenarioTypeName(ScenarioType type) {
  return kScenarioTypes.Name(type, "rally").data();  // the names are literals: NUL-terminated
}

Status SceneOptions::Check() const {
  for (const std::string& look : racket_looks) {
    if (const Result<RacketLook> found = FindRacketLook(look); !found.ok()) return found.status();
  }
  if (type == ScenarioType::kCalibrationBoard) {
    TTV_OPTION_GE(duration_s, 0.0);  // 0: as long as the plan
  } else {
    TTV_OPTION_GT(duration_s, 0.0);
  }
  TTV_OPTION_LE(duration_s, 3600.0);
  TTV_RETURN_IF_ERROR(physics.Check().WithPrefix("physics"));
  TTV_RETURN_IF_ERROR(rubber.Check().WithPrefix("rubber"));
  TTV_OPTION_GE(racket_poses, 1);
  TTV_OPTION_GT(pose_hold_s, 0.0);
  TTV_OPTION_GT(board_hold_s, 0.0);
  TTV_OPTION_GE(intrinsics_views, 1);
  TTV_OPTION_LE(intrinsics_views, 200);
  TTV_OPTION_GE(extrinsics_views, 1);
  TTV_OPTION_LE(extrinsics_views, 500);
  TTV_OPTION_GE(board_thickness_m, 0.0);
  TTV_OPTION_LE(board_thickness_m, 0.05);
  if (board_columns != 0 || board_rows != 0 || board_square_m != 0.0) {
    if (board == BoardType::kCharuco) {
      return Status::BadField("board_columns", "the simulated ChArUco board is fixed (7x5 squares of 50 mm)");
    }
    TTV_OPTION_GE(board_columns, 3);
    TTV_OPTION_LE(board_columns, 30);
    TTV_OPTION_GE(board_rows, 3);
    TTV_OPTION_LE(board_rows, 30);
    TTV_OPTION_GE(board_square_m, 0.005);
    TTV_OPTION_LE(board_square_m, 0.5);
  }
  if (type == ScenarioType::kCalibrationBoard && table_placements.empty() &&
      (calibration_mode == CalibrationMode::kTable || calibration_mode == CalibrationMode::kFull)) {
    return Status::BadField("table_placements", "the table step needs one placement or more");
  }
  TTV_OPTION_GT(launch_speed_min_mps, 1.0);
  TTV_OPTION_GE(launch_speed_max_mps, launch_speed_min_mps);
  TTV_OPTION_LE(launch_speed_max_mps, 30.0);
  TTV_OPTION_GE(launch_spin_max_rad_s, 0.0);
  return Status::Ok();
}

Result<Scene> Scene::Build(const SceneOptions& options) {
  TTV_RETURN_IF_ERROR(options.Check());
  Result<PlayerProfile> player = MakePlayerProfile(options.player);
  if (!player.ok()) return player.status();
  Scene scene(options);
  scene.player_ = *player;
  for (const std::string& name : options.racket_looks) {
    for (const RacketLook& look : StandardRacketLooks()) {
      if (look.name == name) scene.looks_.push_back(&look);
    }
  }
  switch (options.type) {
    case ScenarioType::kRally: scene.BuildRally(true, true); break;
    case ScenarioType::kStrokes: scene.BuildRally(false, true); break;
    case ScenarioType::kBallFlights: scene.BuildRally(true, false); break;
    case ScenarioType::kRacketPoses: scene.BuildRacketPoses(); break;
    case ScenarioType::kCalibrationBoard:
      TTV_RETURN_IF_ERROR(scene.BuildBoard());
      break;
  }
  std::sort(scene.events_.begin(), scene.events_.end(),
            [](const SceneEvent& a, const SceneEvent& b) { return a.time_s < b.time_s; });
  return scene;
}

std::optional<BallState> Scene::Fly(double t0, const BallState& start, double stop_s,
                                    double hit_s) {
  BallWorld world(options_.physics);
  world.Reset(t0, start);
  Segment segment;
  segment.start_s = t0;
  segment.samples.push_back(start);
  const double end_s = hit_s >= 0.0 ? std::min(hit_s, stop_s) : stop_s;
  std::vector<FlightEvent> events;
  while (world.time() < end_s - 1e-12) {
    const double next = std::min(end_s, t0 + segment.samples.size() * kSampleStep);
    events.clear();
    world.AdvanceTo(next, &events);
    for (const FlightEvent& event : events) {
      if (event.type == FlightEventType::kFloor) continue;  // the ball is dead, no truth event
      events_.push_back({FlightEventName(event.type), event.time_s, event.position, event.velocity_in,
                         event.velocity_out});
    }
    segment.samples.push_back(world.state());
    const bool far = std::abs(world.state().position.x()) > 4.0 ||
                     std::abs(world.state().position.y()) > 3.0;
    if (!world.in_play() || far) break;
  }
  segment.end_s = world.time();
  const bool reached_hit = hit_s >= 0.0 && world.in_play() && std::abs(world.time() - hit_s) < 1e-9;
  const BallState last = world.state();
  segments_.push_back(std::move(segment));
  if (reached_hit) return last;
  return std::nullopt;
}

std::optional<BallState> Scene::BallAt(double t) const {
  for (const Segment& segment : segments_) {
    if (t < segment.start_s || t > segment.end_s) continue;
    // Samples are on a kSampleStep grid except possibly the last; replay from the one before t.
    const size_t last_on_grid = segment.samples.size() >= 2 ? segment.samples.size() - 2 : 0;
    const size_t k = std::min(last_on_grid,
                              static_cast<size_t>((t - segment.start_s) / kSampleStep));
    BallWorld world(options_.physics);
    world.Reset(segment.start_s + k * kSampleStep, segment.samples[k]);
    world.AdvanceTo(t);
    if (!world.in_play()) return std::nullopt;
    return world.state();
  }
  return std::nullopt;
}

std::optional<double> Scene::FindHitTime(double after_s, double hit_x) const {
  // The ball after its bounce on the player's half crosses the hitting x while in reach.
  bool bounced = false;
  for (const SceneEvent& e : events_) {
    if (e.time_s > after_s && e.type == "bounce" && e.position.x() < 0.0) {
      bounced = true;
      after_s = e.time_s;
      break;
    }
  }
  if (!bounced) return std::nullopt;
  for (double t = after_s + 0.01; t < after_s + 1.0; t += 0.0005) {
    const std::optional<BallState> ball = BallAt(t);
    if (!ball) return std::nullopt;
    if (ball->position.x() <= hit_x) {
      if (ball->position.z() < 0.05 || ball->position.z() > 0.7) return std::nullopt;
      return t;
    }
  }
  return std::nullopt;
}

void Scene::BuildRally(bool with_ball, bool with_strokes) {
  std::mt19937_64 rng(options_.seed);
  const double r = kBallRadius;
  std::vector<StrokeType> round;
  double t = 0.4;
  double previous_end = 0.0;
  while (t < options_.duration_s - 1.2) {
    if (round.empty()) round = BalancedTypes(options_.stroke_types, rng);
    const StrokeType type = round.back();
    if (!with_ball) {
      // Shadow strokes: no ball, the contact is the swing's peak speed.
      Stroke stroke = PlanStroke(type, player_, 0.0, Eigen::Vector3d::Zero(), rng);
      MoveStroke(&stroke, TypicalContactPoint(rng, stroke.left_handed) + stroke.contact_offset);
      stroke.contact_time_s = previous_end + (stroke.contact_time_s - stroke.start_time_s()) +
                              Uniform(rng, 0.15, 0.5);
      if (stroke.end_time_s() > options_.duration_s) break;
      previous_end = stroke.end_time_s();
      t = previous_end;
      LabelStroke(&stroke);
      LabelStroke(&stroke);
    strokes_.push_back(stroke);
      round.pop_back();
      continue;
    }
    // The robot's ball: from its end to the player's half.
    BallState launch;
    launch.position = {1.55, Uniform(rng, -0.35, 0.35), Uniform(rng, 0.1, 0.3)};
    const Eigen::Vector3d target(Uniform(rng, -1.1, -0.45), Uniform(rng, -0.55, 0.55), r);
    const double speed = Uniform(rng, options_.launch_speed_min_mps, options_.launch_speed_max_mps);
    double flight_s = (target - launch.position).head<2>().norm() / speed;
    const double w = options_.launch_spin_max_rad_s;
    launch.spin = {Uniform(rng, -0.3 * w, 0.3 * w), Uniform(rng, -w, w), Uniform(rng, -0.5 * w, 0.5 * w)};
    // A robot aims over the net: loft the ball (longer flight) until it clears by 3 cm.
    for (int attempt = 0; attempt < 12; ++attempt) {
      launch.velocity =
          SolveLaunch(options_.physics.aero, launch.position, launch.spin, target, flight_s);
      BallState probe = launch;
      while (probe.position.x() > 0.0 && probe.position.z() > -0.5) {
        probe = Rk4Step(options_.physics.aero, probe, kSampleStep);
      }
      if (probe.position.z() > kNetHeight + kBallRadius + 0.03) break;
      flight_s *= 1.1;
    }
    if (!with_strokes) {
      Fly(t, launch, t + 2.5, -1.0);
      t = std::max(t + Uniform(rng, 1.0, 1.6), segments_.back().end_s + Uniform(rng, 0.2, 0.5));
      continue;
    }
    // Probe the flight to find where the player meets the ball.
    Scene probe(options_);
    probe.Fly(t, launch, t + 2.5, -1.0);
    const double hit_x = Uniform(rng, -1.85, -1.55);
    const std::optional<double> hit_s = probe.FindHitTime(t, hit_x);
    if (!hit_s) {
      Fly(t, launch, t + 2.5, -1.0);  // a ball the player lets go
      t = segments_.back().end_s + Uniform(rng, 0.2, 0.5);
      continue;
    }
    const std::optional<BallState> ball_at_hit = probe.BallAt(*hit_s);
    Stroke stroke = PlanStroke(type, player_, *hit_s, ball_at_hit->position, rng);
    MoveStroke(&stroke, ball_at_hit->position - r * stroke.normal);
    if (stroke.start_time_s() < previous_end + 0.05) {
      t += previous_end + 0.05 - stroke.start_time_s();  // not ready yet: serve later
      continue;
    }
    std::optional<BallState> incoming = Fly(t, launch, *hit_s + 1.0, *hit_s);
    if (!incoming) incoming = ball_at_hit;
    const RacketState racket = stroke.At(*hit_s);
    const BallState outgoing = Collide(options_.rubber, *incoming, stroke.normal, racket.velocity);
    events_.push_back({"hit", *hit_s, incoming->position});
    Fly(*hit_s, outgoing, *hit_s + 2.0, -1.0);
    strokes_.push_back(stroke);
    round.pop_back();
    previous_end = stroke.end_time_s();
    // One ball in play at a time: the next comes after this one is dead or gone.
    t = std::max(previous_end - 0.3, segments_.back().end_s) + Uniform(rng, 0.2, 0.5);
  }
}

void Scene::BuildRacketPoses() {
  std::mt19937_64 rng(options_.seed);
  double t = 0.0;
  const double period = options_.frame_period_s;
  const auto switch_time = [&](int i) {
    const double nominal = i * options_.pose_hold_s;
    if (!(period > 0.0) || i == 0) return nominal;
    const double phase = options_.first_exposure_end_s;
    return phase + std::round((nominal - phase) / period) * period +
           0.5 * std::max(0.0, period - options_.exposure_s);
  };
  // As many poses as the duration holds (at most racket_poses).
  const int poses = std::min(options_.racket_poses,
                             static_cast<int>(std::ceil(options_.duration_s / options_.pose_hold_s - 1e-9)));
  for (int i = 0; i < poses; ++i) {
    StaticPose pose;
    pose.start_s = switch_time(i);
    pose.end_s = switch_time(i + 1);
    // As the racket seed paper's KUKA test: the red face towards the racket cameras, tilted.
    const Eigen::Vector3d normal =
        (Eigen::AngleAxisd(Uniform(rng, -0.6, 0.6), Eigen::Vector3d::UnitZ()) *
         Eigen::AngleAxisd(Uniform(rng, -0.6, 0.5), Eigen::Vector3d::UnitY()) *
         Eigen::Vector3d::UnitX());
    const Eigen::Vector3d up =
        Eigen::AngleAxisd(Uniform(rng, -1.2, 1.2), normal) * Eigen::Vector3d::UnitZ();
    const Eigen::Vector3d x = (up - up.dot(normal) * normal).normalized();
    Eigen::Matrix3d r;
    r << x, normal.cross(x), normal;
    pose.racket.orientation = Eigen::Quaterniond(r);
    pose.racket.position = {Uniform(rng, -1.95, -1.5), Uniform(rng, -0.5, 0.5),
                            Uniform(rng, 0.05, 0.5)};
    static_poses_.push_back(pose);
    t = pose.end_s;
  }
  options_.duration_s = std::max(options_.duration_s, t);
}

std::vector<BoardPlacement> DefaultBoardPlacements() {
  return {{-0.685, 0.0, 0.0}};
}

namespace {
constexpr auto kCalibrationSteps = MakeEnumNames<CalibrationStep>({{CalibrationStep::kIntrinsics, "intrinsics"},
                                                                   {CalibrationStep::kExtrinsics, "extrinsics"},
                                                                   {CalibrationStep::kTable, "table"}});
}  // namespace

const char* CalibrationStepName(CalibrationStep step) { return kCalibrationSteps.Name(step, "intrinsics").data(); }

BoardPose MakeBoard(BoardType type, double thickness_m) {
  BoardPose board;
  board.type = type;
  board.thickness_m = thickness_m;
  if (type == BoardType::kCharuco) {
    board.cols = 7;
    board.rows = 5;
    board.square_m = 0.05;
    board.marker_m = 0.037;
  }
  return board;
}

BoardPose PlaceBoardOnTable(const BoardPose& board, const BoardPlacement& placement) {
  BoardPose pose = board;
  const double yaw = placement.yaw_deg * M_PI / 180.0;
  const Eigen::Vector3d x(std::cos(yaw), std::sin(yaw), 0.0), z(0.0, 0.0, -1.0);
  Eigen::Matrix3d r;
  r << x, z.cross(x), z;
  pose.table_from_board = Eigen::Quaterniond(r);
  const Eigen::Vector3d centre(placement.x_m, placement.y_m, board.thickness_m);
  pose.position = centre - r * Eigen::Vector3d(board.width_m() / 2, board.height_m() / 2, 0.0);
  return pose;
}

RacketState Scene::RacketAt(double t) const {
  if (!static_poses_.empty()) {
    for (const StaticPose& pose : static_poses_) {
      if (t >= pose.start_s && t < pose.end_s) return pose.racket;
    }
    return static_poses_.back().racket;
  }
  if (strokes_.empty()) {
    // An idle player (ball_flights): the ready pose of a stroke never played.
    static const Stroke idle = [] {
      std::mt19937_64 rng(7);
      Stroke s = PlanStroke(StrokeType::kCounterHit, PlayerProfile{}, -100.0,
                            Eigen::Vector3d(-1.7, -0.3, 0.2), rng);
      return s;
    }();
    return ReadyPose(idle, t);
  }
  const auto next = std::lower_bound(
      strokes_.begin(), strokes_.end(), t,
      [](const Stroke& s, double time) { return s.end_time_s() < time; });
  if (next == strokes_.end()) return ReadyPose(strokes_.back(), t);
  if (t >= next->start_time_s()) return next->At(t);
  if (next == strokes_.begin()) return ReadyPose(*next, t);
  const Stroke& previous = *(next - 1);
  const double gap = next->start_time_s() - previous.end_time_s();
  const double u = std::clamp((t - previous.end_time_s()) / gap, 0.0, 1.0);
  const double blend = MinJerk(u);
  const double blend_rate = 30.0 * u * u * (1.0 - u) * (1.0 - u) / gap;  // d MinJerk / dt
  const RacketState a = ReadyPose(previous, t), b = ReadyPose(*next, t);
  RacketState out = a;
  out.position = a.position + blend * (b.position - a.position);
  out.orientation = a.orientation.slerp(blend, b.orientation);
  out.velocity = a.velocity + blend * (b.velocity - a.velocity) + blend_rate * (b.position - a.position);
  return out;
}

BodyPose Scene::BodyAt(double t, const RacketState& racket) const {
  const Stroke* reference = nullptr;
  for (const Stroke& s : strokes_) {
    reference = &s;
    if (s.end_time_s() >= t) break;
  }
  const double side = reference != nullptr && reference->left_handed ? 1.0 : -1.0;
  const Eigen::Vector3d hand = racket.position - racket.tip_direction() * 0.17;
  const double x = -2.25 + 0.04 * std::sin(0.9 * t);
  const double y = 0.4 * hand.y() - 0.22 * side;
  BodyPose body;
  const Eigen::Vector3d hip(x, y, 0.15), neck(x, y, 0.55);
  body.parts.push_back({hip, neck, 0.17, 0});
  body.parts.push_back({Eigen::Vector3d(x, y + 0.1, 0.1), Eigen::Vector3d(x, y + 0.12, -0.76), 0.08, 0});
  body.parts.push_back({Eigen::Vector3d(x, y - 0.1, 0.1), Eigen::Vector3d(x, y - 0.12, -0.76), 0.08, 0});
  // Shoes, stepping with the player's sway (the floor is z = -0.76 m).
  for (const double foot : {0.12, -0.12}) {
    const double step = 0.03 * std::sin(1.7 * t + (foot > 0 ? 0.0 : M_PI));
    body.parts.push_back({Eigen::Vector3d(x - 0.06 + step, y + foot, -0.725),
                          Eigen::Vector3d(x + 0.10 + step, y + foot, -0.725), 0.035, 2});
  }
  const Eigen::Vector3d head(x + 0.02, y, 0.8);
  body.parts.push_back({head, head, 0.1, 1});
  const Eigen::Vector3d shoulder(x + 0.03, y + 0.2 * side, 0.57);
  const Eigen::Vector3d elbow = shoulder + 0.5 * (hand - shoulder) + Eigen::Vector3d(-0.05, 0.0, -0.12);
  body.parts.push_back({shoulder, elbow, 0.05, 0});
  body.parts.push_back({elbow, hand, 0.045, 0});
  const Eigen::Vector3d other(x + 0.02, y - 0.2 * side, 0.57);
  body.parts.push_back({other, Eigen::Vector3d(x + 0.18, y - 0.26 * side, 0.28), 0.05, 0});
  return body;
}

SceneSample Scene::At(double t) const {
  SceneSample sample;
  if (options_.type == ScenarioType::kCalibrationBoard) {
    if (board_keys_.empty()) return sample;
    const auto after =
        std::upper_bound(board_keys_.begin(), board_keys_.end(), t,
                         [](double time, const BoardKey& key) { return time < key.time_s; });
    const size_t k =
        after == board_keys_.begin() ? 0 : static_cast<size_t>(after - board_keys_.begin()) - 1;
    const BoardKey& key = board_keys_[k];
    const double into = t - key.time_s;
    if (into > key.hold_s && k + 1 < board_keys_.size()) {
      const BoardKey& next = board_keys_[k + 1];
      sample.board =
          BlendBoards(key.pose, next.pose,
                      MinJerk((into - key.hold_s) / (next.time_s - key.time_s - key.hold_s)));
    } else {
      sample.board = key.pose;
    }
    return sample;
  }
  sample.ball = BallAt(t);
  sample.racket = RacketAt(t);
  if (looks_.size() == 1) sample.racket_look = looks_.front();
  if (looks_.size() > 1) {
    // The pose (or the stroke) the instant belongs to picks the look.
    size_t index = 0;
    if (!static_poses_.empty()) {
      while (index + 1 < static_poses_.size() && t >= static_poses_[index].end_s) ++index;
    } else {
      while (index + 1 < strokes_.size() && t > strokes_[index].end_time_s()) ++index;
    }
    sample.racket_look = looks_[index % looks_.size()];
  }
  if (options_.type != ScenarioType::kRacketPoses) sample.body = BodyAt(t, *sample.racket);
  for (const Stroke& s : strokes_) {
    if (t >= s.start_time_s() && t <= s.end_time_s()) sample.stroke = &s;
  }
  return sample;
}

std::vector<SceneEvent> Scene::EventsBetween(double t0, double t1) const {
  std::vector<SceneEvent> out;
  for (const SceneEvent& e : events_) {
    if (e.time_s > t0 && e.time_s <= t1) out.push_back(e);
  }
  return out;
}

}  // namespace ttv::sim
