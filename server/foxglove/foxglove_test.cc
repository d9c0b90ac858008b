// The Foxglove channels and our messages in Foxglove's schemas: entity ids, frames, colours and
// geometry; transforms that put each camera where its extrinsics say; schemas that stand alone.
#include "foxglove/foxglove.h"

#include <google/protobuf/descriptor.h>
#include <google/protobuf/descriptor.pb.h>
#include <google/protobuf/dynamic_message.h>
#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include "foxglove/CameraCalibration.pb.h"
#include "foxglove/CompressedImage.pb.h"
#include "foxglove/FrameTransforms.pb.h"
#include "foxglove/SceneUpdate.pb.h"
#include "ttvision/v1/envelope.pb.h"

namespace ttv::foxglove {
namespace {

namespace fg = ::foxglove;
using ttvision::v1::Envelope;

Rig TwoCameras() {
  Rig rig;
  for (int i = 0; i < 2; ++i) {
    RigCamera c;
    c.model.name = "cam" + std::to_string(i);
    c.model.image_width = 1280;
    c.model.image_height = 1024;
    c.model.fx = c.model.fy = 1400.0 + i;
    c.model.cx = 640.0;
    c.model.cy = 512.0;
    c.model.distortion = {-0.1, 0.02, 0.001, -0.002, 0.0};
    // Looking at the table from above one end, tilted down.
    c.model.rotation_cam_from_table =
        Eigen::AngleAxisd(0.3 * (i + 1), Eigen::Vector3d::UnitX()).toRotationMatrix() *
        Eigen::AngleAxisd(-0.5 * M_PI, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    c.model.translation_cam_from_table = Eigen::Vector3d(0.1 * i, 0.4, 3.0);
    rig.cameras.push_back(c);
  }
  return rig;
}

template <typename T>
T Parse(const Message& m) {
  T out;
  EXPECT_TRUE(out.ParseFromString(*m.data)) << m.topic;
  return out;
}

const fg::SceneEntity* Entity(const fg::SceneUpdate& u, const std::string& id) {
  for (const auto& e : u.entities()) {
    if (e.id() == id) return &e;
  }
  return nullptr;
}

Envelope Ball(uint64_t t_ns, double x, uint32_t track = 1) {
  Envelope e;
  e.mutable_ball()->set_timestamp_ns(t_ns);
  e.mutable_ball()->set_track_id(track);
  e.mutable_ball()->mutable_position()->set_x(x);
  e.mutable_ball()->mutable_position()->set_z(0.3);
  return e;
}

TEST(FoxgloveChannels, EveryTopicHasASchemaThatStandsAlone) {
  const std::vector<ChannelSpec> channels = Channels(TwoCameras());
  for (const char* topic : {"/ball", "/prediction", "/racket", "/stroke", "/status", "/calibration", "/recording",
                            "/bounce", "/cam0/image", "/cam1/observations", "/foxglove/scene", "/tf",
                            "/cam0/image/compressed", "/cam1/calibration"}) {
    SCOPED_TRACE(topic);
    ASSERT_NE(ChannelOf(channels, topic), nullptr);
    const ChannelSpec& c = *ChannelOf(channels, topic);
    ASSERT_FALSE(c.schema_name.empty());
    // The FileDescriptorSet alone builds the message type (dependencies included).
    google::protobuf::FileDescriptorSet set;
    ASSERT_TRUE(set.ParseFromString(c.schema_data));
    google::protobuf::DescriptorPool pool;
    for (const auto& file : set.file()) ASSERT_NE(pool.BuildFile(file), nullptr) << file.name();
    EXPECT_NE(pool.FindMessageTypeByName(c.schema_name), nullptr);
  }
  EXPECT_EQ(ChannelOf(channels, "/foxglove/scene")->schema_name, "foxglove.SceneUpdate");
  EXPECT_EQ(ChannelOf(channels, "/ball")->schema_name, "ttvision.v1.BallState");
  EXPECT_EQ(ChannelOf(channels, "/cam1/image/compressed")->schema_name, "foxglove.CompressedImage");
  EXPECT_TRUE(ChannelOf(channels, "/ball")->stream);
  EXPECT_FALSE(ChannelOf(channels, "/stroke")->stream);
  EXPECT_EQ(ChannelOf(channels, "/server_info"), nullptr);
}

TEST(FoxgloveChannels, OurMessageTravelsAsItsPayload) {
  const Envelope e = Ball(1'700'000'000'123'456'789, 0.5);
  const Message m = OwnMessage(e);
  EXPECT_EQ(m.topic, "/ball");
  EXPECT_EQ(m.time_ns, 1'700'000'000'123'456'789u);
  EXPECT_EQ(Parse<ttvision::v1::BallState>(m).SerializeAsString(), e.ball().SerializeAsString());
  Envelope info;
  info.mutable_server_info()->set_schema_version(1);
  EXPECT_EQ(OwnMessage(info).data, nullptr);
}

TEST(SceneConverter, TheBallIsAnOrangeSphereWithATrailOfItsTrack) {
  SceneConverter converter(TwoCameras());
  std::vector<Message> out;
  for (int k = 0; k < 4; ++k) out = converter.Convert(Ball(1'000'000'000 + k * 10'000'000, 0.1 * k));
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].topic, kSceneTopic);
  const auto update = Parse<fg::SceneUpdate>(out[0]);
  const fg::SceneEntity* ball = Entity(update, "ball");
  ASSERT_NE(ball, nullptr);
  EXPECT_EQ(ball->frame_id(), "table");
  ASSERT_EQ(ball->spheres_size(), 1);
  EXPECT_DOUBLE_EQ(ball->spheres(0).pose().position().x(), 0.3);
  EXPECT_DOUBLE_EQ(ball->spheres(0).size().x(), 0.04);
  EXPECT_DOUBLE_EQ(ball->spheres(0).color().r(), 1.0);
  EXPECT_NEAR(ball->spheres(0).color().g(), 0.55, 1e-9);
  EXPECT_EQ(ball->timestamp().seconds(), 1);
  EXPECT_EQ(ball->timestamp().nanos(), 30'000'000);
  EXPECT_GT(ball->lifetime().nanos() + ball->lifetime().seconds(), 0);
  const fg::SceneEntity* trail = Entity(update, "ball_trail");
  ASSERT_NE(trail, nullptr);
  EXPECT_EQ(trail->lines(0).points_size(), 4);
  // A new track starts a new trail.
  out = converter.Convert(Ball(1'050'000'000, 1.0, 2));
  EXPECT_EQ(Entity(Parse<fg::SceneUpdate>(out[0]), "ball_trail"), nullptr);
  // Positions older than the trail's 0.5 s fall off.
  for (int k = 1; k <= 60; ++k) out = converter.Convert(Ball(1'050'000'000 + k * 10'000'000, 1.0, 2));
  EXPECT_EQ(Entity(Parse<fg::SceneUpdate>(out[0]), "ball_trail")->lines(0).points_size(), 51);
}

TEST(SceneConverter, TheRacketIsARedAndABlackDiscWithItsHandleAndNormal) {
  SceneConverter converter(TwoCameras());
  Envelope e;
  ttvision::v1::RacketPose* r = e.mutable_racket();
  r->set_timestamp_ns(2'000'000'000);
  r->mutable_position()->set_x(-1.5);
  r->mutable_position()->set_z(0.2);
  // Red face towards +x (the robot), the handle down: racket z = +x, racket x = +z.
  Eigen::Matrix3d m;
  m.col(0) = Eigen::Vector3d::UnitZ();
  m.col(2) = Eigen::Vector3d::UnitX();
  m.col(1) = m.col(2).cross(m.col(0));
  const Eigen::Quaterniond q(m);
  r->mutable_orientation()->set_w(q.w());
  r->mutable_orientation()->set_x(q.x());
  r->mutable_orientation()->set_y(q.y());
  r->mutable_orientation()->set_z(q.z());
  r->set_orientation_valid(true);
  r->mutable_normal()->set_x(1.0);
  const auto update = Parse<fg::SceneUpdate>(converter.Convert(e).at(0));
  const fg::SceneEntity* racket = Entity(update, "racket");
  ASSERT_NE(racket, nullptr);
  EXPECT_EQ(racket->frame_id(), "table");
  ASSERT_EQ(racket->cylinders_size(), 2);
  const auto& red = racket->cylinders(0);
  const auto& black = racket->cylinders(1);
  EXPECT_GT(red.color().r(), 0.8);
  EXPECT_LT(red.color().g(), 0.1);
  EXPECT_LT(black.color().r() + black.color().g() + black.color().b(), 0.2);
  // The red rubber is on the +x side of the black one, both just behind the surface point.
  EXPECT_GT(red.pose().position().x(), black.pose().position().x());
  EXPECT_LT(red.pose().position().x(), -1.5);
  EXPECT_NEAR(red.size().x(), 0.176, 1e-9);
  ASSERT_EQ(racket->cubes_size(), 1);  // the handle, below the blade (racket -x = table -z)
  EXPECT_LT(racket->cubes(0).pose().position().z(), 0.2 - 0.088);
  ASSERT_EQ(racket->arrows_size(), 1);  // the normal: the arrow's +x turned onto table +x
  const auto& o = racket->arrows(0).pose().orientation();
  const Eigen::Vector3d arrow = Eigen::Quaterniond(o.w(), o.x(), o.y(), o.z()) * Eigen::Vector3d::UnitX();
  EXPECT_NEAR(arrow.x(), 1.0, 1e-9);
  // Without the handle seen: the discs and the normal, no handle.
  r->set_orientation_valid(false);
  EXPECT_EQ(Entity(Parse<fg::SceneUpdate>(converter.Convert(e).at(0)), "racket")->cubes_size(), 0);
  // A track's end deletes it.
  r->set_track_ended(true);
  const auto ended = Parse<fg::SceneUpdate>(converter.Convert(e).at(0));
  ASSERT_EQ(ended.deletions_size(), 1);
  EXPECT_EQ(ended.deletions(0).id(), "racket");
}

TEST(SceneConverter, PredictionBounceAndPreview) {
  SceneConverter converter(TwoCameras());
  Envelope p;
  p.mutable_prediction()->set_timestamp_ns(5);
  for (int k = 0; k < 50; ++k) p.mutable_prediction()->add_path()->mutable_position()->set_x(0.02 * k);
  p.mutable_prediction()->mutable_next_bounce()->mutable_position()->set_x(0.7);
  const auto update = Parse<fg::SceneUpdate>(converter.Convert(p).at(0));
  EXPECT_EQ(Entity(update, "prediction")->lines(0).points_size(), 50);
  EXPECT_DOUBLE_EQ(Entity(update, "predicted_bounce")->cylinders(0).pose().position().x(), 0.7);

  Envelope b;
  b.mutable_bounce()->set_timestamp_ns(6);
  b.mutable_bounce()->mutable_position()->set_y(0.2);
  EXPECT_DOUBLE_EQ(Entity(Parse<fg::SceneUpdate>(converter.Convert(b).at(0)), "bounce")->cylinders(0).pose().position().y(), 0.2);

  Envelope image;
  image.mutable_image()->set_camera("cam1");
  image.mutable_image()->set_timestamp_ns(7);
  image.mutable_image()->set_encoding(ttvision::v1::IMAGE_ENCODING_JPEG);
  image.mutable_image()->set_data("\xff\xd8jpeg");
  const std::vector<Message> out = converter.Convert(image);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].topic, "/cam1/image/compressed");
  const auto compressed = Parse<fg::CompressedImage>(out[0]);
  EXPECT_EQ(compressed.format(), "jpeg");
  EXPECT_EQ(compressed.frame_id(), "cam1");
  EXPECT_EQ(compressed.data(), "\xff\xd8jpeg");
  image.mutable_image()->set_encoding(ttvision::v1::IMAGE_ENCODING_RAW);
  EXPECT_TRUE(converter.Convert(image).empty());  // lossless frames are not previews

  Envelope stroke;
  stroke.mutable_stroke()->set_stroke_id(3);
  EXPECT_TRUE(converter.Convert(stroke).empty());
}

TEST(SceneConverter, RigMessagesPutEachCameraWhereItsExtrinsicsSay) {
  const Rig rig = TwoCameras();
  SceneConverter converter(rig);
  const std::vector<Message> out = converter.RigMessages(9'000'000'000);
  ASSERT_EQ(out.size(), 2u + rig.cameras.size());
  const auto table = Parse<fg::SceneUpdate>(out[0]);
  ASSERT_NE(Entity(table, "table"), nullptr);
  EXPECT_EQ(Entity(table, "table")->cubes_size(), 2);  // the surface and the net
  EXPECT_EQ(out[1].topic, kTransformsTopic);
  const auto tf = Parse<fg::FrameTransforms>(out[1]);
  ASSERT_EQ(tf.transforms_size(), 2);
  for (int i = 0; i < 2; ++i) {
    const fg::FrameTransform& t = tf.transforms(i);
    EXPECT_EQ(t.parent_frame_id(), "table");
    EXPECT_EQ(t.child_frame_id(), rig.cameras[i].model.name);
    const Eigen::Vector3d centre(t.translation().x(), t.translation().y(), t.translation().z());
    const CameraModel& m = rig.cameras[i].model;
    EXPECT_LT((m.rotation_cam_from_table * centre + m.translation_cam_from_table).norm(), 1e-12);
    const Eigen::Quaterniond q(t.rotation().w(), t.rotation().x(), t.rotation().y(), t.rotation().z());
    EXPECT_LT((q.toRotationMatrix() - m.rotation_cam_from_table.transpose()).norm(), 1e-12);
  }
  const auto calibration = Parse<fg::CameraCalibration>(out[3]);
  EXPECT_EQ(out[3].topic, "/cam1/calibration");
  EXPECT_EQ(calibration.frame_id(), "cam1");
  EXPECT_EQ(calibration.width(), 1280u);
  EXPECT_EQ(calibration.distortion_model(), "plumb_bob");
  ASSERT_EQ(calibration.k_size(), 9);
  EXPECT_DOUBLE_EQ(calibration.k(0), 1401.0);
  EXPECT_DOUBLE_EQ(calibration.k(5), 512.0);
  EXPECT_EQ(calibration.p_size(), 12);
  EXPECT_DOUBLE_EQ(calibration.d(0), -0.1);
}

}  // namespace
}  // namespace ttv::foxglove
