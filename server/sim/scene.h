// A scenario's world over time: the ball's flights (launches from the robot's end, bounces, net,
// racket hits), the player's strokes and body, static racket poses, or a calibration board,
// all precomputed at build time so that any instant (a motion-blur sub-sample, a camera's own
// timestamp) can be queried exactly and the same seed gives the same world.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <optional>
#include <string>
#include <vector>

#include "core/status.h"
#include "sim/ball_world.h"
#include "sim/stroke.h"

namespace ttv::sim {

enum class ScenarioType { kRally, kStrokes, kBallFlights, kRacketPoses, kCalibrationBoard };
const char* ScenarioTypeName(ScenarioType type);

enum class BoardType { kCheckerboard, kCharuco };

struct SceneOptions {
  ScenarioType type = ScenarioType::kRally;
  double duration_s = 10.0;
  uint64_t seed = 1;
  std::string player = "club";                // club | pro
  std::vector<StrokeType> stroke_types;       // empty: all five, balanced
  BallWorldOptions physics;
  ContactOptions rubber{0.80, 0.60};          // racket rubber: restitution, friction
  int racket_poses = 50;                      // kRacketPoses: number of static poses
  double pose_hold_s = 0.2;                   // kRacketPoses: how long each is held
  // kRacketPoses: when > 0 (the simulator sets them from the rig), the poses change in the
  // dead time between two exposures, never during one (a frame sees one pose, as the KUKA
  // test's images did): switches snap to frame_period_s, then move to the gap's middle.
  double frame_period_s = 0.0;
  double exposure_s = 0.0;
  double first_exposure_end_s = 0.0;
  BoardType board = BoardType::kCheckerboard; // kCalibrationBoard
  double board_hold_s = 0.4;                  // board still, then moving for as long
  double launch_speed_min_mps = 4.0;          // robot's balls
  double launch_speed_max_mps = 9.0;
  double launch_spin_max_rad_s = 120.0;

  Status Check() const;
};

struct SceneEvent {
  std::string type;  // "bounce" | "net" | "hit" | "floor"
  double time_s = 0.0;
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
};

// The player's body as capsules (segment end points and radius, m) and a head sphere.
struct Capsule {
  Eigen::Vector3d a = Eigen::Vector3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  double radius = 0.0;
  int material = 0;  // 0 shirt, 1 skin
};
struct BodyPose {
  std::vector<Capsule> parts;
};

// A flat calibration board: squares of `square_m`, `cols` x `rows` squares, its frame at the
// top-left corner of the pattern with x along the columns, y along the rows, z into the board.
struct BoardPose {
  BoardType type = BoardType::kCheckerboard;
  int cols = 9, rows = 7;
  double square_m = 0.04;
  Eigen::Quaterniond table_from_board = Eigen::Quaterniond::Identity();
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  // board origin in the table frame
};

struct SceneSample {
  std::optional<BallState> ball;      // absent before a launch and after the ball is dead
  std::optional<RacketState> racket;  // absent in calibration scenes
  std::optional<BodyPose> body;       // absent in racket_poses (a robot holds the racket)
  std::optional<BoardPose> board;
  const Stroke* stroke = nullptr;     // the stroke under way, if any
};

class Scene {
 public:
  static Result<Scene> Build(const SceneOptions& options);

  SceneSample At(double t) const;
  // Events with t0 < time <= t1, in time order.
  std::vector<SceneEvent> EventsBetween(double t0, double t1) const;
  const std::vector<Stroke>& strokes() const { return strokes_; }
  double duration_s() const { return options_.duration_s; }
  const SceneOptions& options() const { return options_; }

 private:
  struct Segment {  // one free flight: from a launch, bounce or hit to the next contact
    double start_s = 0.0, end_s = 0.0;
    std::vector<BallState> samples;  // every kSampleStep from start_s
  };
  struct StaticPose {
    double start_s = 0.0, end_s = 0.0;
    RacketState racket;
  };
  struct BoardKey {
    double time_s = 0.0;
    BoardPose pose;
  };

  explicit Scene(SceneOptions options) : options_(std::move(options)) {}
  void BuildRally(bool with_ball, bool with_strokes);
  void BuildRacketPoses();
  void BuildBoard();
  // Simulates a flight from `start` at `t0` until the ball dies, `stop_s` or `hit_s` (if >= 0);
  // appends its segments and events. Returns the state at hit_s when reached.
  std::optional<BallState> Fly(double t0, const BallState& start, double stop_s, double hit_s);
  std::optional<double> FindHitTime(double after_s, double hit_x) const;
  std::optional<BallState> BallAt(double t) const;
  RacketState RacketAt(double t) const;
  BodyPose BodyAt(double t, const RacketState& racket) const;

  SceneOptions options_;
  std::vector<Segment> segments_;
  std::vector<SceneEvent> events_;
  std::vector<Stroke> strokes_;
  std::vector<StaticPose> static_poses_;
  std::vector<BoardKey> board_keys_;
  PlayerProfile player_;
};

}  // namespace ttv::sim
