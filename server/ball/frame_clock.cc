#include "ball/frame_clock.h"

#include <algorithm>
#include <cmath>
#include <vector>

namespace ttv::ball {

Status FrameClockOptions::Check() const {
  TTV_OPTION_GE(window, 3);
  TTV_OPTION_GE(min_samples, 3);
  TTV_OPTION_GT(max_jitter_fraction, 0.0);
  TTV_OPTION_LE(max_jitter_fraction, 0.5);
  TTV_OPTION_GT(max_gap_s, 0.0);
  return Status::Ok();
}

int64_t FrameClock::Add(int64_t timestamp_ns) {
  if (!stamps_.empty() &&
      (timestamp_ns < stamps_.back().ns ||
       static_cast<double>(timestamp_ns - stamps_.back().ns) * 1e-9 > options_.max_gap_s)) {
    stamps_.clear();
    regular_ = false;
    period_s_ = 0.0;
  }
  if (stamps_.empty()) {
    origin_ns_ = timestamp_ns;
    stamps_.push_back({0, timestamp_ns});
    return 0;
  }
  const Stamp& last = stamps_.back();
  const double dt = static_cast<double>(timestamp_ns - last.ns) * 1e-9;
  if (period_s_ <= 0.0) {
    // The first periods: the median of the differences so far.
    std::vector<double> differences;
    for (size_t i = 1; i < stamps_.size(); ++i) {
      differences.push_back(static_cast<double>(stamps_[i].ns - stamps_[i - 1].ns) * 1e-9);
    }
    differences.push_back(dt);
    std::nth_element(differences.begin(), differences.begin() + differences.size() / 2,
                     differences.end());
    const double median = differences[differences.size() / 2];
    if (stamps_.size() + 1 >= 4 && median > 0.0) {
      period_s_ = median;
      // Re-index what came before on this period.
      for (size_t i = 1; i < stamps_.size(); ++i) {
        const double d = static_cast<double>(stamps_[i].ns - stamps_[i - 1].ns) * 1e-9;
        stamps_[i].index = stamps_[i - 1].index + std::max<int64_t>(1, std::llround(d / median));
      }
    }
  }
  const int64_t step =
      period_s_ > 0.0 ? std::max<int64_t>(1, std::llround(dt / period_s_)) : int64_t{1};
  stamps_.push_back({stamps_.back().index + step, timestamp_ns});
  while (static_cast<int>(stamps_.size()) > options_.window) stamps_.pop_front();
  Fit();
  return stamps_.back().index;
}

void FrameClock::Fit() {
  regular_ = false;
  if (stamps_.size() < 4 || period_s_ <= 0.0) return;
  const double n = static_cast<double>(stamps_.size());
  const double k0 = static_cast<double>(stamps_.front().index);
  double sk = 0, st = 0, skk = 0, skt = 0;
  for (const Stamp& s : stamps_) {
    const double k = static_cast<double>(s.index) - k0;
    const double t = static_cast<double>(s.ns - origin_ns_) * 1e-9;
    sk += k;
    st += t;
    skk += k * k;
    skt += k * t;
  }
  const double denominator = n * skk - sk * sk;
  if (!(denominator > 0.0)) return;
  const double period = (n * skt - sk * st) / denominator;
  if (!(period > 0.0) || !std::isfinite(period)) return;
  const double offset = (st - period * sk) / n - period * k0;
  double sum = 0.0;
  for (const Stamp& s : stamps_) {
    const double r = static_cast<double>(s.ns - origin_ns_) * 1e-9 -
                     (offset + period * static_cast<double>(s.index));
    sum += r * r;
  }
  period_s_ = period;
  offset_s_ = offset;
  jitter_s_ = std::sqrt(sum / n);
  regular_ = options_.enabled && static_cast<int>(stamps_.size()) >= options_.min_samples &&
             jitter_s_ <= options_.max_jitter_fraction * period_s_;
}

int64_t FrameClock::Regular(int64_t index, int64_t raw_ns) const {
  if (!regular_) return raw_ns;
  const double t = offset_s_ + period_s_ * static_cast<double>(index);
  const int64_t regular_ns = origin_ns_ + static_cast<int64_t>(std::llround(t * 1e9));
  // A stamp far off the clock (a frame out of step) keeps its own time.
  return std::abs(static_cast<double>(regular_ns - raw_ns)) * 1e-9 <= 0.5 * period_s_ ? regular_ns
                                                                                       : raw_ns;
}

}  // namespace ttv::ball
