// Live GenICam cameras through Aravis (GigE Vision, USB3 Vision): the FrameSource of type aravis.
//
// One camera thread per SourceOptions::cameras entry connects (by IP address, serial number or
// Aravis device id), applies the entry's settings where the camera has the feature (a setting the
// camera lacks is logged and skipped; a value it rejects puts it in state ERROR with the reason),
// and polls its stream. Every frame's camera timestamp is mapped onto the host's realtime clock
// and moved to the end of exposure (capture/clock_mapper.h); the frames of all cameras are grouped
// into frame sets (capture/frame_set_assembler.h), in rig order, with an empty slot for a camera
// that had no frame for that set.
//
// Images: CV_8UC1 for mono8 and bayer_rg8 rig cameras (the mosaic as delivered), CV_8UC3 BGR for
// bgr8 ones (RGB8 and BGR8 converted, Mono8 expanded, BayerRG8 demosaiced). A camera whose image
// size differs from its rig.yaml size is in state ERROR (the calibration would not fit).
//
// Health: STARTING from the connection to the first frame, STREAMING, STALLED when connected but
// no frame came for 3 periods (at least 0.5 s), DISCONNECTED when the camera is absent or was lost
// (no frame for 1 s, at least 5 periods, in free or software trigger mode; with the Line0 trigger,
// which may just have stopped, no answer to a GVCP discovery once a second while stalled; or
// Aravis' control-lost signal), ERROR when it rejects a setting or delivers images that do not
// fit its rig camera (retried every 5 s). Absent and lost cameras are retried in the background
// about every second (GigE addresses are probed with a GVCP discovery packet first, which takes
// milliseconds where opening an absent camera takes Aravis 2.5 s); the other cameras keep
// streaming meanwhile. frames_dropped counts bad buffers, gaps in the frame ids, and frames that
// came too late for their set or were not read in time (the newest 4 sets are kept).
//
// No GLib main loop is needed: streams are polled with arv_stream_timeout_pop_buffer, and every
// Aravis call for a camera is made from that camera's thread (SetControl hands its request over).
#pragma once

#include <memory>

#include "capture/frame_source.h"

namespace ttv {

// Opens the rig.yaml of options.rig and starts one thread per options.cameras entry. Fails on bad
// options, a camera name that the rig lacks, or a camera that is present but rejects a requested
// setting at its first connection (the error names the entry and the setting); a camera that is
// absent does not fail it (it shows as disconnected and is retried). Built without Aravis
// (ARAVIS_ENABLED off), it fails with a message saying so.
Result<std::unique_ptr<FrameSource>> CreateAravisSource(const SourceOptions& options);

}  // namespace ttv
