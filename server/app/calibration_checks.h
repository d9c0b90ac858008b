// Checks made when a calibration session starts, so that a session that cannot succeed is
// refused with the reason instead of collecting nothing until its time limit.
#pragma once

#include "calib/session.h"
#include "core/rig.h"
#include "core/status.h"

namespace ttv {

// The board's squares must be large enough for the detector in the session's cameras: above the
// table for the extrinsics and table steps, and laid flat at every placement for the table step.
Status CheckBoardSize(const calib::SessionOptions& options, const Rig& rig);

}  // namespace ttv
