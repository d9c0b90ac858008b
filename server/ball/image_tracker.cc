#include "ball/image_tracker.h"

#include <algorithm>
#include <cmath>

namespace ttv::ball {
namespace {

constexpr int kMinLearnt = 8;    // learnt values are used from this many samples on
constexpr double kLearnRate = 0.08;
constexpr int kLostMemory = 3;   // frames a lost confirmed track can leave an heir

double Gauss(double x, double sigma) { return std::exp(-0.5 * x * x / (sigma * sigma)); }

}  // namespace

Status ImageTrackerOptions::Check() const {
  TTV_OPTION_GT(min_width_px, 0.0);
  TTV_OPTION_GT(max_width_px, min_width_px);
  TTV_OPTION_GT(max_streak_px, 0.0);
  TTV_OPTION_GE(min_fill, 0.0);
  TTV_OPTION_LE(min_fill, 1.0);
  TTV_OPTION_GT(max_step_fraction, 0.0);
  TTV_OPTION_LE(max_step_fraction, 1.0);
  TTV_OPTION_GE(min_step_widths, 0.0);
  TTV_OPTION_GE(min_alignment, 0.0);
  TTV_OPTION_LT(min_alignment, 1.0);
  TTV_OPTION_GE(max_misses, 0);
  TTV_OPTION_GE(learn_after_hits, 2);
  TTV_OPTION_GE(min_confidence, 0.0);
  TTV_OPTION_LE(min_confidence, 1.0);
  return Status::Ok();
}

ImageTracker::ImageTracker(const ImageTrackerOptions& options, int image_width)
    : options_(options), image_width_(image_width) {}

double ImageTracker::Appearance(const MotionBlob& b) const {
  double a = 1.0;
  const double chroma = std::abs(b.cb) + std::abs(b.cr);
  switch (options_.colour) {
    case ImageTrackerOptions::Colour::kWhite:
      a *= chroma <= 0.12 * b.luma + 8.0 ? 1.0 : Gauss(chroma - 0.12 * b.luma - 8.0, 6.0);
      break;
    case ImageTrackerOptions::Colour::kOrange:
      a *= b.cr >= 12.0 && b.cb < 0.0 ? 1.0 : Gauss(std::max(12.0 - b.cr, b.cb), 6.0);
      break;
    case ImageTrackerOptions::Colour::kAny: break;
  }
  if (learnt_.samples >= kMinLearnt) {
    a *= Gauss(b.width_px - learnt_.width_px, 0.3 * learnt_.width_px + 1.0);
    if (b.contrast < learnt_.contrast) {
      a *= Gauss(learnt_.contrast - b.contrast, 0.35 * learnt_.contrast + 4.0);
    }
    if (options_.colour != ImageTrackerOptions::Colour::kAny) {
      a *= Gauss(std::hypot(b.cb - learnt_.cb, b.cr - learnt_.cr), 6.0 + 0.05 * learnt_.luma);
    }
  }
  return a;
}

double ImageTracker::PairAgreement(const MotionBlob& a, const MotionBlob& b,
                                   const Eigen::Vector2d& step, double frames) const {
  const double per_frame = step.norm() / frames;
  const double width = 0.5 * (a.width_px + b.width_px);
  if (per_frame < std::max(1.5, options_.min_step_widths * width)) return 0.0;
  if (per_frame > options_.max_step_fraction * image_width_) return 0.0;
  const Eigen::Vector2d dir = step / step.norm();
  double agreement = Gauss(a.width_px - b.width_px, 0.3 * width + 1.0);
  for (const MotionBlob* x : {&a, &b}) {
    const double elong = x->length_px - x->width_px;
    // A streak no longer than the step (the exposure is within the frame period)...
    if (elong > 1.2 * per_frame + 4.0) return 0.0;
    // ...along the step...
    if (elong > 2.5) {
      const double c = std::abs(x->axis.dot(dir));
      if (c < options_.min_alignment) return 0.0;
      agreement *= 0.5 + 0.5 * (c - options_.min_alignment) / (1.0 - options_.min_alignment);
    }
    // ...and as long as the exposure makes it.
    if (learnt_.samples >= kMinLearnt && learnt_.exposure_fraction > 0.0) {
      const double expected = learnt_.exposure_fraction * per_frame;
      agreement *= Gauss(elong - expected, 0.3 * expected + 3.0);
    }
  }
  return agreement;
}

std::optional<Eigen::Vector2d> ImageTracker::Predicted(uint64_t frame) const {
  for (const Track& t : tracks_) {
    if (t.id != ball_track_ || !t.confirmed) continue;
    return t.blobs.back().centre + t.velocity * static_cast<double>(frame - t.frames.back());
  }
  return std::nullopt;
}

void ImageTracker::Learn(const Track& t) {
  const MotionBlob& b = t.blobs.back();
  const double r = learnt_.samples == 0 ? 1.0 : std::max(kLearnRate, 1.0 / (learnt_.samples + 1));
  auto mix = [r](double* value, double x) { *value += r * (x - *value); };
  mix(&learnt_.width_px, b.width_px);
  mix(&learnt_.contrast, b.contrast);
  mix(&learnt_.luma, b.luma);
  mix(&learnt_.cb, b.cb);
  mix(&learnt_.cr, b.cr);
  const double per_frame = t.velocity.norm();
  if (per_frame > 4.0) {
    const double f = std::clamp((b.length_px - b.width_px) / per_frame, 0.0, 1.0);
    if (learnt_.exposure_fraction <= 0.0) {
      learnt_.exposure_fraction = std::max(f, 1e-3);
    } else {
      mix(&learnt_.exposure_fraction, f);
    }
  }
  ++learnt_.samples;
}

std::vector<TrackedBlob> ImageTracker::Update(uint64_t frame, const std::vector<MotionBlob>& blobs) {
  // Blobs that could be a ball at all.
  std::vector<size_t> eligible;
  std::vector<double> appearance(blobs.size(), 0.0);
  for (size_t i = 0; i < blobs.size(); ++i) {
    const MotionBlob& b = blobs[i];
    if (b.width_px < options_.min_width_px || b.width_px > options_.max_width_px ||
        b.length_px > options_.max_streak_px || b.fill < options_.min_fill) {
      continue;
    }
    appearance[i] = Appearance(b);
    if (appearance[i] > 0.05) eligible.push_back(i);
  }

  // Candidate links: (track, blob, priority, agreement).
  struct Link {
    size_t track, blob;
    int tier;  // 0: a confirmed track's gated blob, 1: a confirmed track turning, 2: others
    double score;
  };
  std::vector<Link> links;
  const double max_step = options_.max_step_fraction * image_width_;
  for (size_t ti = 0; ti < tracks_.size(); ++ti) {
    const Track& t = tracks_[ti];
    const MotionBlob& last = t.blobs.back();
    const double gap = static_cast<double>(frame - t.frames.back());
    const bool moving = t.blobs.size() >= 2;
    const Eigen::Vector2d predicted = last.centre + t.velocity * gap;
    const double speed = t.velocity.norm();
    for (size_t i : eligible) {
      const MotionBlob& b = blobs[i];
      const Eigen::Vector2d step = b.centre - last.centre;
      if (step.norm() > max_step * gap) continue;
      const double agree = PairAgreement(last, b, step, gap);
      if (agree <= 0.05) continue;
      double score = agree * appearance[i];
      int tier = 2;
      if (moving) {
        const double gate = 4.0 + 0.3 * speed * gap + b.width_px;
        const double miss = (b.centre - predicted).norm();
        if (miss <= gate) {
          score *= 0.5 + 0.5 * Gauss(miss, 0.5 * gate);
          tier = t.confirmed ? 0 : 2;
        } else if (t.confirmed && step.norm() <= 1.6 * speed * gap + 3.0 * b.width_px + 6.0 &&
                   score >= 0.4) {
          tier = 1;  // a bounce or a hit: the ball turned near where it was
        } else {
          continue;
        }
      }
      links.push_back({ti, i, tier, score * (0.5 + 0.5 * t.quality)});
    }
  }
  std::sort(links.begin(), links.end(), [](const Link& a, const Link& b) {
    return a.tier != b.tier ? a.tier < b.tier : a.score > b.score;
  });
  std::vector<int> blob_track(blobs.size(), -1);
  std::vector<bool> track_taken(tracks_.size(), false);
  std::vector<double> link_score(blobs.size(), 0.0);
  for (const Link& l : links) {
    if (blob_track[l.blob] >= 0 || track_taken[l.track]) continue;
    blob_track[l.blob] = static_cast<int>(l.track);
    track_taken[l.track] = true;
    link_score[l.blob] = l.score;
  }

  // Extend the linked tracks; age the others.
  std::vector<int> blob_of_track(tracks_.size(), -1);
  for (size_t i = 0; i < blobs.size(); ++i) {
    if (blob_track[i] >= 0) blob_of_track[static_cast<size_t>(blob_track[i])] = static_cast<int>(i);
  }
  std::vector<Track> next;
  std::vector<std::optional<size_t>> next_blob;
  for (size_t ti = 0; ti < tracks_.size(); ++ti) {
    Track t = std::move(tracks_[ti]);
    if (blob_of_track[ti] >= 0) {
      const size_t i = static_cast<size_t>(blob_of_track[ti]);
      const double gap = static_cast<double>(frame - t.frames.back());
      const Eigen::Vector2d step = blobs[i].centre - t.blobs.back().centre;
      const bool smooth = t.blobs.size() >= 2 && (step / gap - t.velocity).norm() <=
                                                     4.0 + 0.3 * t.velocity.norm() + blobs[i].width_px;
      t.velocity = step / gap;
      t.frames.push_back(frame);
      t.blobs.push_back(blobs[i]);
      const double n = static_cast<double>(std::min<size_t>(t.blobs.size(), 6));
      t.quality += (link_score[i] - t.quality) / n;
      t.misses = 0;
      if (!t.confirmed && ((smooth && t.blobs.size() >= 3) || (t.heir && t.blobs.size() >= 2))) {
        t.confirmed = true;
      }
      if (t.blobs.size() > 8) {
        t.blobs.erase(t.blobs.begin());
        t.frames.erase(t.frames.begin());
      }
      next.push_back(std::move(t));
      next_blob.push_back(i);
      continue;
    }
    ++t.misses;
    const int allowed = t.confirmed ? options_.max_misses : 1;
    if (t.misses <= allowed) {
      next.push_back(std::move(t));
      next_blob.push_back(std::nullopt);
    } else if (t.confirmed) {
      lost_.push_back(std::move(t));
    }
  }
  lost_.erase(std::remove_if(lost_.begin(), lost_.end(),
                             [&](const Track& t) { return frame - t.frames.back() > kLostMemory; }),
              lost_.end());
  // New tracks from the blobs no track took.
  for (size_t i : eligible) {
    if (blob_track[i] >= 0) continue;
    Track t;
    t.id = next_id_++;
    t.frames.push_back(frame);
    t.blobs.push_back(blobs[i]);
    t.quality = 0.5 * appearance[i];
    for (const Track& l : lost_) {
      const double gap = static_cast<double>(frame - l.frames.back());
      const double reach = 1.6 * l.velocity.norm() * gap + 3.0 * blobs[i].width_px + 10.0;
      if ((blobs[i].centre - l.blobs.back().centre).norm() <= reach) t.heir = true;
    }
    next.push_back(std::move(t));
    next_blob.push_back(i);
  }
  tracks_ = std::move(next);

  // The marked ball: the current ball track if it goes on, else the best confirmed track.
  std::vector<TrackedBlob> out(blobs.size());
  for (size_t i = 0; i < blobs.size(); ++i) out[i].blob = blobs[i];
  int best = -1;
  double best_rank = 0.0;
  for (size_t ti = 0; ti < tracks_.size(); ++ti) {
    const Track& t = tracks_[ti];
    if (!next_blob[ti]) continue;
    TrackedBlob& o = out[*next_blob[ti]];
    o.track_id = t.id;
    if (t.blobs.size() >= 2) o.velocity_px = t.velocity;
    const double hits = static_cast<double>(t.blobs.size());
    o.confidence = std::clamp(t.quality * std::min(1.0, (hits + (t.heir ? 1.0 : 0.0)) / 4.0), 0.0, 1.0);
    if (!t.confirmed) o.confidence *= 0.5;
    if (!t.confirmed || o.confidence < options_.min_confidence) continue;
    const double rank = o.confidence * hits + (t.id == ball_track_ ? 100.0 : 0.0);
    if (best < 0 || rank > best_rank) {
      best = static_cast<int>(ti);
      best_rank = rank;
    }
  }
  if (best >= 0) {
    const Track& t = tracks_[static_cast<size_t>(best)];
    out[*next_blob[static_cast<size_t>(best)]].is_ball = true;
    ball_track_ = t.id;
    if (static_cast<int>(t.blobs.size()) >= options_.learn_after_hits) Learn(t);
  }
  std::stable_sort(out.begin(), out.end(), [](const TrackedBlob& a, const TrackedBlob& b) {
    return a.is_ball != b.is_ball ? a.is_ball : a.confidence > b.confidence;
  });
  return out;
}

}  // namespace ttv::ball
