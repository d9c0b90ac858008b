// The calibration board scene: the board's poses in front of each camera, above the table seen
// by two cameras or more, and laid flat at each table placement (Scene::BuildBoard), and how a
// camera sees a board pose.
#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>
#include <random>

#include "sim/scene.h"

namespace ttv::sim {
namespace {

double Uniform(std::mt19937_64& rng, double lo, double hi) {
  return std::uniform_real_distribution<double>(lo, hi)(rng);
}


}  // namespace

namespace {

using Vec3 = Eigen::Vector3d;

// The corners of one face of the board, white border included (board z = `z`), table frame.
std::array<Vec3, 4> FaceCorners(const BoardPose& b, double z) {
  const double m = b.margin_m();
  return {b.InTable({-m, -m, z}), b.InTable({b.width_m() + m, -m, z}),
          b.InTable({b.width_m() + m, b.height_m() + m, z}), b.InTable({-m, b.height_m() + m, z})};
}

// Whether the 2D segment a-b meets the box [lo, hi] (Liang-Barsky).
bool SegmentMeetsBox(const Eigen::Vector2d& a,
                     const Eigen::Vector2d& b,
                     const Eigen::Vector2d& lo,
                     const Eigen::Vector2d& hi) {
  double t0 = 0.0, t1 = 1.0;
  const Eigen::Vector2d d = b - a;
  for (int k = 0; k < 2; ++k) {
    for (const auto& [p, q] : {std::pair{-d[k], a[k] - lo[k]}, std::pair{d[k], hi[k] - a[k]}}) {
      if (std::abs(p) < 1e-15) {
        if (q < 0.0) return false;
        continue;
      }
      const double r = q / p;
      if (p < 0.0)
        t0 = std::max(t0, r);
      else
        t1 = std::min(t1, r);
    }
  }
  return t0 <= t1;
}

// The segment where a convex face crosses the plane `axis` = 0 (the part strictly below
// removed), as the two coordinates other than `axis`; false when it does not cross.
bool FaceCrossing(const std::array<Vec3, 4>& face,
                  int axis,
                  int u,
                  int v,
                  Eigen::Vector2d* a,
                  Eigen::Vector2d* b) {
  std::vector<Eigen::Vector2d> points;
  for (size_t i = 0; i < face.size(); ++i) {
    const Vec3& p = face[i];
    const Vec3& q = face[(i + 1) % face.size()];
    if ((p[axis] < -1e-9) == (q[axis] < -1e-9)) continue;
    const Vec3 x = p + (p[axis] / (p[axis] - q[axis])) * (q - p);
    points.emplace_back(x[u], x[v]);
  }
  if (points.size() < 2) return false;
  *a = points[0];
  *b = points[1];
  return true;
}

// Whether the segment from a to b passes through the table top or the net.
bool TableOrNetBetween(const Vec3& a, const Vec3& b) {
  if ((a.z() > 0.0) != (b.z() > 0.0)) {
    const Vec3 p = a + (a.z() / (a.z() - b.z())) * (b - a);
    if (std::abs(p.x()) <= 0.5 * kTableLength && std::abs(p.y()) <= 0.5 * kTableWidth) return true;
  }
  if ((a.x() > 0.0) != (b.x() > 0.0)) {
    const Vec3 p = a + (a.x() / (a.x() - b.x())) * (b - a);
    if (std::abs(p.y()) <= 0.5 * kTableWidth + kNetOverhang && p.z() >= 0.0 &&
        p.z() <= kNetHeight) {
      return true;
    }
  }
  return false;
}

// A point inside the image, and not folded back into it by the distortion polynomial far
// outside the field of view.
bool InsideImage(const CameraModel& m, const Vec3& point, Eigen::Vector2d* pixel) {
  const Vec3 in_cam = m.CamFromTable(point);
  if (in_cam.z() < 0.05) return false;
  const double reach_x = 1.5 * std::max(m.cx, m.image_width - m.cx) / m.fx;
  const double reach_y = 1.5 * std::max(m.cy, m.image_height - m.cy) / m.fy;
  if (std::abs(in_cam.x() / in_cam.z()) > reach_x || std::abs(in_cam.y() / in_cam.z()) > reach_y) {
    return false;
  }
  const std::optional<Eigen::Vector2d> p = m.Project(point);
  if (!p) return false;
  *pixel = *p;
  return p->x() >= 0.0 && p->y() >= 0.0 && p->x() <= m.image_width - 1.0 &&
         p->y() <= m.image_height - 1.0;
}

Eigen::Quaterniond AxisAngle(double angle, const Vec3& axis) {
  return Eigen::Quaterniond(Eigen::AngleAxisd(angle, axis.normalized()));
}

// A board moving from a to b (s from 0 to 1), held at its centre: the centre on the straight
// line, the orientation by slerp.
// The image box of a board's outline (border included, 8 points an edge in the real image) and
// its pattern's width, in the real image or the ideal (distortion-free) one; false when a point
// is behind the camera or far outside the view (where the distortion polynomial folds back).
struct ImageBox {
  double lo_u = 1e9, hi_u = -1e9, lo_v = 1e9, hi_v = -1e9;
  // The extreme points.
  Eigen::Vector2d at_lo_u = Eigen::Vector2d::Zero(), at_hi_u = Eigen::Vector2d::Zero();
  Eigen::Vector2d at_lo_v = Eigen::Vector2d::Zero(), at_hi_v = Eigen::Vector2d::Zero();
  double width_px = 0.0;  // the pattern's
};
bool BoardImageBox(const CameraModel& m, const BoardPose& pose, bool ideal, ImageBox* box) {
  auto pixel = [&](const Vec3& p, Eigen::Vector2d* out) {
    const Vec3 c = m.CamFromTable(p);
    if (c.z() < 0.05 || std::abs(c.x() / c.z()) > 2.0 * m.image_width / m.fx ||
        std::abs(c.y() / c.z()) > 2.0 * m.image_height / m.fy) {
      return false;
    }
    if (ideal) {
      *out = Eigen::Vector2d(m.fx * c.x() / c.z() + m.cx, m.fy * c.y() / c.z() + m.cy);
      return true;
    }
    const std::optional<Eigen::Vector2d> q = m.Project(p);
    if (q) *out = *q;
    return q.has_value();
  };
  *box = ImageBox();
  const std::array<Vec3, 4> outline = FaceCorners(pose, 0.0);
  for (size_t i = 0; i < 4; ++i) {
    for (int k = 0; k < (ideal ? 1 : 8); ++k) {
      Eigen::Vector2d q;
      if (!pixel(outline[i] + (k / 8.0) * (outline[(i + 1) % 4] - outline[i]), &q)) return false;
      if (q.x() < box->lo_u) box->lo_u = q.x(), box->at_lo_u = q;
      if (q.x() > box->hi_u) box->hi_u = q.x(), box->at_hi_u = q;
      if (q.y() < box->lo_v) box->lo_v = q.y(), box->at_lo_v = q;
      if (q.y() > box->hi_v) box->hi_v = q.y(), box->at_hi_v = q;
    }
  }
  double lo = 1e9, hi = -1e9;
  for (const Vec3& corner : {Vec3(0, 0, 0), Vec3(pose.width_m(), 0, 0), Vec3(0, pose.height_m(), 0),
                             Vec3(pose.width_m(), pose.height_m(), 0)}) {
    Eigen::Vector2d q;
    if (!pixel(pose.InTable(corner), &q)) return false;
    lo = std::min(lo, q.x());
    hi = std::max(hi, q.x());
  }
  box->width_px = hi - lo;
  return true;
}

// Moves the board (its orientation kept) so that its pattern's centre is on the ray of pixel
// `centre_px` (of the ideal image when `ideal`), `depth` along the optical axis.
bool CentreOnRay(const CameraModel& m,
                 const Eigen::Vector2d& centre_px,
                 double depth,
                 bool ideal,
                 BoardPose* pose) {
  Eigen::Vector2d n((centre_px.x() - m.cx) / m.fx, (centre_px.y() - m.cy) / m.fy);
  if (!ideal) {
    const std::optional<Eigen::Vector2d> undistorted = m.Undistort(centre_px);
    if (!undistorted) return false;
    n = *undistorted;
  }
  const Vec3 centre =
      m.CenterInTable() + m.rotation_cam_from_table.transpose() * (depth * Vec3(n.x(), n.y(), 1.0));
  pose->position =
      centre - pose->table_from_board * Vec3(pose->width_m() / 2, pose->height_m() / 2, 0.0);
  return true;
}

}  // namespace

BoardPose BlendBoards(const BoardPose& a, const BoardPose& b, double s) {
  BoardPose out = a;
  const Vec3 centre = a.CentreInTable() + s * (b.CentreInTable() - a.CentreInTable());
  out.table_from_board = a.table_from_board.slerp(s, b.table_from_board);
  out.position = centre - out.table_from_board * Vec3(a.width_m() / 2, a.height_m() / 2, 0.0);
  return out;
}

bool BoardClearOfTable(const BoardPose& board, double margin_m) {
  const Eigen::Vector2d table_hi(0.5 * kTableLength + margin_m, 0.5 * kTableWidth + margin_m);
  const Eigen::Vector2d net_lo(-0.5 * kTableWidth - kNetOverhang - margin_m, 0.0);
  const Eigen::Vector2d net_hi(0.5 * kTableWidth + kNetOverhang + margin_m, kNetHeight + margin_m);
  for (const double z : {0.0, board.thickness_m}) {
    std::array<Vec3, 4> face = FaceCorners(board, z);
    for (Vec3& p : face) p.z() -= margin_m;  // the table top raised by the margin
    for (const Vec3& p : face) {
      if (p.z() < -1e-9 && std::abs(p.x()) <= table_hi.x() && std::abs(p.y()) <= table_hi.y()) {
        return false;  // under the table top
      }
    }
    Eigen::Vector2d a, b;
    if (FaceCrossing(face, 2, 0, 1, &a, &b) && SegmentMeetsBox(a, b, -table_hi, table_hi))
      return false;
    for (Vec3& p : face) p.z() += margin_m;
    for (const double x : {-margin_m, 0.0, margin_m}) {  // the net, thickened by the margin
      std::array<Vec3, 4> shifted = face;
      for (Vec3& p : shifted) p.x() -= x;
      if (FaceCrossing(shifted, 0, 1, 2, &a, &b) && SegmentMeetsBox(a, b, net_lo, net_hi))
        return false;
      if (margin_m == 0.0) break;
    }
  }
  return true;
}

BoardView ViewBoard(const CameraModel& camera, const BoardPose& board) {
  BoardView view;
  const Vec3 eye = camera.CenterInTable();
  const Vec3 to_camera = (eye - board.CentreInTable()).normalized();
  const Vec3 n = board.NormalInTable();
  view.printed_side = to_camera.dot(n) < 0.0;
  view.view_angle_rad = std::acos(std::clamp(-to_camera.dot(n), -1.0, 1.0));
  const double face_z = view.printed_side ? 0.0 : board.thickness_m;
  // The outline, border included, sampled along its edges (distortion bends them).
  const std::array<Vec3, 4> face = FaceCorners(board, face_z);
  view.inside_image = true;
  Eigen::Vector2d pixel;
  for (size_t i = 0; i < face.size() && view.inside_image; ++i) {
    for (int k = 0; k < 8; ++k) {
      const Vec3 p = face[i] + (k / 8.0) * (face[(i + 1) % 4] - face[i]);
      if (!InsideImage(camera, p, &pixel)) {
        view.inside_image = false;
        break;
      }
    }
  }
  // The pattern's extent in the image (its outer corners).
  std::array<Eigen::Vector2d, 4> corners;
  bool projected = true;
  const Vec3 pattern[4] = {{0, 0, 0},
                           {board.width_m(), 0, 0},
                           {board.width_m(), board.height_m(), 0},
                           {0, board.height_m(), 0}};
  for (int i = 0; i < 4; ++i) {
    const Vec3 p = board.InTable(pattern[i] + Vec3(0, 0, face_z));
    const std::optional<Eigen::Vector2d> px = camera.Project(p);
    if (!px || camera.CamFromTable(p).z() < 0.05) {
      projected = false;
      break;
    }
    corners[static_cast<size_t>(i)] = *px;
  }
  if (projected) {
    double lo = corners[0].x(), hi = lo, area = 0.0;
    for (size_t i = 0; i < 4; ++i) {
      lo = std::min(lo, corners[i].x());
      hi = std::max(hi, corners[i].x());
      const Eigen::Vector2d& a = corners[i];
      const Eigen::Vector2d& b = corners[(i + 1) % 4];
      area += a.x() * b.y() - a.y() * b.x();
    }
    view.width_fraction = (hi - lo) / camera.image_width;
    view.area_fraction = 0.5 * std::abs(area) / (double(camera.image_width) * camera.image_height);
  }
  // Occlusion: rays to a grid over the face.
  view.unoccluded = true;
  const double m = board.margin_m();
  for (int i = 0; i <= 6 && view.unoccluded; ++i) {
    for (int j = 0; j <= 4; ++j) {
      const Vec3 p = board.InTable({-m + i / 6.0 * (board.width_m() + 2 * m),
                                    -m + j / 4.0 * (board.height_m() + 2 * m), face_z});
      if (TableOrNetBetween(eye, p)) {
        view.unoccluded = false;
        break;
      }
    }
  }
  return view;
}

Result<std::vector<BoardPose>> Scene::IntrinsicsPoses(const BoardPose& base, size_t camera) const {
  const CameraModel& m = options_.cameras[camera];
  std::mt19937_64 rng(options_.seed * 1000003ULL + 101 * (camera + 1));
  const double w = m.image_width, h = m.image_height;
  // Centres over a 3x3 grid of the image: every cell once, then more at random.
  std::vector<int> cells(9);
  for (int i = 0; i < 9; ++i) cells[static_cast<size_t>(i)] = i;
  std::shuffle(cells.begin(), cells.end(), rng);
  while (static_cast<int>(cells.size()) < options_.intrinsics_views) {
    cells.push_back(std::uniform_int_distribution<int>(0, 8)(rng));
  }
  cells.resize(static_cast<size_t>(options_.intrinsics_views));
  const Eigen::Matrix3d table_from_cam = m.rotation_cam_from_table.transpose();
  const double deg = M_PI / 180.0;
  std::vector<BoardPose> poses;
  for (const int cell : cells) {
    const int gx = cell % 3 - 1, gy = cell / 3 - 1;
    bool placed = false;
    for (int attempt = 0; attempt < 400 && !placed; ++attempt) {
      const double fraction = Uniform(rng, 0.38, 0.67);
      const Eigen::Matrix3d cam_from_board =
          (Eigen::AngleAxisd(Uniform(rng, -45, 45) * deg, Vec3::UnitX()) *
           Eigen::AngleAxisd(Uniform(rng, -45, 45) * deg, Vec3::UnitY()) *
           Eigen::AngleAxisd(Uniform(rng, -30, 30) * deg, Vec3::UnitZ()))
              .toRotationMatrix();
      // Towards a border, the board's edge `gap` pixels from it; in the middle, near the centre
      // and off the borders.
      const double gap_u = Uniform(rng, 2.0, 0.03 * w), gap_v = Uniform(rng, 2.0, 0.03 * h);
      const double aim_u = 0.5 * w + Uniform(rng, -0.06, 0.06) * w;
      const double aim_v = 0.5 * h + Uniform(rng, -0.06, 0.06) * h;
      BoardPose pose = base;
      pose.table_from_board = Eigen::Quaterniond(table_from_cam * cam_from_board).normalized();
      auto place = [&](const Eigen::Vector2d& centre_px, double depth, bool ideal, ImageBox* box) {
        return CentreOnRay(m, centre_px, depth, ideal, &pose) && BoardImageBox(m, pose, ideal, box);
      };
      // Where the target edges are: `gap` pixels inside the image's border (in the ideal image,
      // the border point's undistorted position), or the box centred on `aim`.
      auto ideal_of = [&](double u, double v) {
        const std::optional<Eigen::Vector2d> n =
            m.Undistort(Eigen::Vector2d(std::clamp(u, 0.0, w - 1.0), std::clamp(v, 0.0, h - 1.0)));
        return n ? Eigen::Vector2d(m.fx * n->x() + m.cx, m.fy * n->y() + m.cy)
                 : Eigen::Vector2d(u, v);
      };
      auto step = [&](const ImageBox& box, bool ideal) {
        Eigen::Vector2d shift;
        const auto target = [&](double u, double v) {
          return ideal ? ideal_of(u, v) : Eigen::Vector2d(u, v);
        };
        shift.x() = gx < 0   ? target(gap_u, box.at_lo_u.y()).x() - box.lo_u
                    : gx > 0 ? target(w - 1.0 - gap_u, box.at_hi_u.y()).x() - box.hi_u
                             : target(aim_u, aim_v).x() - 0.5 * (box.lo_u + box.hi_u);
        shift.y() = gy < 0   ? target(box.at_lo_v.x(), gap_v).y() - box.lo_v
                    : gy > 0 ? target(box.at_hi_v.x(), h - 1.0 - gap_v).y() - box.hi_v
                             : target(aim_u, aim_v).y() - 0.5 * (box.lo_v + box.hi_v);
        return shift;
      };
      Eigen::Vector2d centre_px(m.cx + gx * w / 3.0, m.cy + gy * h / 3.0);
      double depth = m.fx * base.width_m() / (fraction * w);
      bool ok = true;
      ImageBox box;
      // First in the ideal image (the distortion polynomial is wild far outside the view), then
      // in the real one from there; damped, as the box of a tilted board grows fast sideways.
      for (int iteration = 0; iteration < 40 && ok; ++iteration) {
        ok = place(centre_px, depth, true, &box);
        if (!ok) break;
        depth *= std::sqrt(std::clamp(box.width_px / (fraction * w), 0.7, 1.4));
        centre_px += 0.5 * step(box, true);
      }
      if (ok) ok = place(centre_px, depth, true, &box);
      if (ok) {
        const std::optional<Eigen::Vector2d> distorted = m.Project(pose.CentreInTable());
        ok = distorted.has_value();
        if (ok) centre_px = *distorted;
      }
      for (int iteration = 0; iteration < 12 && ok; ++iteration) {
        ok = place(centre_px, depth, false, &box);
        if (!ok) break;
        depth *= std::sqrt(std::clamp(box.width_px / (fraction * w), 0.8, 1.25));
        centre_px += 0.5 * step(box, false).cwiseMax(-0.1 * w).cwiseMin(0.1 * w);
      }
      if (ok) ok = place(centre_px, depth, false, &box);
      // Converged: the edges at their borders.
      if (ok) {
        const Eigen::Vector2d error = step(box, false);
        ok = (gx == 0 ? box.lo_u > 0.05 * w && box.hi_u < 0.95 * w : std::abs(error.x()) < 6.0) &&
             (gy == 0 ? box.lo_v > 0.05 * h && box.hi_v < 0.95 * h : std::abs(error.y()) < 6.0);
      }
      if (!ok) continue;
      const BoardView view = ViewBoard(m, pose);
      const double z = pose.CentreInTable().z();
      placed = view.whole() && view.view_angle_rad <= 60.0 * deg && view.width_fraction >= 0.35 &&
               view.width_fraction <= 0.70 && BoardClearOfTable(pose) && z > -0.6 && z < 2.3;
      if (placed) poses.push_back(pose);
    }
    if (!placed) {
      return Status::Invalid(StrCat("calibration_board: cannot place an intrinsics pose for ",
                                    m.name, " in image cell ", cell, " (3x3, row-major)"));
    }
  }
  return poses;
}

Result<std::vector<BoardPose>> Scene::ExtrinsicsPoses(const BoardPose& base,
                                                      const std::vector<size_t>& cameras) const {
  if (cameras.size() < 2) {
    return Status::BadField("board_cameras", "the extrinsics step needs two cameras or more");
  }
  std::mt19937_64 rng(options_.seed * 1000003ULL + 7);
  const auto sees = [&](size_t c, const BoardPose& pose) {
    const BoardView view = ViewBoard(options_.cameras[c], pose);
    return view.whole() && view.view_angle_rad <= kExtrinsicsMaxViewAngleRad &&
           view.area_fraction >= kExtrinsicsMinAreaFraction;
  };
  // Round robin over the pairs of cameras: each pose faces a pair (and is kept when both see
  // it whole); a pair that no pose in the volume serves (cameras facing each other) is dropped.
  std::vector<std::pair<size_t, size_t>> pairs;
  for (size_t i = 0; i < cameras.size(); ++i) {
    for (size_t j = i + 1; j < cameras.size(); ++j) pairs.emplace_back(cameras[i], cameras[j]);
  }
  std::vector<char> feasible(pairs.size(), 1);
  std::vector<BoardPose> poses;
  for (size_t k = 0; static_cast<int>(poses.size()) < options_.extrinsics_views; ++k) {
    if (std::find(feasible.begin(), feasible.end(), 1) == feasible.end()) {
      return Status::Invalid(
          "calibration_board: no board pose in the volume is seen by two cameras");
    }
    const size_t p = k % pairs.size();
    if (!feasible[p]) continue;
    const Vec3 eye_a = options_.cameras[pairs[p].first].CenterInTable();
    const Vec3 eye_b = options_.cameras[pairs[p].second].CenterInTable();
    bool found = false;
    for (int attempt = 0; attempt < 400 && !found; ++attempt) {
      const Vec3 centre(Uniform(rng, -1.6, 1.6), Uniform(rng, -0.7, 0.7), Uniform(rng, 0.1, 0.9));
      const Vec3 facing =
          ((eye_a - centre).normalized() + (eye_b - centre).normalized()).normalized();
      // Board z away from the cameras, tilted up to 20 degrees, turned at random in its plane.
      Vec3 side = facing.cross(Vec3::UnitZ());
      if (side.norm() < 1e-6) side = Vec3::UnitX();
      const Vec3 tilt_axis = AxisAngle(Uniform(rng, -M_PI, M_PI), facing) * side.normalized();
      const Vec3 z = AxisAngle(Uniform(rng, 0.0, 20.0) * M_PI / 180.0, tilt_axis) * -facing;
      Vec3 x = Vec3::UnitZ().cross(z);
      if (x.norm() < 1e-6) x = Vec3::UnitX();
      x = AxisAngle(Uniform(rng, -M_PI, M_PI), z) * x.normalized();
      Eigen::Matrix3d r;
      r << x, z.cross(x), z;
      BoardPose pose = base;
      pose.table_from_board = Eigen::Quaterniond(r).normalized();
      pose.position =
          centre - pose.table_from_board * Vec3(base.width_m() / 2, base.height_m() / 2, 0.0);
      found = BoardClearOfTable(pose) && sees(pairs[p].first, pose) && sees(pairs[p].second, pose);
      if (found) poses.push_back(pose);
    }
    if (!found) feasible[p] = 0;
  }
  for (const size_t c : cameras) {
    int count = 0;
    for (const BoardPose& pose : poses) count += sees(c, pose);
    if (count < 2) {
      return Status::Invalid(StrCat("calibration_board: ", options_.cameras[c].name,
                                    " sees fewer than two extrinsics poses"));
    }
  }
  return poses;
}

void Scene::AddBoardKey(const BoardPose& pose, double hold_s, bool lower_onto_table) {
  auto append = [&](const BoardPose& p, double hold, bool on_table) {
    BoardKey key;
    key.pose = p;
    key.hold_s = hold;
    key.on_table = on_table;
    if (!board_keys_.empty()) {
      key.time_s = board_keys_.back().time_s + board_keys_.back().hold_s + options_.board_hold_s;
    }
    board_keys_.push_back(key);
  };
  if (board_keys_.empty()) {
    append(pose, hold_s, lower_onto_table);
    return;
  }
  // Where a move would cut the table or the net, the board goes up first, over at a height
  // where nothing of it can reach them, and down again (vertical moves keep a board clear).
  const double safe_z =
      kNetHeight + 0.05 +
      0.5 * std::hypot(pose.width_m() + 2 * pose.margin_m(), pose.height_m() + 2 * pose.margin_m());
  auto raised = [&](BoardPose p) {
    p.position.z() += std::max(0.0, safe_z - p.CentreInTable().z());
    return p;
  };
  auto cuts_table = [&](const BoardPose& a, const BoardPose& b) {
    for (int i = 1; i < 128; ++i) {  // samples closer than the margin
      if (!BoardClearOfTable(BlendBoards(a, b, i / 128.0), 0.03)) return true;
    }
    return false;
  };
  const BoardKey last = board_keys_.back();
  const bool descend = lower_onto_table && !last.on_table;  // laid down flat, from above
  const BoardPose approach = descend ? raised(pose) : pose;
  if (cuts_table(last.pose, approach)) {
    const BoardPose up = raised(last.pose);
    if (up.position != last.pose.position) append(up, 0.0, false);
    const BoardPose over = raised(pose);
    if (!descend && over.position != pose.position) append(over, 0.0, false);
  }
  if (descend) append(approach, 0.0, false);
  append(pose, hold_s, lower_onto_table);
}

Status Scene::BuildBoard() {
  BoardPose base = MakeBoard(options_.board, options_.board_thickness_m);
  if (options_.board_square_m > 0.0) {
    base.cols = options_.board_columns;
    base.rows = options_.board_rows;
    base.square_m = options_.board_square_m;
  }
  const CalibrationMode mode = options_.calibration_mode;
  const bool intrinsics = mode == CalibrationMode::kIntrinsics || mode == CalibrationMode::kFull;
  const bool extrinsics = mode == CalibrationMode::kExtrinsics || mode == CalibrationMode::kFull;
  const bool table = mode == CalibrationMode::kTable || mode == CalibrationMode::kFull;
  std::vector<size_t> cameras;
  for (const std::string& name : options_.board_cameras) {
    size_t c = 0;
    while (c < options_.cameras.size() && options_.cameras[c].name != name) ++c;
    if (c == options_.cameras.size()) {
      std::string known;
      for (const CameraModel& m : options_.cameras) known += (known.empty() ? "" : " | ") + m.name;
      return Status::BadField("board_cameras",
                              StrCat("no camera \"", name, "\" in the rig (", known, ")"));
    }
    cameras.push_back(c);
  }
  if (options_.board_cameras.empty()) {
    for (size_t c = 0; c < options_.cameras.size(); ++c) cameras.push_back(c);
  }
  if ((intrinsics || extrinsics) && cameras.empty()) {
    return Status::BadField("cameras",
                            "the intrinsics and extrinsics steps need the rig's cameras");
  }
  const double hold = options_.board_hold_s;
  auto add = [&](const BoardPose& pose, double hold_s, CalibrationStep step, int camera,
                 int placement) {
    AddBoardKey(pose, hold_s, step == CalibrationStep::kTable);
    plan_.push_back(
        {board_keys_.back().time_s, board_keys_.back().time_s + hold_s, step, camera, placement});
  };
  if (intrinsics) {
    for (const size_t c : cameras) {
      Result<std::vector<BoardPose>> poses = IntrinsicsPoses(base, c);
      if (!poses.ok()) return poses.status();
      for (const BoardPose& pose : *poses) {
        add(pose, hold, CalibrationStep::kIntrinsics, static_cast<int>(c), -1);
      }
    }
  }
  if (extrinsics) {
    Result<std::vector<BoardPose>> poses = ExtrinsicsPoses(base, cameras);
    if (!poses.ok()) return poses.status();
    for (const BoardPose& pose : *poses) add(pose, hold, CalibrationStep::kExtrinsics, -1, -1);
  }
  if (table) {
    for (size_t i = 0; i < options_.table_placements.size(); ++i) {
      add(PlaceBoardOnTable(base, options_.table_placements[i]), 2 * hold, CalibrationStep::kTable,
          -1, static_cast<int>(i));
    }
  }
  // The plan lasts until its last pose has been held and a move's time has passed.
  if (options_.duration_s == 0.0) options_.duration_s = plan_.back().end_s + hold;
  std::vector<CalibrationPlanRow> cut;
  for (CalibrationPlanRow row : plan_) {
    if (row.start_s >= options_.duration_s) break;
    row.end_s = std::min(row.end_s, options_.duration_s);
    cut.push_back(row);
  }
  plan_ = std::move(cut);
  return Status::Ok();
}

}  // namespace ttv::sim
