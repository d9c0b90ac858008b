#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "calib/calibration.h"
#include "core/test_rigs.h"

namespace ttv::calib {
namespace {

double AngleDeg(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  return Eigen::AngleAxisd(a * b.transpose()).angle() * 180.0 / M_PI;
}

// Three cameras around the table, looking at its centre (as in corners4).
Rig TruthRig(uint64_t seed) {
  std::mt19937_64 rng(seed);
  Rig rig;
  const Eigen::Vector3d centres[3] = {{-2.3, 1.6, 1.5}, {-2.3, -1.6, 1.5}, {2.4, 1.5, 1.5}};
  for (int i = 0; i < 3; ++i) {
    RigCamera c;
    c.model = testing::RandomCamera(rng, "cam" + std::to_string(i));
    c.model.rotation_cam_from_table = testing::LookAtRotation(centres[i], {0, 0, 0.2});
    c.model.translation_cam_from_table = -c.model.rotation_cam_from_table * centres[i];
    rig.cameras.push_back(c);
  }
  return rig;
}

// Views of `table_from_board` in every camera that sees the whole board from its print side.
void AddViews(const BoardSpec& board, const Rig& rig, const Eigen::Isometry3d& table_from_board,
              int pose_id, double noise_px, std::mt19937_64& rng, std::vector<View>* views) {
  std::normal_distribution<double> noise(0.0, noise_px);
  for (size_t c = 0; c < rig.cameras.size(); ++c) {
    const CameraModel& m = rig.cameras[c].model;
    const Eigen::Vector3d normal_in_cam = m.rotation_cam_from_table * table_from_board.linear().col(2);
    if (normal_in_cam.z() < 0.3) continue;  // seen from behind or too obliquely
    View v;
    v.camera = static_cast<int>(c);
    v.pose_id = pose_id;
    bool inside = true;
    for (int id = 0; id < board.CornerCount() && inside; ++id) {
      const std::optional<Eigen::Vector2d> px = m.Project(table_from_board * board.CornerInBoard(id));
      inside = px && m.InImage(*px);
      if (inside) {
        v.detection.ids.push_back(id);
        v.detection.pixels.push_back(*px + Eigen::Vector2d(noise(rng), noise(rng)));
      }
    }
    if (inside) views->push_back(v);
  }
}

struct Scene {
  Rig truth;
  std::vector<View> views;
};

Scene MakeScene(const BoardSpec& board, bool with_placements, uint64_t seed, double noise_px = 0.1) {
  Scene s;
  s.truth = TruthRig(seed);
  std::mt19937_64 rng(seed + 7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int p = 0; p < 40; ++p) {
    // Print facing up (board z down), tilted up to ~35 degrees, anywhere over the table.
    const Eigen::Matrix3d r = (Eigen::AngleAxisd(0.6 * u(rng), Eigen::Vector3d::UnitX()) *
                               Eigen::AngleAxisd(0.6 * u(rng), Eigen::Vector3d::UnitY()) *
                               Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()) *
                               Eigen::AngleAxisd(M_PI * u(rng), Eigen::Vector3d::UnitZ()))
                                  .toRotationMatrix();
    Eigen::Isometry3d table_from_board = Eigen::Isometry3d::Identity();
    table_from_board.linear() = r;
    const Eigen::Vector3d centre(1.0 * u(rng), 0.5 * u(rng), 0.4 + 0.3 * u(rng));
    table_from_board.translation() =
        centre - r * Eigen::Vector3d(board.columns * board.square_m / 2, board.rows * board.square_m / 2, 0);
    AddViews(board, s.truth, table_from_board, p, noise_px, rng, &s.views);
  }
  // Close views in front of each camera (as the intrinsics step takes them): the board fills
  // much of the image, tilted, so that focal length and principal point are well determined.
  int pose = 100;
  for (size_t c = 0; c < s.truth.cameras.size(); ++c) {
    const CameraModel& m = s.truth.cameras[c].model;
    for (int k = 0; k < 10; ++k) {
      const Eigen::Matrix3d cam_from_board_r = (Eigen::AngleAxisd(0.5 * u(rng), Eigen::Vector3d::UnitX()) *
                                                Eigen::AngleAxisd(0.5 * u(rng), Eigen::Vector3d::UnitY()) *
                                                Eigen::AngleAxisd(0.3 * u(rng), Eigen::Vector3d::UnitZ()))
                                                   .toRotationMatrix();
      const Eigen::Vector3d centre_in_cam(0.25 * u(rng), 0.2 * u(rng), 1.1 + 0.2 * u(rng));
      const Eigen::Vector3d half(board.columns * board.square_m / 2, board.rows * board.square_m / 2, 0);
      Eigen::Isometry3d cam_from_board = Eigen::Isometry3d::Identity();
      cam_from_board.linear() = cam_from_board_r;
      cam_from_board.translation() = centre_in_cam - cam_from_board_r * half;
      Eigen::Isometry3d cam_from_table = Eigen::Isometry3d::Identity();
      cam_from_table.linear() = m.rotation_cam_from_table;
      cam_from_table.translation() = m.translation_cam_from_table;
      AddViews(board, s.truth, cam_from_table.inverse() * cam_from_board, pose++, noise_px, rng, &s.views);
    }
  }
  if (with_placements) {
    const std::vector<TablePlacement> placements = DefaultTablePlacements();
    for (size_t k = 0; k < placements.size(); ++k) {
      const Eigen::Isometry3d table_from_board = placements[k].TableFromBoard(board);
      const size_t first = s.views.size();
      AddViews(board, s.truth, table_from_board, 1000 + static_cast<int>(k), noise_px, rng, &s.views);
      for (size_t v = first; v < s.views.size(); ++v) {
        s.views[v].table_from_board = table_from_board;
        s.views[v].placement = static_cast<int>(k);
      }
    }
  }
  return s;
}

// The truth with its intrinsics disturbed (as a first calibrateCamera might leave them) and
// its poses unknown (identity).
Rig Disturbed(const Rig& truth, bool keep_first_pose) {
  Rig rig = truth;
  for (size_t c = 0; c < rig.cameras.size(); ++c) {
    CameraModel& m = rig.cameras[c].model;
    m.fx *= 1.02;
    m.fy *= 0.985;
    m.cx += 6.0;
    m.cy -= 4.0;
    m.distortion = {m.distortion[0] * 0.7, 0.0, 0.0, 0.0, 0.0};
    if (c > 0 || !keep_first_pose) {
      m.rotation_cam_from_table.setIdentity();
      m.translation_cam_from_table.setZero();
    }
  }
  return rig;
}

void ExpectNearTruth(const Rig& truth, const Rig& solved, double focal_rel, double pp_px, double angle_deg,
                     double centre_m) {
  for (size_t c = 0; c < truth.cameras.size(); ++c) {
    const CameraModel& t = truth.cameras[c].model;
    const CameraModel& s = solved.cameras[c].model;
    SCOPED_TRACE(t.name);
    EXPECT_NEAR(s.fx / t.fx, 1.0, focal_rel);
    EXPECT_NEAR(s.fy / t.fy, 1.0, focal_rel);
    EXPECT_NEAR(s.cx, t.cx, pp_px);
    EXPECT_NEAR(s.cy, t.cy, pp_px);
    EXPECT_LT(AngleDeg(s.rotation_cam_from_table, t.rotation_cam_from_table), angle_deg);
    EXPECT_LT((s.CenterInTable() - t.CenterInTable()).norm(), centre_m);
  }
}

TEST(Bundle, RecoversEveryCameraAndTheTableFromPlacements) {
  const BoardSpec board = SimCheckerboard();
  const Scene scene = MakeScene(board, true, 3);
  ASSERT_GT(scene.views.size(), 60u);
  Result<BundleResult> result = SolveBundle(board, BundleOptions(), Disturbed(scene.truth, false), scene.views);
  ASSERT_TRUE(result.ok()) << result.status().ToString();
  EXPECT_TRUE(result->table_registered);
  EXPECT_TRUE(result->message.empty()) << result->message;
  EXPECT_EQ(result->termination, "CONVERGENCE") << result->solver_message;
  EXPECT_TRUE(result->covariance_available);
  EXPECT_GT(result->solve_s, 0.0);
  EXPECT_NEAR(result->rms_px, 0.1 * std::sqrt(2.0), 0.01);  // the noise (0.1 px per axis): nothing left
  ExpectNearTruth(scene.truth, result->rig, 0.001, 2.0, 0.1, 0.005);
  ASSERT_EQ(result->cameras.size(), 3u);
  for (const CameraError& c : result->cameras) {
    EXPECT_GT(c.views, 5) << c.name;
    EXPECT_EQ(c.outliers, 0) << c.name;
  }
  // Every pair that shares board poses is reported, with an epipolar error at the noise level.
  ASSERT_FALSE(result->pairs.empty());
  for (const PairError& p : result->pairs) {
    EXPECT_GT(p.views, 0);
    EXPECT_LT(p.epipolar_px, 0.3);
    EXPECT_NEAR(p.rms_px, 0.1 * std::sqrt(2.0), 0.015);
  }
}

// The tolerances come from the solve's own standard deviations: over several noisy scenes, the
// errors against the truth are within 5 sigma everywhere and within 2 sigma for most (about 95 %
// for a Gaussian), so the reported uncertainty does not flatter; and many are beyond half a sigma
// (62 % for a Gaussian), so it is not inflated either.
TEST(Bundle, StandardDeviationsAccountForTheErrors) {
  const BoardSpec board = SimCheckerboard();
  int within_2 = 0, beyond_half = 0, total = 0;
  for (uint64_t seed : {11, 12, 13, 14}) {
    const Scene scene = MakeScene(board, true, seed, 0.3);
    Result<BundleResult> result = SolveBundle(board, BundleOptions(), Disturbed(scene.truth, false), scene.views);
    ASSERT_TRUE(result.ok()) << result.status().ToString();
    ASSERT_TRUE(result->covariance_available);
    for (size_t c = 0; c < scene.truth.cameras.size(); ++c) {
      const CameraModel& t = scene.truth.cameras[c].model;
      const CameraModel& s = result->rig.cameras[c].model;
      const CameraUncertainty& u = result->cameras[c].uncertainty;
      SCOPED_TRACE(StrCat("seed ", seed, " ", t.name));
      ASSERT_TRUE(u.available);
      const double errors[5] = {s.fx - t.fx, s.fy - t.fy, s.cx - t.cx, s.cy - t.cy,
                                AngleDeg(s.rotation_cam_from_table, t.rotation_cam_from_table)};
      const double sigmas[5] = {u.intrinsics_std[0], u.intrinsics_std[1], u.intrinsics_std[2], u.intrinsics_std[3],
                                u.rotation_std_deg};
      for (int i = 0; i < 5; ++i) {
        EXPECT_GT(sigmas[i], 0.0) << i;
        EXPECT_LT(sigmas[i], i < 4 ? 5.0 : 0.5) << i;  // px, deg: a well-posed solve
        EXPECT_LE(std::abs(errors[i]), 5.0 * sigmas[i]) << i;
        within_2 += std::abs(errors[i]) <= 2.0 * sigmas[i];
        beyond_half += std::abs(errors[i]) > 0.5 * sigmas[i];
        ++total;
      }
    }
  }
  EXPECT_GE(within_2, total * 8 / 10) << within_2 << " of " << total << " within 2 sigma";
  EXPECT_GE(beyond_half, total * 3 / 10) << beyond_half << " of " << total << " beyond half a sigma";
}

TEST(Bundle, ExactCornersGiveTheExactRig) {
  const BoardSpec board = SimCheckerboard();
  const Scene scene = MakeScene(board, true, 9, 0.0);
  Result<BundleResult> result = SolveBundle(board, BundleOptions(), Disturbed(scene.truth, false), scene.views);
  ASSERT_TRUE(result.ok()) << result.status().ToString();
  EXPECT_LT(result->rms_px, 1e-6);
  ExpectNearTruth(scene.truth, result->rig, 1e-8, 1e-5, 1e-6, 1e-7);
  for (size_t c = 0; c < scene.truth.cameras.size(); ++c) {
    for (int i = 0; i < 5; ++i) {
      EXPECT_NEAR(result->rig.cameras[c].model.distortion[i], scene.truth.cameras[c].model.distortion[i], 1e-7);
    }
  }
}

TEST(Bundle, WithoutPlacementsKeepsTheFirstCamerasTablePose) {
  const BoardSpec board = SimCheckerboard();
  const Scene scene = MakeScene(board, false, 4);
  Result<BundleResult> result = SolveBundle(board, BundleOptions(), Disturbed(scene.truth, true), scene.views);
  ASSERT_TRUE(result.ok()) << result.status().ToString();
  EXPECT_FALSE(result->table_registered);
  ExpectNearTruth(scene.truth, result->rig, 0.001, 2.0, 0.1, 0.005);
}

TEST(Bundle, GrossErrorsAreDroppedAsOutliers) {
  const BoardSpec board = SimCheckerboard();
  Scene scene = MakeScene(board, true, 5);
  // Ten corners 8 px off.
  for (int i = 0; i < 10; ++i) scene.views[static_cast<size_t>(3 * i)].detection.pixels[7].x() += 8.0;
  Result<BundleResult> result = SolveBundle(board, BundleOptions(), Disturbed(scene.truth, false), scene.views);
  ASSERT_TRUE(result.ok()) << result.status().ToString();
  int outliers = 0;
  for (const CameraError& c : result->cameras) outliers += c.outliers;
  EXPECT_EQ(outliers, 10);
  EXPECT_NEAR(result->rms_px, 0.1 * std::sqrt(2.0), 0.01);
  ExpectNearTruth(scene.truth, result->rig, 0.001, 2.0, 0.1, 0.005);
}

TEST(Bundle, CameraSharingNoPoseIsNamedAndLeftAsItWas) {
  const BoardSpec board = SimCheckerboard();
  Scene scene = MakeScene(board, true, 6);
  // cam2 sees only poses nobody else sees.
  std::vector<View> views;
  for (View v : scene.views) {
    if (v.camera == 2) v.pose_id += 5000;
    if (v.camera == 2) v.table_from_board.reset();
    views.push_back(v);
  }
  const Rig initial = Disturbed(scene.truth, false);
  Result<BundleResult> result = SolveBundle(board, BundleOptions(), initial, views);
  ASSERT_TRUE(result.ok()) << result.status().ToString();
  EXPECT_NE(result->message.find("cam2"), std::string::npos) << result->message;
  EXPECT_EQ(result->rig.cameras[2].model.fx, initial.cameras[2].model.fx);
  EXPECT_GT(result->cameras[2].views_rejected, 0);
}

TEST(Bundle, RefusesViewsOfCamerasNotInTheRig) {
  const BoardSpec board = SimCheckerboard();
  Scene scene = MakeScene(board, false, 7);
  scene.views[0].camera = 9;
  Result<BundleResult> result = SolveBundle(board, BundleOptions(), scene.truth, scene.views);
  ASSERT_FALSE(result.ok());
  EXPECT_NE(result.status().message().find("camera index 9"), std::string::npos);
  EXPECT_FALSE(SolveBundle(board, BundleOptions(), scene.truth, {}).ok());
}

TEST(Bundle, EpipolarErrorIsZeroForExactCorners) {
  const BoardSpec board = SimCheckerboard();
  std::mt19937_64 rng(1);
  Scene scene = MakeScene(board, false, 8);
  std::vector<View> exact;
  Eigen::Isometry3d table_from_board = Eigen::Isometry3d::Identity();
  table_from_board.linear() = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()).toRotationMatrix();
  table_from_board.translation() = Eigen::Vector3d(-0.3, 0.2, 0.5);
  AddViews(board, scene.truth, table_from_board, 1, 0.0, rng, &exact);
  ASSERT_GE(exact.size(), 2u);
  EXPECT_LT(EpipolarError(scene.truth.cameras[exact[0].camera].model, scene.truth.cameras[exact[1].camera].model,
                          exact, exact[0].camera, exact[1].camera),
            1e-6);
}

}  // namespace
}  // namespace ttv::calib
