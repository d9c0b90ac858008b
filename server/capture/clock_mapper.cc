#include "capture/clock_mapper.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace ttv {

Status ClockMapperOptions::Check() const {
  TTV_OPTION_GT(bucket_ns, 0);
  TTV_OPTION_GE(window_ns, bucket_ns);
  TTV_OPTION_GT(drift_bucket_ns, 0);
  TTV_OPTION_GE(drift_window_ns, drift_bucket_ns);
  TTV_OPTION_GE(min_drift_buckets, 2);
  TTV_OPTION_GE(max_drift_ppm, 0.0);
  TTV_OPTION_GT(jump_ns, 0);
  TTV_OPTION_GE(jump_count, 1);
  return Status::Ok();
}

ClockMapper::ClockMapper(const ClockMapperOptions& options) : options_(options) {
  const Status status = options_.Check();
  TTV_CHECK(status.ok()) << "ClockMapperOptions: " << status.ToString();
}

void ClockMapper::Reset() {
  buckets_.clear();
  drift_buckets_.clear();
  slope_ = 0.0;
  intercept_ = 0;
  reference_ns_ = 0;
  above_ = 0;
  samples_ = 0;
  have_output_ = false;
}

int64_t ClockMapper::OffsetAt(int64_t camera_end_ns) const {
  if (buckets_.empty()) return 0;
  return intercept_ + static_cast<int64_t>(std::llround(
                          slope_ * static_cast<double>(camera_end_ns - reference_ns_)));
}

void ClockMapper::AddTo(std::deque<Bucket>* buckets,
                        int64_t bucket_ns,
                        int64_t window_ns,
                        int64_t camera_end_ns,
                        int64_t arrival_ns) {
  const int64_t offset = arrival_ns - camera_end_ns;
  const int64_t index =
      arrival_ns >= 0 ? arrival_ns / bucket_ns : (arrival_ns - bucket_ns + 1) / bucket_ns;
  if (buckets->empty() || index > buckets->back().index) {
    buckets->push_back({index, offset, camera_end_ns});
  } else if (offset < buckets->back().min_offset) {
    buckets->back().min_offset = offset;
    buckets->back().camera_ns = camera_end_ns;
  }
  const int64_t keep = (window_ns + bucket_ns - 1) / bucket_ns;
  while (buckets->size() > 1 && buckets->front().index <= buckets->back().index - keep) {
    buckets->pop_front();
  }
}

void ClockMapper::AddSample(int64_t camera_end_ns, int64_t arrival_ns) {
  AddTo(&buckets_, options_.bucket_ns, options_.window_ns, camera_end_ns, arrival_ns);
  if (options_.fit_drift) {
    AddTo(&drift_buckets_, options_.drift_bucket_ns, options_.drift_window_ns, camera_end_ns,
          arrival_ns);
  }
  ++samples_;
  Fit();
}

void ClockMapper::Fit() {
  reference_ns_ = buckets_.back().camera_ns;
  // The drift: least-squares slope of the complete long buckets' minima against camera time (the
  // newest bucket is still filling: its minimum is noisy).
  slope_ = 0.0;
  const size_t complete = drift_buckets_.empty() ? 0 : drift_buckets_.size() - 1;
  if (static_cast<int>(complete) >= options_.min_drift_buckets) {
    const int64_t x0 = drift_buckets_.front().camera_ns;
    const int64_t y0 = drift_buckets_.front().min_offset;
    double mean_x = 0.0, mean_y = 0.0;
    for (size_t i = 0; i < complete; ++i) {
      mean_x += static_cast<double>(drift_buckets_[i].camera_ns - x0);
      mean_y += static_cast<double>(drift_buckets_[i].min_offset - y0);
    }
    mean_x /= static_cast<double>(complete);
    mean_y /= static_cast<double>(complete);
    double sxx = 0.0, sxy = 0.0;
    for (size_t i = 0; i < complete; ++i) {
      const double x = static_cast<double>(drift_buckets_[i].camera_ns - x0) - mean_x;
      const double y = static_cast<double>(drift_buckets_[i].min_offset - y0) - mean_y;
      sxx += x * x;
      sxy += x * y;
    }
    if (sxx > 0.0) {
      const double slope = sxy / sxx;
      if (std::abs(slope) * 1e6 <= options_.max_drift_ppm) slope_ = slope;
    }
  }
  // The offset: the lowest line of that slope that no short-window minimum lies below (arrivals
  // are never early).
  int64_t intercept = std::numeric_limits<int64_t>::max();
  for (const Bucket& b : buckets_) {
    const int64_t at_reference =
        b.min_offset - static_cast<int64_t>(
                           std::llround(slope_ * static_cast<double>(b.camera_ns - reference_ns_)));
    intercept = std::min(intercept, at_reference);
  }
  intercept_ = intercept;
}

int64_t ClockMapper::Map(int64_t camera_ns, int64_t arrival_ns, int64_t exposure_ns) {
  const int64_t camera_end_ns = camera_ns + exposure_ns;
  if (!buckets_.empty()) {
    const int64_t offset = arrival_ns - camera_end_ns;
    const int64_t estimate = OffsetAt(camera_end_ns);
    if (offset < estimate - options_.jump_ns) {
      ++resets_;
      Reset();
    } else if (offset > estimate + options_.jump_ns) {
      if (++above_ >= options_.jump_count) {
        ++resets_;
        Reset();
      }
    } else {
      above_ = 0;
    }
  }
  // A lone sample far above the estimate is a late frame: mapped, not learnt from.
  if (above_ == 0 || buckets_.empty()) AddSample(camera_end_ns, arrival_ns);
  int64_t out = camera_end_ns + OffsetAt(camera_end_ns);
  if (have_output_ && out <= last_output_ns_) out = last_output_ns_ + 1;
  last_output_ns_ = out;
  have_output_ = true;
  return out;
}

}  // namespace ttv
