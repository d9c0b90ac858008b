#include "app/calibration_checks.h"

#include <algorithm>
#include <cstdio>
#include <limits>
#include <optional>
#include <string>
#include <vector>

namespace ttv {
namespace {

std::string Px(double px) {
  char text[32];
  std::snprintf(text, sizeof(text), "%.1f px", px);
  return text;
}

// The steps that see the board from afar (extrinsics above the table, table registration) need
// its squares large enough for the detector in every camera of the session (each must be linked
// to the others by poses both see): refused at the start with the reason, not after minutes of
// collecting nothing. A square is judged at the middle of the volume above the table: at 320x256
// on corners4 (squares of 4.8-6.6 px there) the extrinsics step found 2 of 10 poses in 5 minutes,
// at 480x384 (7.2-9.9 px) and larger it completes.
constexpr double kMinSquarePx = 7.0;

// The table step: the board lies flat at each placement, seen obliquely. Its smallest projected
// square (along either board axis, the foreshortening included) must reach kMinTableSquarePx,
// with all its corners in the image, in at least one session camera per placement. On corners4
// with 60 mm squares at the default placement: 480x384 gives 6.0 px at best (cam0) and the board
// is never found (`ttvision simulate --scenario calibration_table`, then `ttvision calibrate
// --mode table`); 640x512 gives 8.0 px and it is.
constexpr double kMinTableSquarePx = 7.5;

// The rig's cameras that the session calibrates.
std::vector<const RigCamera*> SessionCameras(const calib::SessionOptions& options, const Rig& rig) {
  std::vector<const RigCamera*> out;
  for (const RigCamera& c : rig.cameras) {
    if (options.cameras.empty() ||
        std::find(options.cameras.begin(), options.cameras.end(), c.model.name) != options.cameras.end()) {
      out.push_back(&c);
    }
  }
  return out;
}

Status CheckTableBoardSize(const calib::SessionOptions& options, const Rig& rig,
                           const std::vector<const RigCamera*>& cameras) {
  if (options.mode != calib::SessionMode::kTable && options.mode != calib::SessionMode::kFull) return Status::Ok();
  const calib::BoardSpec& board = options.board;
  for (size_t k = 0; k < options.placements.size(); ++k) {
    const Eigen::Isometry3d table_from_board = options.placements[k].TableFromBoard(board);
    double best = 0.0;
    std::string sizes;
    for (const RigCamera* camera : cameras) {
      const RigCamera& c = *camera;
      double smallest = std::numeric_limits<double>::infinity();
      for (int id = 0; id < board.CornerCount(); ++id) {
        const Eigen::Vector3d corner = board.CornerInBoard(id);
        const std::optional<Eigen::Vector2d> at = c.model.Project(table_from_board * corner);
        const bool inside = at && at->x() >= 0 && at->y() >= 0 && at->x() < c.model.image_width &&
                            at->y() < c.model.image_height;
        if (!inside) {
          smallest = 0.0;
          break;
        }
        for (const Eigen::Vector3d& step : {Eigen::Vector3d(board.square_m, 0, 0), Eigen::Vector3d(0, board.square_m, 0)}) {
          if (const std::optional<Eigen::Vector2d> next = c.model.Project(table_from_board * (corner + step))) {
            smallest = std::min(smallest, (*next - *at).norm());
          }
        }
      }
      best = std::max(best, smallest);
      sizes += StrCat(sizes.empty() ? "" : ", ", c.model.name, " ", Px(smallest));
    }
    // No session camera in the rig: the session's own checks name the unknown camera.
    if (!cameras.empty() && best < kMinTableSquarePx) {
      const CameraModel& first = rig.cameras.front().model;
      return Status::Invalid(StrCat(
          "the board laid on the table at placement ", k + 1, " is too small in these images for the table step: its ",
          board.square_m * 1000, " mm squares, seen obliquely, are ", sizes, " at their narrowest (",
          first.image_width, "x", first.image_height, " images; 0: not all in view) and one camera needs ",
          kMinTableSquarePx, " px or more: use a board with larger squares, larger images, or mode intrinsics or extrinsics"));
    }
  }
  return Status::Ok();
}

}  // namespace

Status CheckBoardSize(const calib::SessionOptions& options, const Rig& rig) {
  if (options.mode == calib::SessionMode::kIntrinsics) return Status::Ok();
  const Eigen::Vector3d middle(0.0, 0.0, 0.3);
  const std::vector<const RigCamera*> cameras = SessionCameras(options, rig);
  size_t enough = 0;
  std::string sizes;
  for (const RigCamera* camera : cameras) {
    const RigCamera& c = *camera;
    const double distance = (c.model.CenterInTable() - middle).norm();
    const double square_px = c.model.fx * options.board.square_m / std::max(0.1, distance);
    if (square_px >= kMinSquarePx) ++enough;
    sizes += StrCat(sizes.empty() ? "" : ", ", c.model.name, " ", Px(square_px));
  }
  if (enough == cameras.size()) return CheckTableBoardSize(options, rig, cameras);
  const CameraModel& first = rig.cameras.front().model;
  return Status::Invalid(StrCat(
      "the board is too small in these images for the ", calib::SessionModeName(options.mode),
      " session: its ", options.board.square_m * 1000, " mm squares are about ", sizes,
      " wide above the table (", first.image_width, "x", first.image_height, " images) and every camera needs ",
      kMinSquarePx, " px or more: use a board with larger squares, larger images, or mode intrinsics"));
}

}  // namespace ttv
