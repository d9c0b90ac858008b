// Replays an MCAP recording made with `images: lossless` (record/recorder.h) as a frame source:
// exactly the frame sets logged on /frame_sets, in order, each with every camera's RAW image of
// that frame (CameraImage.frame == FrameSetRecord.frame); a camera without a lossless image in the
// recording gives an empty image and timestamp -1. SourceFrameSet.frame is the recorded frame-set
// number (so that a replay's results name the same frames), counting on from the last one when
// looping. The rig comes from the recording's rig.yaml attachment. The recording is streamed chunk
// by chunk, never loaded whole; one that was never closed (a killed server) replays up to its
// last complete chunk.
//
// realtime = false: frame sets as fast as they are taken, with their recorded timestamps.
// realtime = true: paced at the recorded intervals (of FrameSetRecord.received_ns) and shifted
// onto the host clock. loop: starts again at the end, shifted by the recording's length so that
// time never goes back.
#pragma once

#include <memory>

#include "capture/frame_source.h"
#include "core/status.h"

namespace ttv {

// Fails, naming the file, when it is not a recording, has no rig.yaml attachment, no frame sets
// or no lossless images.
Result<std::unique_ptr<FrameSource>> CreateReplaySource(const SourceOptions& options);

}  // namespace ttv
