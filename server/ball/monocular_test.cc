// Monocular bounces on flights made with the flight model itself (gravity, drag, the table's
// contact model), seen by one elevated side camera at 25 fps with pixel noise.
#include "ball/monocular.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <random>

namespace ttv::ball {
namespace {

constexpr double kFps = 25.0;

// An elevated side view like a match broadcast: 6.2 m off the table's side, 2.4 m up.
CameraModel SideCamera() {
  CameraModel m;
  m.name = "cam0";
  m.image_width = 1280;
  m.image_height = 720;
  m.fx = m.fy = 850.0;
  m.cx = 639.5;
  m.cy = 359.5;
  const Eigen::Vector3d centre(0.3, -6.2, 2.4), target(-0.3, 0.0, -0.15);
  const Eigen::Vector3d z = (target - centre).normalized();
  const Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ()).normalized();
  const Eigen::Vector3d y = z.cross(x);
  m.rotation_cam_from_table << x.transpose(), y.transpose(), z.transpose();
  m.translation_cam_from_table = -m.rotation_cam_from_table * centre;
  return m;
}

struct Flight {
  std::vector<MonocularBounceFinder::Mark> marks;
  double bounce_t = -1.0;
  Eigen::Vector3d bounce_position = Eigen::Vector3d::Zero();
  Eigen::Vector3d velocity_in = Eigen::Vector3d::Zero(), velocity_out = Eigen::Vector3d::Zero();
};

// A ball from `start` with `velocity` (no spin) bouncing on the table at most once (off the
// table it falls through the table's plane), marked every frame at mid-exposure with Gaussian
// pixel noise.
Flight Fly(const CameraModel& camera, const Eigen::Vector3d& start, const Eigen::Vector3d& velocity,
           double noise_px, uint64_t seed, double duration_s = 0.6) {
  const AeroOptions aero;
  const ContactOptions table;
  std::mt19937 rng(static_cast<unsigned>(seed));
  std::normal_distribution<double> noise(0.0, noise_px);
  Flight f;
  BallState s;
  s.position = start;
  s.velocity = velocity;
  double t = 0.0;
  constexpr double kStep = 1e-4;
  int frame = 0;
  while (t < duration_s) {
    const double next_mark = (frame + 0.5) / kFps;
    while (t + kStep <= next_mark) {
      BallState n = Rk4Step(aero, s, kStep);
      const bool over_table = std::abs(n.position.x()) <= 0.5 * kTableLength && std::abs(n.position.y()) <= 0.5 * kTableWidth;
      if (over_table && n.position.z() < kBallRadius && n.velocity.z() < 0.0 && f.bounce_t < 0.0) {
        f.bounce_t = t;
        f.velocity_in = s.velocity;
        s.position.z() = kBallRadius;
        f.bounce_position = s.position;
        n = Collide(table, s, Eigen::Vector3d::UnitZ());
        f.velocity_out = n.velocity;
      }
      s = n;
      t += kStep;
    }
    const std::optional<Eigen::Vector2d> pixel = camera.Project(s.position);
    if (pixel && camera.InImage(*pixel)) {
      f.marks.push_back({static_cast<uint64_t>(frame), static_cast<int64_t>(std::llround(t * 1e9)),
                         *pixel + Eigen::Vector2d(noise(rng), noise(rng)), 1});
    }
    ++frame;
  }
  return f;
}

std::vector<MonocularBounce> FindBounces(const CameraModel& camera, const std::vector<MonocularBounceFinder::Mark>& marks) {
  MonocularBounceFinder finder(camera, MonocularOptions(), AeroOptions(), kFps);
  std::vector<MonocularBounce> out;
  uint64_t last = marks.empty() ? 0 : marks.back().frame + 10;
  size_t k = 0;
  for (uint64_t frame = 0; frame <= last; ++frame) {
    while (k < marks.size() && marks[k].frame == frame) {
      finder.AddMark(marks[k].frame, marks[k].t_ns, marks[k].pixel, marks[k].track_id);
      ++k;
    }
    for (const MonocularBounce& b : finder.Update(frame)) out.push_back(b);
  }
  return out;
}

TEST(Monocular, FindsEachBounceWithItsPositionAndSpeedAlongTheTable) {
  const CameraModel camera = SideCamera();
  ASSERT_TRUE(RegisteredToTable(camera));
  int found = 0;
  for (uint64_t seed = 1; seed <= 6; ++seed) {
    std::mt19937 rng(static_cast<unsigned>(seed));
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    // From the robot's end towards the player's half, 4-9 m/s.
    const Eigen::Vector3d start(1.6, 0.3 * u(rng), 0.25 + 0.1 * u(rng));
    const Eigen::Vector3d velocity(-6.5 - 2.5 * u(rng), 0.6 * u(rng), 0.8 + 0.6 * u(rng));
    const Flight f = Fly(camera, start, velocity, 0.4, seed);
    ASSERT_GT(f.bounce_t, 0.0);
    const std::vector<MonocularBounce> bounces = FindBounces(camera, f.marks);
    ASSERT_EQ(bounces.size(), 1u) << "seed " << seed;
    const MonocularBounce& b = bounces[0];
    ++found;
    EXPECT_LT((b.position - f.bounce_position).head<2>().norm(), 0.03) << "seed " << seed;
    EXPECT_NEAR(b.timestamp_ns * 1e-9, f.bounce_t, 0.01);
    EXPECT_NEAR(b.speed_in_mps, f.velocity_in.head<2>().norm(), 0.05 * f.velocity_in.head<2>().norm());
    EXPECT_NEAR(b.speed_out_mps, f.velocity_out.head<2>().norm(), 0.05 * f.velocity_out.head<2>().norm());
    EXPECT_GT(b.position_sigma_m.minCoeff(), 0.0);
    EXPECT_LT(b.position_sigma_m.maxCoeff(), 0.05);
    EXPECT_GT(b.speed_in_sigma_mps, 0.0);
    EXPECT_LE(b.rms_px, 2.0);
  }
  EXPECT_EQ(found, 6);
}

TEST(Monocular, AFlightWithoutABounceOrOffTheTableGivesNone) {
  const CameraModel camera = SideCamera();
  // High over the table and off its end: no contact with the table in view.
  const Flight over = Fly(camera, Eigen::Vector3d(1.6, 0.0, 0.6), Eigen::Vector3d(-7.0, 0.0, 2.0), 0.4, 7, 0.45);
  EXPECT_TRUE(FindBounces(camera, over.marks).empty());
  // A ball that lands on the floor beside the table: the contact's fit is not on the table.
  const Flight wide = Fly(camera, Eigen::Vector3d(1.6, 0.9, 0.3), Eigen::Vector3d(-6.0, 0.9, 0.5), 0.4, 8);
  for (const MonocularBounce& b : FindBounces(camera, wide.marks)) {
    EXPECT_LE(std::abs(b.position.y()), 0.5 * kTableWidth + 0.03);
  }
}

TEST(Monocular, ARacketHitIsNoBounce) {
  const CameraModel camera = SideCamera();
  // The ball flies in, and a racket sends it back above the table (no table contact): marks of
  // a reversal in mid-air.
  std::vector<MonocularBounceFinder::Mark> marks;
  const Flight in = Fly(camera, Eigen::Vector3d(1.4, 0.0, 0.45), Eigen::Vector3d(-7.0, 0.0, 0.3), 0.3, 9, 0.2);
  marks = in.marks;
  ASSERT_LT(in.bounce_t, 0.0);  // no bounce on the way in
  const MonocularBounceFinder::Mark last = marks.back();
  const Eigen::Vector3d here(1.4 - 7.0 * 0.2, 0.0, 0.45);
  const Flight out = Fly(camera, here, Eigen::Vector3d(7.5, 0.2, 1.2), 0.3, 10, 0.2);
  for (MonocularBounceFinder::Mark m : out.marks) {
    m.frame += last.frame + 1;
    m.t_ns += last.t_ns + static_cast<int64_t>(0.5e9 / kFps);
    marks.push_back(m);
  }
  EXPECT_TRUE(FindBounces(camera, marks).empty());
}

TEST(Monocular, ACameraNotRegisteredToTheTableIsRefused) {
  CameraModel camera = SideCamera();
  EXPECT_TRUE(RegisteredToTable(camera));
  // `process --camera-only` on a plain video without corners: a camera 3 m in front of an
  // unknown plane, below the "table".
  camera.rotation_cam_from_table.setIdentity();
  camera.translation_cam_from_table = Eigen::Vector3d(0.0, 0.0, 3.0);
  EXPECT_FALSE(RegisteredToTable(camera));
}

TEST(Monocular, OptionsAreChecked) {
  MonocularOptions o;
  EXPECT_TRUE(o.Check().ok());
  o.min_after = 1;
  EXPECT_FALSE(o.Check().ok());
  o = MonocularOptions();
  o.max_speed_ratio = 0.1;
  EXPECT_NE(o.Check().ToString().find("max_speed_ratio"), std::string::npos) << o.Check().ToString();
}

}  // namespace
}  // namespace ttv::ball
