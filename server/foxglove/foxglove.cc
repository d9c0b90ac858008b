#include "foxglove/foxglove.h"

#include <google/protobuf/descriptor.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

#include "core/ball_physics.h"
#include "foxglove/CameraCalibration.pb.h"
#include "foxglove/CompressedImage.pb.h"
#include "foxglove/FrameTransforms.pb.h"
#include "foxglove/SceneUpdate.pb.h"
#include "msg/json.h"
#include "msg/proto_schema.h"
#include "ttvision/v1/envelope.pb.h"

namespace ttv::foxglove {
namespace {

namespace fg = ::foxglove;
namespace pb = google::protobuf;
using ttvision::v1::Envelope;

// The racket as drawn: the blade's rubbers (the paper's outline), the handle, the normal.
constexpr double kBladeSemiAlongM = 0.088;
constexpr double kBladeSemiAcrossM = 0.0733;
constexpr double kRubberThicknessM = 0.004;
constexpr double kHandleLengthM = 0.10;

struct Rgba {
  double r, g, b, a;
};
constexpr Rgba kTableBlue{0.05, 0.22, 0.45, 1.0};
constexpr Rgba kWhite{1.0, 1.0, 1.0, 1.0};
constexpr Rgba kNetGrey{0.85, 0.85, 0.85, 0.6};
constexpr Rgba kBallOrange{1.0, 0.55, 0.0, 1.0};
constexpr Rgba kTrailOrange{1.0, 0.55, 0.0, 0.5};
constexpr Rgba kPathGreen{0.2, 0.9, 0.3, 1.0};
constexpr Rgba kBounceYellow{1.0, 0.9, 0.1, 0.8};
constexpr Rgba kRubberRed{0.85, 0.05, 0.05, 1.0};
constexpr Rgba kRubberBlack{0.05, 0.05, 0.05, 1.0};
constexpr Rgba kHandleWood{0.62, 0.42, 0.22, 1.0};

void SetColor(const Rgba& c, fg::Color* out) {
  out->set_r(c.r);
  out->set_g(c.g);
  out->set_b(c.b);
  out->set_a(c.a);
}

void SetTime(uint64_t ns, pb::Timestamp* out) {
  out->set_seconds(static_cast<int64_t>(ns / 1'000'000'000));
  out->set_nanos(static_cast<int32_t>(ns % 1'000'000'000));
}

void SetDuration(double s, pb::Duration* out) {
  const int64_t ns = static_cast<int64_t>(std::llround(s * 1e9));
  out->set_seconds(ns / 1'000'000'000);
  out->set_nanos(static_cast<int32_t>(ns % 1'000'000'000));
}

void SetPose(const Eigen::Vector3d& position, const Eigen::Quaterniond& orientation, fg::Pose* out) {
  out->mutable_position()->set_x(position.x());
  out->mutable_position()->set_y(position.y());
  out->mutable_position()->set_z(position.z());
  out->mutable_orientation()->set_w(orientation.w());
  out->mutable_orientation()->set_x(orientation.x());
  out->mutable_orientation()->set_y(orientation.y());
  out->mutable_orientation()->set_z(orientation.z());
}

void SetVector(double x, double y, double z, fg::Vector3* out) {
  out->set_x(x);
  out->set_y(y);
  out->set_z(z);
}

void AddPoint(double x, double y, double z, fg::LinePrimitive* line) {
  fg::Point3* p = line->add_points();
  p->set_x(x);
  p->set_y(y);
  p->set_z(z);
}

// A line in the entity's frame: its points are added by the caller.
fg::LinePrimitive* AddLine(fg::SceneEntity* e, fg::LinePrimitive::Type type, double thickness, const Rgba& color) {
  fg::LinePrimitive* line = e->add_lines();
  line->set_type(type);
  SetPose(Eigen::Vector3d::Zero(), Eigen::Quaterniond::Identity(), line->mutable_pose());
  line->set_thickness(thickness);
  SetColor(color, line->mutable_color());
  return line;
}

fg::SceneEntity* NewEntity(fg::SceneUpdate* update, const std::string& id, uint64_t time_ns,
                           double lifetime_s) {
  fg::SceneEntity* e = update->add_entities();
  SetTime(time_ns, e->mutable_timestamp());
  e->set_frame_id(kTableFrame);
  e->set_id(id);
  if (lifetime_s > 0.0) SetDuration(lifetime_s, e->mutable_lifetime());
  return e;
}

Message Serialized(std::string topic, uint64_t time_ns, const pb::Message& message) {
  auto data = std::make_shared<std::string>();
  message.SerializeToString(data.get());
  return {std::move(topic), time_ns, std::move(data)};
}

// A flat disc (a cylinder along its pose's z).
void AddDisc(fg::SceneEntity* e, const Eigen::Vector3d& centre, const Eigen::Quaterniond& orientation,
             double diameter_x, double diameter_y, double thickness, const Rgba& color) {
  fg::CylinderPrimitive* c = e->add_cylinders();
  SetPose(centre, orientation, c->mutable_pose());
  SetVector(diameter_x, diameter_y, thickness, c->mutable_size());
  c->set_bottom_scale(1.0);
  c->set_top_scale(1.0);
  SetColor(color, c->mutable_color());
}

Eigen::Vector3d ToEigen(const ttvision::v1::Vec3& v) { return {v.x(), v.y(), v.z()}; }

void AddTable(fg::SceneUpdate* update, uint64_t time_ns) {
  fg::SceneEntity* e = NewEntity(update, "table", time_ns, 0.0);
  const double hx = 0.5 * kTableLength, hy = 0.5 * kTableWidth;
  fg::CubePrimitive* top = e->add_cubes();
  SetPose({0.0, 0.0, -0.015}, Eigen::Quaterniond::Identity(), top->mutable_pose());
  SetVector(kTableLength, kTableWidth, 0.03, top->mutable_size());
  SetColor(kTableBlue, top->mutable_color());
  fg::LinePrimitive* edge = AddLine(e, fg::LinePrimitive::LINE_LOOP, 0.02, kWhite);
  for (const auto& [x, y] : {std::pair{-hx, -hy}, {hx, -hy}, {hx, hy}, {-hx, hy}}) AddPoint(x, y, 0.001, edge);
  fg::LinePrimitive* centre = AddLine(e, fg::LinePrimitive::LINE_STRIP, 0.003, kWhite);
  AddPoint(-hx, 0.0, 0.001, centre);
  AddPoint(hx, 0.0, 0.001, centre);
  fg::CubePrimitive* net = e->add_cubes();
  SetPose({0.0, 0.0, 0.5 * kNetHeight}, Eigen::Quaterniond::Identity(), net->mutable_pose());
  SetVector(0.005, kTableWidth + 0.305, kNetHeight, net->mutable_size());
  SetColor(kNetGrey, net->mutable_color());
}

}  // namespace

std::vector<ChannelSpec> FoxgloveChannels(const Rig& rig) {
  std::vector<ChannelSpec> out;
  auto add = [&out](std::string topic, const pb::Descriptor* d, bool stream) {
    out.push_back({std::move(topic), std::string(d->full_name()), ProtobufSchemaData(d), stream});
  };
  add(kSceneTopic, fg::SceneUpdate::descriptor(), true);
  add(kTransformsTopic, fg::FrameTransforms::descriptor(), true);
  for (const RigCamera& c : rig.cameras) {
    add("/" + c.model.name + "/image/compressed", fg::CompressedImage::descriptor(), true);
    add("/" + c.model.name + "/calibration", fg::CameraCalibration::descriptor(), true);
  }
  return out;
}

std::vector<ChannelSpec> Channels(const Rig& rig) {
  std::vector<ChannelSpec> out;
  // Our topics with their payload types, in the Envelope's order (msg/json.h TopicOf names).
  const pb::Descriptor* envelope = Envelope::descriptor();
  const pb::OneofDescriptor* payload = envelope->FindOneofByName("payload");
  for (int i = 0; i < payload->field_count(); ++i) {
    const pb::FieldDescriptor* field = payload->field(i);
    const std::string name(field->name());
    const pb::Descriptor* type = field->message_type();
    const bool stream = name == "ball" || name == "prediction" || name == "racket" || name == "image" ||
                        name == "observations";
    if (name == "server_info") continue;
    if (name == "image" || name == "observations") {
      for (const RigCamera& c : rig.cameras) {
        out.push_back({"/" + c.model.name + "/" + name, std::string(type->full_name()), ProtobufSchemaData(type), stream});
      }
    } else {
      out.push_back({"/" + name, std::string(type->full_name()), ProtobufSchemaData(type), stream});
    }
  }
  for (ChannelSpec& c : FoxgloveChannels(rig)) out.push_back(std::move(c));
  return out;
}

const ChannelSpec* ChannelOf(const std::vector<ChannelSpec>& channels, const std::string& topic) {
  for (const ChannelSpec& c : channels) {
    if (c.topic == topic) return &c;
  }
  return nullptr;
}

Message OwnMessage(const Envelope& envelope) {
  Message out;
  if (envelope.payload_case() == Envelope::PAYLOAD_NOT_SET || envelope.has_server_info()) return out;
  uint64_t time_ns = 0;
  const pb::Message* payload = PayloadOf(envelope, &time_ns);
  if (payload == nullptr) return out;
  if (time_ns == 0) time_ns = envelope.publish_time_ns();
  return Serialized(TopicOf(envelope), time_ns, *payload);
}

SceneConverter::SceneConverter(const Rig& rig, const SceneOptions& options) : rig_(rig), options_(options) {}

void SceneConverter::SetRig(const Rig& rig) { rig_ = rig; }

std::vector<Message> SceneConverter::Convert(const Envelope& envelope) {
  std::vector<Message> out;
  fg::SceneUpdate update;
  uint64_t time_ns = 0;
  switch (envelope.payload_case()) {
    case Envelope::kBall: {
      const ttvision::v1::BallState& b = envelope.ball();
      time_ns = b.timestamp_ns();
      if (b.track_id() != trail_track_) {
        trail_.clear();
        trail_track_ = b.track_id();
      }
      if (b.track_ended()) {
        trail_.clear();
        fg::SceneEntityDeletion* d = update.add_deletions();
        SetTime(time_ns, d->mutable_timestamp());
        d->set_type(fg::SceneEntityDeletion::MATCHING_ID);
        d->set_id("ball_trail");
      } else {
        trail_.push_back({time_ns, {b.position().x(), b.position().y(), b.position().z()}});
      }
      const uint64_t trail_ns = static_cast<uint64_t>(options_.trail_s * 1e9);
      while (!trail_.empty() && trail_.front().first + trail_ns < time_ns) trail_.pop_front();
      fg::SceneEntity* ball = NewEntity(&update, "ball", time_ns, options_.ball_lifetime_s);
      fg::SpherePrimitive* s = ball->add_spheres();
      SetPose(ToEigen(b.position()), Eigen::Quaterniond::Identity(), s->mutable_pose());
      SetVector(2 * kBallRadius, 2 * kBallRadius, 2 * kBallRadius, s->mutable_size());
      SetColor(kBallOrange, s->mutable_color());
      if (trail_.size() >= 2) {
        fg::SceneEntity* trail = NewEntity(&update, "ball_trail", time_ns, options_.ball_lifetime_s);
        fg::LinePrimitive* line = AddLine(trail, fg::LinePrimitive::LINE_STRIP, 0.008, kTrailOrange);
        for (const auto& [t, p] : trail_) AddPoint(p[0], p[1], p[2], line);
      }
      break;
    }
    case Envelope::kPrediction: {
      const ttvision::v1::BallPrediction& p = envelope.prediction();
      time_ns = p.timestamp_ns();
      fg::SceneEntity* path = NewEntity(&update, "prediction", time_ns, options_.ball_lifetime_s);
      fg::LinePrimitive* line = AddLine(path, fg::LinePrimitive::LINE_STRIP, 0.006, kPathGreen);
      for (const auto& point : p.path()) AddPoint(point.position().x(), point.position().y(), point.position().z(), line);
      if (p.has_next_bounce()) {
        fg::SceneEntity* bounce = NewEntity(&update, "predicted_bounce", time_ns, options_.ball_lifetime_s);
        Eigen::Vector3d at = ToEigen(p.next_bounce().position());
        at.z() = 0.002;
        AddDisc(bounce, at, Eigen::Quaterniond::Identity(), 0.08, 0.08, 0.003, kBounceYellow);
      }
      break;
    }
    case Envelope::kRacket: {
      const ttvision::v1::RacketPose& r = envelope.racket();
      time_ns = r.timestamp_ns();
      if (r.track_ended()) {
        fg::SceneEntityDeletion* d = update.add_deletions();
        SetTime(time_ns, d->mutable_timestamp());
        d->set_type(fg::SceneEntityDeletion::MATCHING_ID);
        d->set_id("racket");
        break;
      }
      const Eigen::Vector3d centre = ToEigen(r.position());
      Eigen::Vector3d normal = ToEigen(r.normal());
      if (normal.norm() < 1e-9) normal = Eigen::Vector3d::UnitZ();
      normal.normalize();
      // table_from_racket: z the red normal, x towards the tip; without the handle seen, any x.
      Eigen::Quaterniond orientation = Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), normal);
      if (r.orientation_valid()) {
        orientation = Eigen::Quaterniond(r.orientation().w(), r.orientation().x(), r.orientation().y(),
                                         r.orientation().z()).normalized();
      }
      fg::SceneEntity* e = NewEntity(&update, "racket", time_ns, options_.racket_lifetime_s);
      // `position` is the red rubber's surface: the red disc just under it, the black one behind.
      const Eigen::Vector3d z = orientation * Eigen::Vector3d::UnitZ();
      AddDisc(e, centre - 0.5 * kRubberThicknessM * z, orientation, 2 * kBladeSemiAlongM, 2 * kBladeSemiAcrossM,
              kRubberThicknessM, kRubberRed);
      AddDisc(e, centre - 1.5 * kRubberThicknessM * z, orientation, 2 * kBladeSemiAlongM, 2 * kBladeSemiAcrossM,
              kRubberThicknessM, kRubberBlack);
      if (r.orientation_valid()) {
        fg::CubePrimitive* handle = e->add_cubes();
        const Eigen::Vector3d x = orientation * Eigen::Vector3d::UnitX();
        SetPose(centre - kRubberThicknessM * z - (kBladeSemiAlongM + 0.5 * kHandleLengthM) * x, orientation,
                handle->mutable_pose());
        SetVector(kHandleLengthM, 0.026, 0.022, handle->mutable_size());
        SetColor(kHandleWood, handle->mutable_color());
      }
      fg::ArrowPrimitive* arrow = e->add_arrows();
      // An arrow points along its pose's +x: rotate +x onto the normal.
      SetPose(centre, Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitX(), z), arrow->mutable_pose());
      arrow->set_shaft_length(0.08);
      arrow->set_shaft_diameter(0.006);
      arrow->set_head_length(0.02);
      arrow->set_head_diameter(0.014);
      SetColor(kRubberRed, arrow->mutable_color());
      break;
    }
    case Envelope::kBounce: {
      const ttvision::v1::Bounce& b = envelope.bounce();
      time_ns = b.timestamp_ns();
      fg::SceneEntity* e = NewEntity(&update, "bounce", time_ns, options_.bounce_lifetime_s);
      Eigen::Vector3d at = ToEigen(b.position());
      at.z() = 0.001;
      AddDisc(e, at, Eigen::Quaterniond::Identity(), 0.06, 0.06, 0.002, kWhite);
      break;
    }
    case Envelope::kImage: {
      const ttvision::v1::CameraImage& image = envelope.image();
      if (image.encoding() != ttvision::v1::IMAGE_ENCODING_JPEG) return out;
      fg::CompressedImage c;
      SetTime(image.timestamp_ns(), c.mutable_timestamp());
      c.set_frame_id(image.camera());
      c.set_format("jpeg");
      c.set_data(image.data());
      out.push_back(Serialized("/" + image.camera() + "/image/compressed", image.timestamp_ns(), c));
      return out;
    }
    default:
      return out;
  }
  if (time_ns == 0) time_ns = envelope.publish_time_ns();
  out.push_back(Serialized(kSceneTopic, time_ns, update));
  return out;
}

std::vector<Message> SceneConverter::RigMessages(uint64_t time_ns) const {
  std::vector<Message> out;
  fg::SceneUpdate table;
  AddTable(&table, time_ns);
  out.push_back(Serialized(kSceneTopic, time_ns, table));
  fg::FrameTransforms transforms;
  for (const RigCamera& c : rig_.cameras) {
    // The camera's pose in the table frame: table_from_cam = (cam_from_table)^-1.
    const Eigen::Matrix3d table_from_cam = c.model.rotation_cam_from_table.transpose();
    const Eigen::Vector3d centre = -table_from_cam * c.model.translation_cam_from_table;
    const Eigen::Quaterniond q(table_from_cam);
    fg::FrameTransform* t = transforms.add_transforms();
    SetTime(time_ns, t->mutable_timestamp());
    t->set_parent_frame_id(kTableFrame);
    t->set_child_frame_id(c.model.name);
    SetVector(centre.x(), centre.y(), centre.z(), t->mutable_translation());
    t->mutable_rotation()->set_w(q.w());
    t->mutable_rotation()->set_x(q.x());
    t->mutable_rotation()->set_y(q.y());
    t->mutable_rotation()->set_z(q.z());
  }
  out.push_back(Serialized(kTransformsTopic, time_ns, transforms));
  for (const RigCamera& c : rig_.cameras) {
    const CameraModel& m = c.model;
    fg::CameraCalibration calibration;
    SetTime(time_ns, calibration.mutable_timestamp());
    calibration.set_frame_id(m.name);
    calibration.set_width(static_cast<uint32_t>(m.image_width));
    calibration.set_height(static_cast<uint32_t>(m.image_height));
    calibration.set_distortion_model("plumb_bob");  // k1 k2 p1 p2 k3, as OpenCV and ROS
    for (double d : m.distortion) calibration.add_d(d);
    for (double k : {m.fx, 0.0, m.cx, 0.0, m.fy, m.cy, 0.0, 0.0, 1.0}) calibration.add_k(k);
    for (double r : {1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0}) calibration.add_r(r);
    for (double p : {m.fx, 0.0, m.cx, 0.0, 0.0, m.fy, m.cy, 0.0, 0.0, 0.0, 1.0, 0.0}) calibration.add_p(p);
    out.push_back(Serialized("/" + m.name + "/calibration", time_ns, calibration));
  }
  return out;
}

}  // namespace ttv::foxglove
