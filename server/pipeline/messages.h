// A PipelineResult as ttvision.v1 Envelopes, in stream order: each camera's observations, then
// the ball state, then its prediction, the racket pose and a stroke. Protobuf headers stay in messages.cc and the callers that
// need them.
#pragma once

#include <cstdint>
#include <vector>

#include "pipeline/pipeline.h"

namespace ttvision::v1 {
class Envelope;
class StrokeEvent;
}

namespace ttv {

// A classified stroke as ttvision.v1.StrokeEvent.
void ToMessage(const stroke::StrokeEvent& event, ttvision::v1::StrokeEvent* message);

// Appends to `out`; seq is left 0 (the writer numbers its stream) and publish_time_ns is the
// message's timestamp_ns.
void AppendEnvelopes(const PipelineResult& result, const Rig& rig,
                     std::vector<ttvision::v1::Envelope>* out);

}  // namespace ttv
