// The classifier's input (racket seed paper, section 3.4): the racket's pose over the last 30
// frames, (x, y, z, a, b, c) per frame, positions relative to the last frame's.
//
// Beyond the paper: the window is resampled by time, not taken frame by frame. Its 30 samples
// are `period_s` apart (1/150 s: the paper's 30 frames at 150 fps, 0.193 s) and end at the
// instant asked for, each interpolated between the two poses around it (position linearly,
// normal by normalised lerp), so rigs at 100, 150 or 200 fps give the same window for the same
// motion and share one model.
//
// Layout, frame-major as the MLP expects (stroke/mlp.h): value i is sample i / k's component
// i % k, oldest sample first, with k = 6 (x, y, z relative to the last sample, metres; the unit
// normal a, b, c), 3 (position only) or 3 (normal only), for the paper's Table 2 variants.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <span>
#include <string_view>

#include "core/status.h"

namespace ttv::stroke {

struct PoseSample {
  int64_t timestamp_ns = 0;
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  // m, table frame
  Eigen::Vector3d normal = Eigen::Vector3d::UnitX();   // unit, out of the red face
};

// kPoseContact: the 6D window followed by the contact's quantities (stroke/contact.h,
// ContactFeatures, measured at the window's end); kContact: those alone (issue 27).
enum class WindowFeatures { kPose, kPosition, kOrientation, kPoseContact, kContact };
// pose | position | orientation | pose+contact | contact
bool ParseWindowFeatures(std::string_view text, WindowFeatures* features);
const char* WindowFeaturesName(WindowFeatures features);
int ValuesPerSample(WindowFeatures features);  // 6, 3, 3, 6, 0
constexpr int kContactFeatures = 10;           // stroke/contact.h

struct WindowOptions {
  int samples = 30;
  double period_s = 1.0 / 150.0;
  double max_gap_s = 0.05;  // a sample time between two poses farther apart than this: no window
  WindowFeatures features = WindowFeatures::kPose;

  int size() const {
    const bool contact = features == WindowFeatures::kPoseContact || features == WindowFeatures::kContact;
    return samples * ValuesPerSample(features) + (contact ? kContactFeatures : 0);
  }
  // The features of a classifier with `inputs` inputs over this window's samples (pose,
  // pose+contact or contact), if any.
  std::optional<WindowFeatures> FeaturesFor(int inputs) const;
  Status Check() const;
};

// The window ending at `end_ns` from `poses` (strictly increasing timestamps). Empty when the
// poses do not cover [end - (samples - 1) period, end] without a gap over max_gap_s, or, with
// the contact's quantities, when they cannot be measured there.
std::optional<Eigen::VectorXf> MakeWindow(const WindowOptions& options,
                                          std::span<const PoseSample> poses,
                                          int64_t end_ns);

}  // namespace ttv::stroke
