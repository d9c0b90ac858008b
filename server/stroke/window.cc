#include "stroke/window.h"

#include <algorithm>
#include <cmath>

#include "core/enum_names.h"
#include "stroke/contact.h"

namespace ttv::stroke {

namespace {
constexpr auto kWindowFeatures = MakeEnumNames<WindowFeatures>({{WindowFeatures::kPose, "pose"},
                                                                {WindowFeatures::kPosition, "position"},
                                                                {WindowFeatures::kOrientation, "orientation"},
                                                                {WindowFeatures::kPoseContact, "pose+contact"},
                                                                {WindowFeatures::kContact, "contact"}});
}  // namespace

bool ParseWindowFeatures(std::string_view text, WindowFeatures* features) {
  return kWindowFeatures.Parse(text, features);
}

const char* WindowFeaturesName(WindowFeatures features) { return kWindowFeatures.Name(features, "pose").data(); }

int ValuesPerSample(WindowFeatures features) {
  switch (features) {
    case WindowFeatures::kPose:
    case WindowFeatures::kPoseContact: return 6;
    case WindowFeatures::kPosition:
    case WindowFeatures::kOrientation: return 3;
    case WindowFeatures::kContact: return 0;
  }
  return 6;
}

std::optional<WindowFeatures> WindowOptions::FeaturesFor(int inputs) const {
  for (const WindowFeatures f : {WindowFeatures::kPose, WindowFeatures::kPoseContact, WindowFeatures::kContact}) {
    WindowOptions o = *this;
    o.features = f;
    if (o.size() == inputs) return f;
  }
  return std::nullopt;
}

Status WindowOptions::Check() const {
  TTV_OPTION_GE(samples, 2);
  TTV_OPTION_GT(period_s, 0.0);
  TTV_OPTION_GT(max_gap_s, 0.0);
  return Status::Ok();
}

std::optional<Eigen::VectorXf> MakeWindow(const WindowOptions& options,
                                          std::span<const PoseSample> poses,
                                          int64_t end_ns) {
  if (poses.size() < 2) return std::nullopt;
  const int n = options.samples;
  const double period_ns = options.period_s * 1e9;
  const double max_gap_ns = options.max_gap_s * 1e9;
  std::vector<PoseSample> resampled(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) {
    const double t = static_cast<double>(end_ns) - (n - 1 - i) * period_ns;
    // The first pose at or after t.
    const auto after = std::lower_bound(poses.begin(), poses.end(), t, [](const PoseSample& p, double time) {
      return static_cast<double>(p.timestamp_ns) < time;
    });
    if (after == poses.end()) {
      // Only the last pose itself may stand for an instant a hair after it.
      if (t - static_cast<double>(poses.back().timestamp_ns) > 1.0) return std::nullopt;
      resampled[static_cast<size_t>(i)] = poses.back();
      continue;
    }
    if (static_cast<double>(after->timestamp_ns) == t || (after == poses.begin() && static_cast<double>(after->timestamp_ns) - t <= 1.0)) {
      resampled[static_cast<size_t>(i)] = *after;
      continue;
    }
    if (after == poses.begin()) return std::nullopt;
    const PoseSample& a = *(after - 1);
    const PoseSample& b = *after;
    const double gap = static_cast<double>(b.timestamp_ns - a.timestamp_ns);
    if (gap > max_gap_ns) return std::nullopt;
    const double s = (t - static_cast<double>(a.timestamp_ns)) / gap;
    PoseSample& out = resampled[static_cast<size_t>(i)];
    out.position = (1.0 - s) * a.position + s * b.position;
    const Eigen::Vector3d normal = (1.0 - s) * a.normal + s * b.normal;
    out.normal = normal.norm() > 1e-9 ? normal.normalized() : (s < 0.5 ? a.normal : b.normal);
  }
  const int k = ValuesPerSample(options.features);
  Eigen::VectorXf window(options.size());
  if (options.features == WindowFeatures::kPoseContact || options.features == WindowFeatures::kContact) {
    const std::optional<ContactQuantities> contact = MeasureContact(ContactOptions{}, poses, end_ns);
    if (!contact) return std::nullopt;
    const std::array<float, kContactFeatures> values = ContactFeatures(*contact);
    for (int c = 0; c < kContactFeatures; ++c) window[n * k + c] = values[static_cast<size_t>(c)];
  }
  const Eigen::Vector3d last = resampled.back().position;
  for (int i = 0; i < n; ++i) {
    const PoseSample& p = resampled[static_cast<size_t>(i)];
    const Eigen::Vector3d relative = p.position - last;
    int j = i * k;
    const WindowFeatures f = options.features;
    if (f == WindowFeatures::kPose || f == WindowFeatures::kPoseContact || f == WindowFeatures::kPosition) {
      for (int c = 0; c < 3; ++c) window[j++] = static_cast<float>(relative[c]);
    }
    if (f == WindowFeatures::kPose || f == WindowFeatures::kPoseContact || f == WindowFeatures::kOrientation) {
      for (int c = 0; c < 3; ++c) window[j++] = static_cast<float>(p.normal[c]);
    }
  }
  return window;
}

}  // namespace ttv::stroke
