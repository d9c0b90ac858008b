#include "racket/messages.h"

#include <algorithm>
#include <string>

#include "ttvision/v1/camera.pb.h"
#include "ttvision/v1/racket.pb.h"

namespace ttv::racket {
namespace {

void SetVec3(const Eigen::Vector3d& v, ttvision::v1::Vec3* out) {
  out->set_x(v.x());
  out->set_y(v.y());
  out->set_z(v.z());
}

void SetPixel(double u, double v, ttvision::v1::Pixel* out) {
  out->set_u(u);
  out->set_v(v);
}

}  // namespace

void ToMessage(const RacketTrackState& state, ttvision::v1::RacketPose* message) {
  message->Clear();
  message->set_frame(state.frame);
  message->set_timestamp_ns(static_cast<uint64_t>(std::max<int64_t>(0, state.timestamp_ns)));
  SetVec3(state.position, message->mutable_position());
  SetVec3(state.normal, message->mutable_normal());
  message->set_measured(state.measured);
  message->set_track_id(state.track_id);
  ttvision::v1::Quaternion* q = message->mutable_orientation();
  if (state.orientation_valid) {
    const Eigen::Quaterniond o = state.orientation.normalized();
    q->set_w(o.w());
    q->set_x(o.x());
    q->set_y(o.y());
    q->set_z(o.z());
  } else {
    q->set_w(1.0);
  }
  message->set_orientation_valid(state.orientation_valid);
  message->set_confidence(state.confidence);
  message->set_face(static_cast<ttvision::v1::RacketFace>(static_cast<int>(state.face)));
  SetVec3(state.velocity, message->mutable_velocity());
  SetVec3(state.angular_velocity, message->mutable_angular_velocity());
  message->set_num_cameras(static_cast<uint32_t>(std::max(0, state.num_cameras)));
  message->set_method(static_cast<ttvision::v1::RacketPoseMethod>(state.measured ? static_cast<int>(state.method) : 0));
  if (state.measured && state.colour >= 0) message->set_rubber_colour(std::string(RubberColourName(state.colour)));
}

void ToMessage(const RacketImageDetection& detection,
               ttvision::v1::RacketDetection* message,
               size_t max_contour_points) {
  message->Clear();
  SetPixel(detection.centre_px.x(), detection.centre_px.y(), message->mutable_center());
  message->set_semi_major_px(detection.semi_major_px);
  message->set_semi_minor_px(detection.semi_minor_px);
  message->set_angle_rad(detection.angle_rad);
  const size_t n = detection.contour.size();
  const size_t step =
      std::max<size_t>(1, (n + max_contour_points - 1) / std::max<size_t>(1, max_contour_points));
  for (size_t i = 0; i < n; i += step)
    SetPixel(detection.contour[i].x(), detection.contour[i].y(), message->add_contour());
  const size_t m = detection.feature_points.size();
  const size_t fstep =
      std::max<size_t>(1, (m + max_contour_points - 1) / std::max<size_t>(1, max_contour_points));
  for (size_t i = 0; i < m; i += fstep) {
    SetPixel(detection.feature_points[i].x(), detection.feature_points[i].y(),
             message->add_feature_points());
  }
}

}  // namespace ttv::racket
