#include <cmath>
#include <random>

#include "calib/calibration.h"

namespace ttv::calib {

std::vector<CameraTruthError> CompareToTruth(const Rig& solved, const Rig& truth, int points, uint64_t seed) {
  std::vector<CameraTruthError> out;
  for (const RigCamera& t : truth.cameras) {
    const RigCamera* s = solved.Find(t.model.name);
    if (!s) continue;
    const CameraModel& a = s->model;
    const CameraModel& b = t.model;
    CameraTruthError e;
    e.name = b.name;
    e.focal_error = std::max(std::abs(a.fx / b.fx - 1.0), std::abs(a.fy / b.fy - 1.0));
    e.principal_point_px = std::max(std::abs(a.cx - b.cx), std::abs(a.cy - b.cy));
    e.rotation_deg = Eigen::AngleAxisd(a.rotation_cam_from_table * b.rotation_cam_from_table.transpose()).angle() *
                     180.0 / M_PI;
    e.centre_m = (a.CenterInTable() - b.CenterInTable()).norm();
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> x(-1.8, 1.8), y(-0.9, 0.9), z(0.0, 1.0);
    double sq = 0.0;
    for (int tries = 0; e.points < points && tries < 100 * points; ++tries) {
      const Eigen::Vector3d p(x(rng), y(rng), z(rng));
      const std::optional<Eigen::Vector2d> pb = b.Project(p);
      if (!pb || !b.InImage(*pb)) continue;
      const std::optional<Eigen::Vector2d> pa = a.Project(p);
      if (!pa) continue;
      sq += (*pa - *pb).squaredNorm();
      ++e.points;
    }
    e.reprojection_px = e.points > 0 ? std::sqrt(sq / e.points) : 0.0;
    out.push_back(e);
  }
  return out;
}

}  // namespace ttv::calib
