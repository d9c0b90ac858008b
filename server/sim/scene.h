// A scenario's world over time: the ball's flights (launches from the robot's end, bounces, net,
// racket hits), the player's strokes and body, static racket poses, or a calibration board,
// all precomputed at build time so that any instant (a motion-blur sub-sample, a camera's own
// timestamp) can be queried exactly and the same seed gives the same world.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <optional>
#include <string>
#include <vector>

#include "core/camera.h"
#include "core/enum_names.h"
#include "core/status.h"
#include "sim/ball_world.h"
#include "sim/racket_look.h"
#include "sim/stroke.h"

namespace ttv::sim {

enum class ScenarioType { kRally, kStrokes, kBallFlights, kRacketPoses, kCalibrationBoard };
inline constexpr auto kScenarioTypes = MakeEnumNames<ScenarioType>(
    {{ScenarioType::kRally, "rally"}, {ScenarioType::kStrokes, "strokes"}, {ScenarioType::kBallFlights, "ball_flights"},
     {ScenarioType::kRacketPoses, "racket_poses"}, {ScenarioType::kCalibrationBoard, "calibration_board"}});
const char* ScenarioTypeName(ScenarioType type);

enum class BoardType { kCheckerboard, kCharuco };

// What a calibration_board scene does (the calibration issue): `intrinsics` holds the board
// close in front of each camera in turn, `extrinsics` through the volume above the table where
// two or more cameras see it, `table` flat on the table at each placement; `full` all three in
// that order.
enum class CalibrationMode { kIntrinsics, kExtrinsics, kTable, kFull };
enum class CalibrationStep { kIntrinsics, kExtrinsics, kTable };
const char* CalibrationStepName(CalibrationStep step);  // "intrinsics" | "extrinsics" | "table"

// A place on the table where the board is laid flat, printed face up; the same as
// calib::TablePlacement (calib/calibration.h): the centre of the printed pattern at
// (x_m, y_m, thickness) in the table frame, board x = table +x turned by yaw_deg about +z,
// board z = table -z (down, into the table), board y = z x x.
struct BoardPlacement {
  double x_m = 0.0;
  double y_m = 0.0;
  double yaw_deg = 0.0;
};
// The centre of the player's half of the table, board x along table +x (calib's default).
std::vector<BoardPlacement> DefaultBoardPlacements();

struct SceneOptions {
  ScenarioType type = ScenarioType::kRally;
  double duration_s = 10.0;
  uint64_t seed = 1;
  std::string player = "club";                // a style of PlayerStyleNames (sim/stroke.h)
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
  // kCalibrationBoard. Every pose is held still for board_hold_s, then the board moves (min-jerk)
  // to the next for board_hold_s; a table placement is held 2 * board_hold_s. duration_s 0: as
  // long as the plan (Scene::calibration_plan()); a shorter duration cuts it, after a longer one
  // the board rests at its last pose.
  BoardType board = BoardType::kCheckerboard;
  // A checkerboard of other squares than the renderer's 10x7 of 60 mm (0: that one); the
  // ChArUco board is fixed.
  int board_columns = 0, board_rows = 0;
  double board_square_m = 0.0;
  double board_hold_s = 0.4;
  CalibrationMode calibration_mode = CalibrationMode::kFull;
  std::vector<std::string> board_cameras;  // the cameras to calibrate (empty: all)
  int intrinsics_views = 14;               // poses per camera
  int extrinsics_views = 24;               // poses seen by two cameras or more
  std::vector<BoardPlacement> table_placements = DefaultBoardPlacements();
  double board_thickness_m = 0.003;  // the printed face above the table when laid flat
  // The rig's cameras (the simulator sets them from its rig): intrinsics and extrinsics poses
  // are placed where these cameras see the whole board.
  std::vector<CameraModel> cameras;
  // Racket looks (sim/racket_look.h names) cycled over the racket: one per static pose in
  // racket_poses, one per stroke otherwise; empty: the nominal look.
  std::vector<std::string> racket_looks;
  double launch_speed_min_mps = 4.0;          // robot's balls
  double launch_speed_max_mps = 9.0;
  double launch_spin_max_rad_s = 120.0;

  Status Check() const;
};

struct SceneEvent {
  std::string type;  // "bounce" | "net" | "hit" | "floor"
  double time_s = 0.0;
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
  // The ball just before and just after the contact (bounce, net; a hit: zero), m/s.
  Eigen::Vector3d velocity_in = Eigen::Vector3d::Zero();
  Eigen::Vector3d velocity_out = Eigen::Vector3d::Zero();
};

// The player's body as capsules (segment end points and radius, m) and a head sphere.
struct Capsule {
  Eigen::Vector3d a = Eigen::Vector3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  double radius = 0.0;
  int material = 0;  // 0 shirt, 1 skin, 2 shoe
};
struct BodyPose {
  std::vector<Capsule> parts;
};

// A flat calibration board: squares of `square_m`, `cols` x `rows` squares, its frame at the
// top-left corner of the printed pattern with x along the columns, y along the rows, z into the
// board (seen from the printed side x, y, z form a right-handed frame like a camera's). Printed
// on one side only (the side a camera on the board's -z side sees); the back, `thickness_m`
// behind the print, is a plain grey. A white border of margin_m() surrounds the pattern.
// The renderer's boards (calib::SimCheckerboard(), SimCharuco()): a checkerboard of 10x7
// squares of 60 mm whose top-left square is black, and a ChArUco board of 7x5 squares of 50 mm
// with 37 mm DICT_4X4_50 markers.
struct BoardPose {
  BoardType type = BoardType::kCheckerboard;
  int cols = 10, rows = 7;
  double square_m = 0.06;
  double marker_m = 0.0;  // ChArUco: marker side
  double thickness_m = 0.003;
  Eigen::Quaterniond table_from_board = Eigen::Quaterniond::Identity();
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  // board origin in the table frame

  double width_m() const { return cols * square_m; }   // the pattern, along x
  double height_m() const { return rows * square_m; }  // along y
  double margin_m() const { return 0.5 * square_m; }
  Eigen::Vector3d InTable(const Eigen::Vector3d& point_in_board) const {
    return position + table_from_board * point_in_board;
  }
  Eigen::Vector3d CentreInTable() const { return InTable({width_m() / 2, height_m() / 2, 0.0}); }
  Eigen::Vector3d NormalInTable() const { return table_from_board * Eigen::Vector3d::UnitZ(); }
};

// The board the renderer draws for `type`, at the table frame's origin.
BoardPose MakeBoard(BoardType type, double thickness_m = 0.003);
// Between two poses of one board: its centre moved linearly, its orientation slerped (s in [0, 1]).
BoardPose BlendBoards(const BoardPose& a, const BoardPose& b, double s);
// `board` laid on the table at `placement` (BoardPlacement's formula).
BoardPose PlaceBoardOnTable(const BoardPose& board, const BoardPlacement& placement);

// How a camera sees a board pose (geometry only: the table top and the net occlude; nothing
// else is in a calibration scene).
struct BoardView {
  bool inside_image = false;     // the whole board, white border included, in front of the camera
                                 // and inside the image
  bool printed_side = false;     // the camera is on the printed side
  bool unoccluded = false;       // neither the table top nor the net hides any part of it
  double view_angle_rad = M_PI;  // between the print's normal and the ray to the camera, at
                                 // the pattern's centre
  double width_fraction = 0.0;   // the pattern's bounding box in the image / image width
  double area_fraction = 0.0;    // the pattern's area in the image / image area
  // Seen whole, printed side, unoccluded.
  bool whole() const { return inside_image && printed_side && unoccluded; }
};
BoardView ViewBoard(const CameraModel& camera, const BoardPose& board);
// Whether the board (both faces, border included) stays out of the table top and the net, by
// at least `margin_m`.
bool BoardClearOfTable(const BoardPose& board, double margin_m = 0.0);

// The extrinsics step counts a camera as seeing a pose when it sees it whole, within this view
// angle, covering at least this fraction of its image.
constexpr double kExtrinsicsMaxViewAngleRad = 60.0 * M_PI / 180.0;
constexpr double kExtrinsicsMinAreaFraction = 0.01;

// One held-still interval of a calibration scene: what the operator was doing (not the pose).
struct CalibrationPlanRow {
  double start_s = 0.0, end_s = 0.0;  // scene time, the board still in between
  CalibrationStep step = CalibrationStep::kIntrinsics;
  int camera = -1;     // kIntrinsics: index into SceneOptions::cameras; else -1
  int placement = -1;  // kTable: index into table_placements; else -1
};

struct SceneSample {
  std::optional<BallState> ball;      // absent before a launch and after the ball is dead
  std::optional<RacketState> racket;  // absent in calibration scenes
  std::optional<BodyPose> body;       // absent in racket_poses (a robot holds the racket)
  std::optional<BoardPose> board;
  const Stroke* stroke = nullptr;     // the stroke under way, if any
  // The racket's look (SceneOptions::racket_looks); null without a list: the nominal look.
  const RacketLook* racket_look = nullptr;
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
  // kCalibrationBoard: the held-still intervals in time order (cut at duration_s).
  const std::vector<CalibrationPlanRow>& calibration_plan() const { return plan_; }

 private:
  struct Segment {  // one free flight: from a launch, bounce or hit to the next contact
    double start_s = 0.0, end_s = 0.0;
    std::vector<BallState> samples;  // every kSampleStep from start_s
  };
  struct StaticPose {
    double start_s = 0.0, end_s = 0.0;
    RacketState racket;
  };
  struct BoardKey {  // the board arrives at `pose` at time_s, holds it for hold_s, then moves
    double time_s = 0.0;
    double hold_s = 0.0;
    BoardPose pose;
    bool on_table = false;
  };

  explicit Scene(SceneOptions options) : options_(std::move(options)) {}
  void BuildRally(bool with_ball, bool with_strokes);
  void BuildRacketPoses();
  Status BuildBoard();
  // The poses of each step, in order; fail when a camera cannot be served.
  Result<std::vector<BoardPose>> IntrinsicsPoses(const BoardPose& base, size_t camera) const;
  Result<std::vector<BoardPose>> ExtrinsicsPoses(const BoardPose& base,
                                                 const std::vector<size_t>& cameras) const;
  // Appends a key, with via keys first where the straight move would cut the table.
  void AddBoardKey(const BoardPose& pose, double hold_s, bool lower_onto_table);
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
  std::vector<const RacketLook*> looks_;  // options_.racket_looks resolved
  std::vector<CalibrationPlanRow> plan_;
  PlayerProfile player_;
};

}  // namespace ttv::sim
