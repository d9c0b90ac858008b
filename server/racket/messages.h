// Racket results as ttvision.v1 messages (CONTRACTS.md "Stream messages").
#pragma once

#include "racket/detector.h"
#include "racket/tracker.h"

namespace ttvision::v1 {
class RacketPose;
class RacketDetection;
}  // namespace ttvision::v1

namespace ttv::racket {

void ToMessage(const RacketTrackState& state, ttvision::v1::RacketPose* message);
// The outline is simplified to at most `max_contour_points` points.
void ToMessage(const RacketImageDetection& detection,
               ttvision::v1::RacketDetection* message,
               size_t max_contour_points = 48);

}  // namespace ttv::racket
