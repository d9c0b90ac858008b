#include "ball/messages.h"

#include <algorithm>

#include "ttvision/v1/ball.pb.h"

namespace ttv::ball {
namespace {

void SetVec3(const Eigen::Vector3d& v, ttvision::v1::Vec3* out) {
  out->set_x(v.x());
  out->set_y(v.y());
  out->set_z(v.z());
}

uint64_t Unsigned(int64_t timestamp_ns) {
  return static_cast<uint64_t>(std::max<int64_t>(timestamp_ns, 0));
}

void SetRowMajor(const Eigen::Matrix3d& m, google::protobuf::RepeatedField<double>* out) {
  out->Clear();
  for (int row = 0; row < 3; ++row) {
    for (int col = 0; col < 3; ++col) out->Add(m(row, col));
  }
}

void SetTimedPoint(const TimedPosition& point, ttvision::v1::TimedPoint* out) {
  out->set_timestamp_ns(Unsigned(point.timestamp_ns));
  SetVec3(point.position, out->mutable_position());
}

}  // namespace

void ToMessage(const BallTrackState& state, ttvision::v1::BallState* message) {
  message->Clear();
  message->set_frame(state.frame);
  message->set_timestamp_ns(Unsigned(state.timestamp_ns));
  SetVec3(state.position, message->mutable_position());
  SetVec3(state.velocity, message->mutable_velocity());
  message->set_measured(state.measured);
  message->set_track_id(state.track_id);
  SetVec3(state.spin, message->mutable_spin());
  message->set_spin_valid(state.spin_valid);
  SetRowMajor(state.position_covariance, message->mutable_position_covariance());
  SetRowMajor(state.velocity_covariance, message->mutable_velocity_covariance());
  message->set_num_cameras(static_cast<uint32_t>(std::max(state.num_cameras, 0)));
  message->set_reprojection_rms_px(state.reprojection_rms_px);
}

void ToMessage(const BallForecast& forecast, ttvision::v1::BallPrediction* message) {
  message->Clear();
  message->set_frame(forecast.frame);
  message->set_timestamp_ns(Unsigned(forecast.timestamp_ns));
  if (forecast.next_bounce) SetTimedPoint(*forecast.next_bounce, message->mutable_next_bounce());
  for (const TimedPosition& point : forecast.path) SetTimedPoint(point, message->add_path());
  if (forecast.hitting_plane) {
    const HitPlaneForecast& crossing = *forecast.hitting_plane;
    ttvision::v1::HitPlaneCrossing* out = message->mutable_hitting_plane();
    out->set_x(crossing.x);
    SetTimedPoint({crossing.timestamp_ns, crossing.position}, out->mutable_point());
    SetVec3(crossing.velocity, out->mutable_velocity());
    SetRowMajor(crossing.covariance, out->mutable_covariance());
  }
  if (forecast.next_bounce) {
    SetRowMajor(forecast.next_bounce_covariance, message->mutable_next_bounce_covariance());
  }
  message->set_low_confidence(forecast.low_confidence);
  message->set_track_id(forecast.track_id);
  message->set_bounce_model(forecast.bounce_model == BounceModel::kLinear
                                ? ttvision::v1::BOUNCE_MODEL_LINEAR
                                : ttvision::v1::BOUNCE_MODEL_PHYSICAL);
}

void ToMessage(const MonocularBounce& bounce, ttvision::v1::Bounce* message) {
  message->set_timestamp_ns(Unsigned(bounce.timestamp_ns));
  SetVec3(bounce.position, message->mutable_position());
  message->set_position_sigma_x_m(bounce.position_sigma_m.x());
  message->set_position_sigma_y_m(bounce.position_sigma_m.y());
  message->set_speed_in_mps(bounce.speed_in_mps);
  message->set_speed_out_mps(bounce.speed_out_mps);
  message->set_speed_in_sigma_mps(bounce.speed_in_sigma_mps);
  message->set_speed_out_sigma_mps(bounce.speed_out_sigma_mps);
  SetVec3(bounce.velocity_in, message->mutable_velocity_in());
  SetVec3(bounce.velocity_out, message->mutable_velocity_out());
  message->set_monocular(true);
  message->set_track_id(bounce.track_id);
  message->set_reprojection_rms_px(bounce.rms_px);
}

}  // namespace ttv::ball
