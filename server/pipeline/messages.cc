#include "pipeline/messages.h"

#include <algorithm>

#include "ball/messages.h"
#include "racket/messages.h"
#include "ttvision/v1/stroke.pb.h"
#include "ttvision/v1/envelope.pb.h"

namespace ttv {

void ToMessage(const stroke::StrokeEvent& event, ttvision::v1::StrokeEvent* message) {
  message->set_frame(event.frame);
  message->set_timestamp_ns(static_cast<uint64_t>(std::max<int64_t>(0, event.timestamp_ns)));
  message->set_type(static_cast<ttvision::v1::StrokeType>(event.type));
  message->clear_probabilities();
  for (const float p : event.probabilities) message->add_probabilities(p);
  message->set_trigger(event.trigger == stroke::StrokeTrigger::kBallContact ? ttvision::v1::STROKE_TRIGGER_BALL_CONTACT
                                                                            : ttvision::v1::STROKE_TRIGGER_PEAK_SPEED);
  message->set_stroke_id(event.stroke_id);
  message->set_racket_speed(event.racket_speed_mps);
  message->clear_contact();
  if (event.contact) {
    const stroke::ContactQuantities& q = *event.contact;
    ttvision::v1::StrokeContact* c = message->mutable_contact();
    c->set_speed(q.speed_mps);
    c->set_forward_speed(q.forward_mps);
    c->set_lateral_speed(q.lateral_mps);
    c->set_vertical_speed(q.vertical_mps);
    c->set_direction_azimuth_deg(q.direction_azimuth_deg);
    c->set_direction_elevation_deg(q.direction_elevation_deg);
    c->set_face_angle_deg(q.face_angle_deg);
    c->set_face_azimuth_deg(q.face_azimuth_deg);
    c->set_face_turn_rate_dps(q.face_turn_rate_dps);
    c->set_roll_rate_dps(q.roll_rate_dps);
  }
}

namespace {

void BallDetectionMessage(const ball::BallCandidate& c, bool used, double fps,
                          ttvision::v1::BallDetection* d) {
  d->mutable_center()->set_u(c.centre_px.x());
  d->mutable_center()->set_v(c.centre_px.y());
  d->set_radius_px(c.radius_px);
  d->set_score(c.score);
  d->set_used(used);
  if (c.track_id == 0) return;
  d->mutable_midpoint()->set_u(c.midpoint_px.x());
  d->mutable_midpoint()->set_v(c.midpoint_px.y());
  d->set_track_id(c.track_id);
  d->mutable_velocity_px_per_s()->set_u(c.velocity_px_per_frame.x() * fps);
  d->mutable_velocity_px_per_s()->set_v(c.velocity_px_per_frame.y() * fps);
  d->set_is_ball(c.is_ball);
}

}  // namespace

void AppendEnvelopes(const PipelineResult& result, const Rig& rig,
                     std::vector<ttvision::v1::Envelope>* out) {
  for (const CameraResult& camera : result.cameras) {
    ttvision::v1::Envelope& e = out->emplace_back();
    ttvision::v1::CameraObservations* o = e.mutable_observations();
    o->set_camera(rig.cameras[camera.camera].model.name);
    o->set_frame(camera.frame);
    o->set_timestamp_ns(static_cast<uint64_t>(std::max<int64_t>(0, camera.timestamp_ns)));
    o->set_processing_s(camera.processing_s);
    const double fps = rig.frame_rate > 0.0 ? rig.frame_rate : 0.0;
    for (size_t k = 0; k < camera.balls.size(); ++k) {
      BallDetectionMessage(camera.balls[k], camera.used[k], fps, o->add_balls());
    }
    for (const BallRevisionResult& r : camera.revisions) {
      ttvision::v1::BallRevision* m = o->add_revisions();
      m->set_frame(r.frame);
      m->set_timestamp_ns(static_cast<uint64_t>(std::max<int64_t>(0, r.timestamp_ns)));
      BallDetectionMessage(r.ball, false, fps, m->mutable_ball());
    }
    if (camera.racket) racket::ToMessage(*camera.racket, o->mutable_racket());
    e.set_publish_time_ns(o->timestamp_ns());
  }
  // An ended track's last state first, then the new track's.
  if (result.ball_ended) {
    ttvision::v1::Envelope& e = out->emplace_back();
    ball::ToMessage(*result.ball_ended, e.mutable_ball());
    e.mutable_ball()->set_track_ended(true);
    e.set_publish_time_ns(e.ball().timestamp_ns());
  }
  if (result.racket_ended) {
    ttvision::v1::Envelope& e = out->emplace_back();
    racket::ToMessage(*result.racket_ended, e.mutable_racket());
    e.mutable_racket()->set_track_ended(true);
    e.set_publish_time_ns(e.racket().timestamp_ns());
  }
  if (result.ball) {
    ttvision::v1::Envelope& e = out->emplace_back();
    ball::ToMessage(*result.ball, e.mutable_ball());
    e.set_publish_time_ns(e.ball().timestamp_ns());
  }
  if (result.forecast) {
    ttvision::v1::Envelope& e = out->emplace_back();
    ball::ToMessage(*result.forecast, e.mutable_prediction());
    e.set_publish_time_ns(e.prediction().timestamp_ns());
  }
  if (result.racket) {
    ttvision::v1::Envelope& e = out->emplace_back();
    racket::ToMessage(*result.racket, e.mutable_racket());
    e.set_publish_time_ns(e.racket().timestamp_ns());
  }
  // Bounces are published when decided (the frame set's latest end of exposure), not at the
  // contact.
  int64_t decided = 0;
  for (const CameraResult& c : result.cameras) decided = std::max(decided, c.timestamp_ns);
  for (const MonocularBounceResult& r : result.bounces) {
    ttvision::v1::Envelope& e = out->emplace_back();
    ball::ToMessage(r.bounce, e.mutable_bounce());
    e.mutable_bounce()->set_camera(rig.cameras[r.camera].model.name);
    e.set_publish_time_ns(static_cast<uint64_t>(std::max<int64_t>(0, decided)));
  }
  if (result.stroke) {
    ttvision::v1::Envelope& e = out->emplace_back();
    ToMessage(*result.stroke, e.mutable_stroke());
    // Published when classified, not at the contact.
    e.set_publish_time_ns(static_cast<uint64_t>(std::max<int64_t>(0, result.stroke->decided_ns)));
  }
}

}  // namespace ttv
