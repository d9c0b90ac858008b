// Generic seeded RANSAC (Fischler and Bolles 1981) with the adaptive stopping rule
// N = log(1 - confidence) / log(1 - w^s) and a final refit on all inliers.
//
// An Estimator provides:
//   using Model = ...;
//   static constexpr int kSampleSize = s;
//   std::optional<Model> Fit(std::span<const size_t> indices) const;   // minimal or larger set
//   double Residual(const Model& model, size_t index) const;           // same unit as max_error
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <optional>
#include <random>
#include <span>
#include <vector>

#include "core/status.h"

namespace ttv {

struct RansacOptions {
  double max_error = 3.0;      // inlier threshold, in the estimator's residual unit
  double confidence = 0.999;   // probability of drawing one all-inlier sample
  int min_iterations = 1;
  int max_iterations = 1000;
  uint64_t seed = 0;           // same seed and data, same answer

  Status Check() const {
    TTV_OPTION_GT(max_error, 0.0);
    TTV_OPTION_GT(confidence, 0.0);
    TTV_OPTION_LT(confidence, 1.0);
    TTV_OPTION_GE(min_iterations, 1);
    TTV_OPTION_GE(max_iterations, min_iterations);
    return Status::Ok();
  }
};

template <typename Model>
struct RansacResult {
  std::optional<Model> model;  // empty when no sample produced a model
  std::vector<char> inliers;   // one flag per datum
  size_t num_inliers = 0;
  int iterations = 0;
};

// Number of iterations after which an all-inlier sample has been drawn with `confidence`.
inline int RansacRequiredIterations(double inlier_ratio,
                                    int sample_size,
                                    double confidence,
                                    int max_iterations) {
  const double all_inlier = std::pow(inlier_ratio, sample_size);
  if (all_inlier >= 1.0) return 1;
  if (all_inlier <= 0.0) return max_iterations;
  const double needed = std::log(1.0 - confidence) / std::log(1.0 - all_inlier);
  return static_cast<int>(std::min<double>(std::ceil(needed), max_iterations));
}

template <typename Estimator>
RansacResult<typename Estimator::Model> Ransac(const RansacOptions& options,
                                               const Estimator& estimator,
                                               size_t num_data) {
  using Model = typename Estimator::Model;
  constexpr size_t kSample = static_cast<size_t>(Estimator::kSampleSize);
  RansacResult<Model> best;
  best.inliers.assign(num_data, 0);
  if (num_data < kSample) return best;

  std::mt19937_64 rng(options.seed);
  std::vector<size_t> sample(kSample);
  std::vector<char> inliers(num_data);
  int required = options.max_iterations;
  int iteration = 0;
  while (iteration < std::max(options.min_iterations, std::min(required, options.max_iterations))) {
    ++iteration;
    // Draw kSample distinct indices (rejection; samples are tiny compared with the data).
    for (size_t k = 0; k < kSample; ++k) {
      size_t candidate;
      do {
        candidate = std::uniform_int_distribution<size_t>(0, num_data - 1)(rng);
      } while (std::find(sample.begin(), sample.begin() + static_cast<long>(k), candidate) !=
               sample.begin() + static_cast<long>(k));
      sample[k] = candidate;
    }
    const std::optional<Model> model = estimator.Fit(std::span<const size_t>(sample));
    if (!model) continue;
    size_t count = 0;
    for (size_t i = 0; i < num_data; ++i) {
      inliers[i] = estimator.Residual(*model, i) <= options.max_error;
      count += inliers[i];
    }
    if (count > best.num_inliers || !best.model) {
      best.model = model;
      best.inliers = inliers;
      best.num_inliers = count;
      required = RansacRequiredIterations(static_cast<double>(count) / num_data,
                                          static_cast<int>(kSample), options.confidence,
                                          options.max_iterations);
    }
  }
  best.iterations = iteration;
  if (!best.model || best.num_inliers < kSample) return best;

  // Refit on the consensus set; keep the refit only if it does not lose inliers.
  std::vector<size_t> consensus;
  consensus.reserve(best.num_inliers);
  for (size_t i = 0; i < num_data; ++i) {
    if (best.inliers[i]) consensus.push_back(i);
  }
  if (const std::optional<Model> refit = estimator.Fit(std::span<const size_t>(consensus))) {
    size_t count = 0;
    for (size_t i = 0; i < num_data; ++i) {
      inliers[i] = estimator.Residual(*refit, i) <= options.max_error;
      count += inliers[i];
    }
    if (count >= best.num_inliers) {
      best.model = refit;
      best.inliers = inliers;
      best.num_inliers = count;
    }
  }
  return best;
}

}  // namespace ttv
