// BallTrackState and BallForecast as ttvision.v1 messages (BallState, BallPrediction).
// Protobuf headers stay in messages.cc.
#pragma once

#include "ball/forecast.h"
#include "ball/monocular.h"
#include "ball/tracker.h"

namespace ttvision::v1 {
class BallState;
class BallPrediction;
class Bounce;
}  // namespace ttvision::v1

namespace ttv::ball {

// Covariances go out row-major (3x3, m^2 and (m/s)^2). Negative timestamps are clamped to 0
// (the message's timestamp_ns is unsigned).
void ToMessage(const BallTrackState& state, ttvision::v1::BallState* message);
void ToMessage(const BallForecast& forecast, ttvision::v1::BallPrediction* message);
// A monocular bounce (`monocular` set); the caller sets `camera`.
void ToMessage(const MonocularBounce& bounce, ttvision::v1::Bounce* message);

}  // namespace ttv::ball
