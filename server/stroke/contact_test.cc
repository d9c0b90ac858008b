// The contact's quantities from poses, and CONTRACTS.md's five types as a rule on them.
#include "stroke/contact.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <numbers>
#include <vector>

namespace ttv::stroke {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

Eigen::Vector3d Direction(double azimuth_deg, double elevation_deg) {
  return {std::cos(elevation_deg * kDeg) * std::cos(azimuth_deg * kDeg),
          std::cos(elevation_deg * kDeg) * std::sin(azimuth_deg * kDeg), std::sin(elevation_deg * kDeg)};
}

TEST(StrokeContact, TheDefinitionsAsARule) {
  const ContactOptions o;
  EXPECT_EQ(DefinedStrokeType(o, 5.0 * Direction(0, 5)), 1);     // forward
  EXPECT_EQ(DefinedStrokeType(o, 5.0 * Direction(65, 5)), 2);    // to the player's left
  EXPECT_EQ(DefinedStrokeType(o, 5.0 * Direction(-65, 5)), 3);   // to the right
  EXPECT_EQ(DefinedStrokeType(o, 5.0 * Direction(0, 40)), 4);    // up and forward
  EXPECT_EQ(DefinedStrokeType(o, 5.0 * Direction(0, -30)), 5);   // down and forward
  EXPECT_EQ(DefinedStrokeType(o, 5.0 * Direction(180, 0)), 0);   // backwards: no stroke
  // The boundaries: elevation 20 and -12 degrees, the lateral part leading at 45 degrees.
  EXPECT_EQ(DefinedStrokeType(o, Direction(0, 19.5)), 1);
  EXPECT_EQ(DefinedStrokeType(o, Direction(0, 20.5)), 4);
  EXPECT_EQ(DefinedStrokeType(o, Direction(0, -11.5)), 1);
  EXPECT_EQ(DefinedStrokeType(o, Direction(0, -12.5)), 5);
  EXPECT_EQ(DefinedStrokeType(o, Direction(44, 0)), 1);
  EXPECT_EQ(DefinedStrokeType(o, Direction(46, 0)), 2);
  // A steep rising sideways swing is a spin when its lateral part leads.
  EXPECT_EQ(DefinedStrokeType(o, Eigen::Vector3d(0.3, -1.0, 0.8)), 3);
  EXPECT_EQ(DefinedStrokeType(o, Eigen::Vector3d::Zero()), 0);
}

// A swing at constant acceleration through the contact along `direction`, its face turning at
// `turn_dps` about `axis`, sampled at 150 fps.
std::vector<PoseSample> Swing(const Eigen::Vector3d& direction, double speed, const Eigen::Vector3d& normal,
                              const Eigen::Vector3d& axis, double turn_dps) {
  std::vector<PoseSample> poses;
  for (int k = -30; k <= 30; ++k) {
    const double t = k / 150.0 + 0.0021;
    PoseSample p;
    p.timestamp_ns = static_cast<int64_t>(std::llround((10.0 + t) * 1e9));
    p.position = Eigen::Vector3d(-1.7, -0.3, 0.2) + direction * (speed * t + 4.0 * t * t);
    p.normal = Eigen::AngleAxisd(turn_dps * kDeg * t, axis.normalized()) * normal;
    poses.push_back(p);
  }
  return poses;
}

TEST(StrokeContact, MeasuredFromPoses) {
  // A top spin: up and forward at 35 degrees, 6 m/s, the face closed by 30 degrees and turning
  // at 60 deg/s about the swing's sideways axis (the face closing over the ball).
  const Eigen::Vector3d d = Direction(0, 35);
  const Eigen::Vector3d n = Direction(0, -30);
  const std::vector<PoseSample> poses = Swing(d, 6.0, n, Eigen::Vector3d::UnitY(), 60.0);
  const int64_t contact = static_cast<int64_t>(10.0e9);
  const std::optional<ContactQuantities> q = MeasureContact(ContactOptions{}, poses, contact);
  ASSERT_TRUE(q);
  EXPECT_NEAR(q->speed_mps, 6.0, 1e-6);
  EXPECT_NEAR(q->direction_elevation_deg, 35.0, 1e-4);
  EXPECT_NEAR(q->direction_azimuth_deg, 0.0, 1e-4);
  EXPECT_NEAR(q->forward_mps, 6.0 * std::cos(35 * kDeg), 1e-6);
  EXPECT_NEAR(q->vertical_mps, 6.0 * std::sin(35 * kDeg), 1e-6);
  EXPECT_NEAR(q->face_angle_deg, -30.0, 0.05);
  EXPECT_NEAR(q->face_turn_rate_dps, 60.0, 0.5);
  EXPECT_NEAR(q->roll_rate_dps, 0.0, 0.5);  // the turn is about y, across the swing
  EXPECT_EQ(DefinedStrokeType(ContactOptions{}, q->velocity), 4);
  // A wrist roll: the face turning about the swing direction itself.
  const std::vector<PoseSample> rolled = Swing(d, 6.0, n, d, 90.0);
  const std::optional<ContactQuantities> r = MeasureContact(ContactOptions{}, rolled, contact);
  ASSERT_TRUE(r);
  EXPECT_NEAR(r->roll_rate_dps, 90.0 * (1.0 - n.dot(d) * n.dot(d)), 1.0);
  // Only the poses before the contact (a ball-contact decision): still the same velocity.
  const std::vector<PoseSample> before(poses.begin(), poses.begin() + 31);
  const std::optional<ContactQuantities> b = MeasureContact(ContactOptions{}, before, contact);
  ASSERT_TRUE(b);
  EXPECT_NEAR(b->speed_mps, 6.0, 1e-3);
  // Too few poses near the instant: nothing.
  EXPECT_FALSE(MeasureContact(ContactOptions{}, poses, contact + static_cast<int64_t>(1e9)));
}

TEST(StrokeContact, WindowsWithTheContactsQuantities) {
  const std::vector<PoseSample> poses = Swing(Direction(60, 0), 5.0, Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitZ(), 0.0);
  const int64_t end = static_cast<int64_t>(10.0e9);
  WindowOptions w;
  const std::optional<Eigen::VectorXf> pose = MakeWindow(w, poses, end);
  w.features = WindowFeatures::kPoseContact;
  const std::optional<Eigen::VectorXf> both = MakeWindow(w, poses, end);
  w.features = WindowFeatures::kContact;
  const std::optional<Eigen::VectorXf> contact = MakeWindow(w, poses, end);
  ASSERT_TRUE(pose && both && contact);
  EXPECT_EQ(pose->size(), 180);
  EXPECT_EQ(both->size(), 180 + kContactFeatures);
  EXPECT_EQ(contact->size(), kContactFeatures);
  EXPECT_TRUE(both->head(180).isApprox(*pose));
  EXPECT_TRUE(both->tail(kContactFeatures).isApprox(*contact));
  const std::array<float, kContactFeatures> expected = ContactFeatures(*MeasureContact(ContactOptions{}, poses, end));
  for (int i = 0; i < kContactFeatures; ++i) EXPECT_FLOAT_EQ((*contact)[i], expected[static_cast<size_t>(i)]);
  EXPECT_NEAR((*contact)[1], std::sin(60 * kDeg), 1e-5);  // the direction's lateral part
  EXPECT_GT((*contact)[9], 0.0f);                          // the lateral part leads: a spin
  // The features a model's inputs stand for.
  EXPECT_EQ(WindowOptions{}.FeaturesFor(180), WindowFeatures::kPose);
  EXPECT_EQ(WindowOptions{}.FeaturesFor(180 + kContactFeatures), WindowFeatures::kPoseContact);
  EXPECT_EQ(WindowOptions{}.FeaturesFor(kContactFeatures), WindowFeatures::kContact);
  EXPECT_FALSE(WindowOptions{}.FeaturesFor(7).has_value());
}

}  // namespace
}  // namespace ttv::stroke
