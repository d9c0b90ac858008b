#include "ball/image_tracker.h"

#include <algorithm>
#include <cmath>

namespace ttv::ball {
namespace {

constexpr int kMinLearnt = 8;    // learnt values are used from this many samples on
constexpr double kLearnRate = 0.08;
constexpr int kLostMemory = 3;   // frames a lost confirmed track can leave an heir

double Gauss(double x, double sigma) { return std::exp(-0.5 * x * x / (sigma * sigma)); }

double Energy(const MotionBlob& b) { return b.contrast * b.length_px / std::max(b.width_px, 1.0); }

// How far chroma point c is off the segment from a to b: the L1 norm of c minus its nearest
// point on the segment.
double SegmentDistance(const Eigen::Vector2d& c, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  const Eigen::Vector2d ab = b - a;
  const double s = ab.squaredNorm() > 1e-9 ? std::clamp((c - a).dot(ab) / ab.squaredNorm(), 0.0, 1.0) : 0.0;
  return (c - (a + s * ab)).lpNorm<1>();
}

}  // namespace

Status ImageTrackerOptions::Check() const {
  TTV_OPTION_GT(min_width_px, 0.0);
  TTV_OPTION_GT(max_width_px, min_width_px);
  TTV_OPTION_GT(max_streak_px, 0.0);
  TTV_OPTION_GE(min_fill, 0.0);
  TTV_OPTION_LE(min_fill, 1.0);
  TTV_OPTION_GT(frame_rate_hz, 0.0);
  TTV_OPTION_GT(max_step_fraction, 0.0);
  TTV_OPTION_LE(max_step_fraction, 1.0);
  TTV_OPTION_GE(min_step_widths, 0.0);
  TTV_OPTION_GE(min_alignment, 0.0);
  TTV_OPTION_LT(min_alignment, 1.0);
  TTV_OPTION_GE(max_misses, 0);
  TTV_OPTION_GE(learn_after_hits, 2);
  TTV_OPTION_GE(revision_frames, 0);
  TTV_OPTION_GE(min_confidence, 0.0);
  TTV_OPTION_LE(min_confidence, 1.0);
  return Status::Ok();
}

ImageTracker::ImageTracker(const ImageTrackerOptions& options, int image_width)
    : options_(options), image_width_(image_width) {}

double ImageTracker::MaxStep() const { return options_.max_step_fraction * image_width_; }

double ImageTracker::Appearance(const MotionBlob& b) const {
  double a = 1.0;
  // A blurred or small ball is blended with what is behind it: its blob's chroma lies between
  // the ball's and the background's.
  const Eigen::Vector2d chroma(b.cb, b.cr), background(b.background_cb, b.background_cr);
  switch (options_.colour) {
    case ImageTrackerOptions::Colour::kWhite: {
      const double off = SegmentDistance(chroma, Eigen::Vector2d::Zero(), background);
      const double allowed = 0.12 * b.luma + 8.0;
      a *= off <= allowed ? 1.0 : Gauss(off - allowed, 4.0);
      break;
    }
    case ImageTrackerOptions::Colour::kOrange: {
      // Orange itself, or the background moved towards an orange of the blob's brightness
      // (chroma about (-0.46, 0.44) x luma) by at least a fifth of the way.
      const double own = b.cr >= 12.0 && b.cb < 0.0 ? 1.0 : Gauss(std::max(12.0 - b.cr, b.cb), 6.0);
      const Eigen::Vector2d orange = b.luma * Eigen::Vector2d(-0.46, 0.44);
      const Eigen::Vector2d to_orange = orange - background;
      const double s = to_orange.squaredNorm() > 1e-9 ? (chroma - background).dot(to_orange) / to_orange.squaredNorm() : 0.0;
      const double off = SegmentDistance(chroma, background, orange);
      const double allowed = 0.12 * b.luma + 8.0;
      const double blended = s < 0.2 ? 0.0 : off <= allowed ? 1.0 : Gauss(off - allowed, 4.0);
      a *= std::max(own, blended);
      break;
    }
    case ImageTrackerOptions::Colour::kAny: break;
  }
  if (learnt_.samples >= kMinLearnt) {
    a *= Gauss(b.width_px - learnt_.width_px, 0.2 * learnt_.width_px + 0.6);
    // Blur spreads the ball's light over its streak: compare contrast x length / width.
    const double energy = Energy(b);
    if (energy < 0.5 * learnt_.energy) a *= Gauss(0.5 * learnt_.energy - energy, 0.2 * learnt_.energy + 4.0);
    if (options_.colour != ImageTrackerOptions::Colour::kAny) {
      // The learnt chroma is that of blended blobs: the ball's own is as saturated or more.
      const Eigen::Vector2d learnt(learnt_.cb, learnt_.cr);
      const double off = std::min(SegmentDistance(chroma, learnt, background),
                                  SegmentDistance(chroma, learnt, 2.5 * learnt));
      a *= Gauss(off, 6.0 + 0.05 * learnt_.luma);
    }
  }
  return a;
}

double ImageTracker::PairAgreement(const MotionBlob& a, const MotionBlob& b,
                                   const Eigen::Vector2d& step, double frames) const {
  const double per_frame = step.norm() / frames;
  const double width = 0.5 * (a.width_px + b.width_px);
  const double rate = 25.0 / options_.frame_rate_hz;  // the gates are per frame at 25 Hz
  if (per_frame < std::max(2.0 * std::min(1.0, rate), options_.min_step_widths * width * rate)) return 0.0;
  if (per_frame > MaxStep()) return 0.0;
  const Eigen::Vector2d dir = step / step.norm();
  double agreement = Gauss(a.width_px - b.width_px, 0.3 * width + 1.0);
  // The same ball keeps its brightness over the streak's length.
  agreement *= 0.3 + 0.7 * Gauss(std::log(std::max(Energy(a), 1.0) / std::max(Energy(b), 1.0)), 0.35);
  for (const MotionBlob* x : {&a, &b}) {
    const double elong = x->length_px - x->width_px;
    // A streak no longer than the step (the exposure is within the frame period)...
    if (elong > 1.2 * per_frame + 4.0) return 0.0;
    // ...along the step...
    if (elong > 2.5) {
      const double c = std::abs(x->axis.dot(dir));
      if (c < options_.min_alignment) return 0.0;
      agreement *= 0.7 + 0.3 * (c - options_.min_alignment) / (1.0 - options_.min_alignment);
    }
    // ...and as long as the exposure makes it.
    if (learnt_.samples >= kMinLearnt && learnt_.exposure_fraction > 0.0) {
      const double expected = learnt_.exposure_fraction * per_frame;
      agreement *= Gauss(elong - expected, 0.2 * expected + 2.0);
    }
  }
  return agreement;
}

void ImageTracker::Learn(const Track& t) {
  const MotionBlob& b = t.blobs.back();
  const double r = learnt_.samples == 0 ? 1.0 : std::max(kLearnRate, 1.0 / (learnt_.samples + 1));
  auto mix = [r](double* value, double x) { *value += r * (x - *value); };
  mix(&learnt_.width_px, b.width_px);
  mix(&learnt_.contrast, b.contrast);
  mix(&learnt_.energy, Energy(b));
  mix(&learnt_.luma, b.luma);
  mix(&learnt_.cb, b.cb);
  mix(&learnt_.cr, b.cr);
  const double per_frame = t.velocity.norm();
  mix(&learnt_.step_px, per_frame);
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
  const double max_step = MaxStep();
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
        } else if (t.confirmed && gap == 1.0 && t.since_turn >= 3 && step.norm() <= 1.6 * speed + 3.0 * b.width_px + 6.0 &&
                   score >= 0.4) {
          tier = 1;  // a bounce or a hit: the ball turned near where it was
        } else {
          continue;
        }
      }
      links.push_back({ti, i, tier, score * std::pow(0.6, gap - 1.0)});
    }
  }
  std::sort(links.begin(), links.end(), [](const Link& a, const Link& b) {
    return a.tier != b.tier ? a.tier < b.tier : a.score > b.score;
  });
  // A confirmed track takes its blob for itself; tentative tracks may share blobs (a wrong
  // first link must not starve the ball's own chain), each extending by its best link.
  std::vector<bool> blob_confirmed(blobs.size(), false);
  std::vector<int> blob_of_track(tracks_.size(), -1);
  std::vector<const Link*> link_of_track(tracks_.size(), nullptr);
  for (const Link& l : links) {
    if (blob_of_track[l.track] >= 0 || blob_confirmed[l.blob]) continue;
    blob_of_track[l.track] = static_cast<int>(l.blob);
    link_of_track[l.track] = &l;
    if (tracks_[l.track].confirmed) blob_confirmed[l.blob] = true;
  }
  // A tentative track that ends on a confirmed track's blob is that track's shadow.
  for (size_t ti = 0; ti < tracks_.size(); ++ti) {
    if (!tracks_[ti].confirmed && blob_of_track[ti] >= 0 && blob_confirmed[static_cast<size_t>(blob_of_track[ti])]) {
      blob_of_track[ti] = -1;
      tracks_[ti].misses = 1 << 20;
    }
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
                                                     3.0 + 0.25 * t.velocity.norm() + 0.5 * blobs[i].width_px;
      const Link& link = *link_of_track[ti];
      t.since_turn = link.tier == 1 ? 0 : t.since_turn + 1;
      t.velocity = step / gap;
      t.frames.push_back(frame);
      t.blobs.push_back(blobs[i]);
      t.evidence += link.score;
      t.recent.push_back(link.score);
      if (t.recent.size() > 4) t.recent.erase(t.recent.begin());
      t.linked_now = gap == 1.0;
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
    const int allowed = t.confirmed ? options_.max_misses : (t.blobs.size() == 1 ? 1 : 0);
    if (t.misses <= allowed) {
      next.push_back(std::move(t));
      next_blob.push_back(std::nullopt);
    } else if (t.confirmed && t.id == ball_track_) {
      lost_.push_back(std::move(t));  // the ball's track: a bounce or a hit may go on as a new one
    }
  }
  lost_.erase(std::remove_if(lost_.begin(), lost_.end(),
                             [&](const Track& t) { return frame - t.frames.back() > kLostMemory; }),
              lost_.end());
  // New tracks from the blobs no confirmed track took.
  for (size_t i : eligible) {
    if (blob_confirmed[i]) continue;
    Track t;
    t.id = next_id_++;
    t.frames.push_back(frame);
    t.blobs.push_back(blobs[i]);
    t.evidence = 0.25 * appearance[i];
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
    double confidence = 1.0 - std::exp(-(t.evidence + (t.heir ? 0.5 : 0.0)) / 1.2);
    if (!t.confirmed) confidence *= 0.5;
    if (o.track_id == 0 || confidence > o.confidence) {  // several tentative tracks may share it
      o.track_id = t.id;
      o.velocity_px = t.blobs.size() >= 2 ? t.velocity : Eigen::Vector2d::Zero();
      o.confidence = confidence;
    }
    if (!t.confirmed || confidence < options_.min_confidence) continue;
    // Recent agreement, the look of this blob, and speed: a ball in play does not crawl.
    const double width = std::max(1.0, t.blobs.back().width_px);
    const double speed = t.velocity.norm();
    if (speed < std::max(2.0 * width * 25.0 / options_.frame_rate_hz, 0.25 * learnt_.step_px)) continue;
    double rank = 0.0;
    for (double r : t.recent) rank += r / static_cast<double>(t.recent.size());
    // A long, consistent track over a young one.
    rank *= appearance[*next_blob[ti]] * std::min(1.0, speed / (3.0 * width)) * confidence;
    if (t.id == ball_track_ && t.linked_now) rank *= 1.3;
    if (best < 0 || rank > best_rank) {
      best = static_cast<int>(ti);
      best_rank = rank;
    }
  }
  revisions_.clear();
  marked_.erase(std::remove_if(marked_.begin(), marked_.end(),
                               [&](const Mark& m) {
                                 return frame - m.frame > static_cast<uint64_t>(options_.revision_frames);
                               }),
                marked_.end());
  if (best >= 0) {
    const Track& t = tracks_[static_cast<size_t>(best)];
    TrackedBlob& ball = out[*next_blob[static_cast<size_t>(best)]];
    ball.is_ball = true;
    ball.track_id = t.id;
    ball.velocity_px = t.velocity;
    ball_track_ = t.id;
    // The frames this track had before it was marked, if another track or none was.
    for (size_t k = 0; k + 1 < t.frames.size(); ++k) {
      const uint64_t f = t.frames[k];
      if (frame - f > static_cast<uint64_t>(options_.revision_frames)) continue;
      auto m = std::find_if(marked_.begin(), marked_.end(), [&](const Mark& x) { return x.frame == f; });
      // A frame keeps the mark it had if that was as sure as this track is now.
      if (m != marked_.end() && (m->track == t.id || m->confidence >= ball.confidence)) continue;
      if (m == marked_.end()) {
        marked_.push_back({f, t.id, ball.confidence});
      } else {
        *m = {f, t.id, ball.confidence};
      }
      BallRevision r;
      r.frame = f;
      r.ball.blob = t.blobs[k];
      r.ball.track_id = t.id;
      r.ball.velocity_px = t.velocity;
      r.ball.confidence = ball.confidence;
      r.ball.is_ball = true;
      revisions_.push_back(r);
    }
    marked_.push_back({frame, t.id, ball.confidence});
    if (static_cast<int>(t.blobs.size()) >= options_.learn_after_hits) Learn(t);
  }
  std::stable_sort(out.begin(), out.end(), [](const TrackedBlob& a, const TrackedBlob& b) {
    return a.is_ball != b.is_ball ? a.is_ball : a.confidence > b.confidence;
  });
  return out;
}

}  // namespace ttv::ball
