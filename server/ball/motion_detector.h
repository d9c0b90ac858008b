// The motion method of ball detection, for real footage: compressed video, broadcast views,
// phones, webcams and monochrome industrial cameras, with no per-venue thresholds.
//
// Per frame: the luma (BGR and mono8 at full resolution, a Bayer mosaic per 2x2 cell), the
// pixels at least `motion_min_contrast` brighter than in both of two earlier frames (a
// three-frame difference: what is bright now where it was not before; still things and the
// trailing edges of slow ones cancel). The earlier frames are k and 2k back, k = the frame rate
// over 50 Hz rounded (at least 1), so that even at 240 Hz the ball has left its old place; their connected blobs with brightness-weighted moments
// (centre = the streak's middle, axis, length, width, fill) and mean colour. The per-camera 2D
// track (ball/image_tracker.h) then says which blob is the ball. Candidates are the blobs on a
// track, the marked ball first; a blob's centre is the streak's middle, moved to its leading
// end along the track's motion with shadow correction on.
#pragma once

#include <memory>

#include "ball/detector.h"
#include "ball/image_tracker.h"

namespace ttv::ball {

// The motion method behind BallDetector::Create (options.method == kMotion).
std::unique_ptr<BallDetector> CreateMotionDetector(const BallDetectorOptions& options,
                                                   PixelFormat format, int width, int height,
                                                   double frame_rate_hz);

}  // namespace ttv::ball
