#include "pipeline/messages.h"

#include "ball/messages.h"
#include "racket/messages.h"
#include "ttvision/v1/envelope.pb.h"

namespace ttv {

void AppendEnvelopes(const PipelineResult& result, const Rig& rig,
                     std::vector<ttvision::v1::Envelope>* out) {
  for (const CameraResult& camera : result.cameras) {
    ttvision::v1::Envelope& e = out->emplace_back();
    ttvision::v1::CameraObservations* o = e.mutable_observations();
    o->set_camera(rig.cameras[camera.camera].model.name);
    o->set_frame(camera.frame);
    o->set_timestamp_ns(static_cast<uint64_t>(std::max<int64_t>(0, camera.timestamp_ns)));
    o->set_processing_s(camera.processing_s);
    for (size_t k = 0; k < camera.balls.size(); ++k) {
      const ball::BallCandidate& c = camera.balls[k];
      ttvision::v1::BallDetection* d = o->add_balls();
      d->mutable_center()->set_u(c.centre_px.x());
      d->mutable_center()->set_v(c.centre_px.y());
      d->set_radius_px(c.radius_px);
      d->set_score(c.score);
      d->set_used(camera.used[k]);
    }
    if (camera.racket) racket::ToMessage(*camera.racket, o->mutable_racket());
    e.set_publish_time_ns(o->timestamp_ns());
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
}

}  // namespace ttv
