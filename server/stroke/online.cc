#include "stroke/online.h"

#include "stroke/contact.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

namespace ttv::stroke {
namespace {

constexpr int64_t kKeepNs = 1'000'000'000;  // poses and speeds kept: 1 s

double Seconds(int64_t ns) { return static_cast<double>(ns) * 1e-9; }

}  // namespace

Status SwingOptions::Check() const {
  TTV_OPTION_GE(speed_span, 1);
  TTV_OPTION_GT(max_gap_s, 0.0);
  TTV_OPTION_GE(rest_speed_mps, 0.0);
  TTV_OPTION_GT(min_peak_speed_mps, 0.0);
  TTV_OPTION_GT(confirm_drop_fraction, 0.0);
  TTV_OPTION_LT(confirm_drop_fraction, 1.0);
  TTV_OPTION_GE(confirm_samples, 1);
  TTV_OPTION_GE(confirm_after_s, 0.0);
  TTV_OPTION_GT(rearm_fraction, 0.0);
  TTV_OPTION_LT(rearm_fraction, 1.0);
  TTV_OPTION_GE(knot_range_s, 0.0);
  TTV_OPTION_GT(fit_above_fraction, 0.0);
  TTV_OPTION_LT(fit_above_fraction, 1.0);
  TTV_OPTION_GT(max_fit_half_width_s, 0.0);
  return Status::Ok();
}

std::optional<SwingPeak> SwingSegmenter::Add(const PoseSample& pose) {
  std::optional<SwingPeak> flushed;
  if (!poses_.empty() && pose.timestamp_ns > poses_.back().timestamp_ns &&
      Seconds(pose.timestamp_ns - poses_.back().timestamp_ns) > options_.max_gap_s) {
    flushed = Flush();
  }
  std::optional<SwingPeak> confirmed = AddPose(pose);
  return flushed ? flushed : confirmed;
}

std::optional<SwingPeak> SwingSegmenter::AddPose(const PoseSample& pose) {
  if (!poses_.empty() && pose.timestamp_ns <= poses_.back().timestamp_ns) return std::nullopt;
  if (!poses_.empty()) {
    const PoseSample& previous = poses_.back();
    const int64_t step_ns = pose.timestamp_ns - previous.timestamp_ns;
    if (Seconds(step_ns) <= options_.max_gap_s) {
      fine_.push_back({previous.timestamp_ns + step_ns / 2, (pose.position - previous.position).norm() / Seconds(step_ns)});
    }
    while (!fine_.empty() && pose.timestamp_ns - fine_.front().timestamp_ns > kKeepNs) fine_.pop_front();
  }
  poses_.push_back(pose);
  while (poses_.size() > 2 && pose.timestamp_ns - poses_.front().timestamp_ns > kKeepNs) poses_.pop_front();
  const size_t span = static_cast<size_t>(options_.speed_span);
  if (poses_.size() < 2 * span + 1) return std::nullopt;
  const size_t m = poses_.size() - 1 - span;
  const PoseSample& a = poses_[m - span];
  const PoseSample& b = poses_.back();
  const double dt = Seconds(b.timestamp_ns - a.timestamp_ns);
  bool gap = false;
  for (size_t i = m - span + 1; i < poses_.size(); ++i) {
    gap = gap || Seconds(poses_[i].timestamp_ns - poses_[i - 1].timestamp_ns) > options_.max_gap_s;
  }
  if (gap) return std::nullopt;  // no speed across it (Add ended the swing at the gap)
  const Speed speed{poses_[m].timestamp_ns, (b.position - a.position).norm() / dt};
  speeds_.push_back(speed);
  while (speeds_.size() > 1 && speed.timestamp_ns - speeds_.front().timestamp_ns > kKeepNs) {
    speeds_.pop_front();
    if (peak_) {
      if (*peak_ == 0) {
        peak_.reset();
        taken_ = false;
      } else {
        --*peak_;
      }
    }
  }
  const size_t index = speeds_.size() - 1;

  if (!armed_) {
    if (speed.mps >= options_.rest_speed_mps && speed.mps >= options_.rearm_fraction * last_peak_mps_) {
      return std::nullopt;
    }
    Rearm(speed.mps);
  }
  if (!peak_) {
    // Falling into the valley; the search begins when the speed rises again.
    valley_mps_ = std::min(valley_mps_, speed.mps);
    if (speed.mps >= options_.rest_speed_mps && speed.mps > valley_mps_) peak_ = index;
    return std::nullopt;
  }
  const Speed& top = speeds_[*peak_];
  if (speed.mps > top.mps) {
    peak_ = index;
    below_ = 0;
    return std::nullopt;
  }
  below_ = speed.mps < (1.0 - options_.confirm_drop_fraction) * top.mps ? below_ + 1 : 0;
  if (below_ < options_.confirm_samples || Seconds(speed.timestamp_ns - top.timestamp_ns) < options_.confirm_after_s) {
    return std::nullopt;
  }
  if (top.mps * options_.rearm_fraction < valley_mps_) {
    // A ripple on the way down, not a rise: keep looking (min_interval_s still keeps a swing
    // already classified from a second event).
    peak_.reset();
    taken_ = false;
    below_ = 0;
    valley_mps_ = speed.mps;
    return std::nullopt;
  }
  std::optional<SwingPeak> peak = Refine(*peak_, pose.timestamp_ns);
  const bool taken = taken_;
  armed_ = false;
  last_peak_mps_ = top.mps;
  peak_.reset();
  below_ = 0;
  if (taken || !peak || peak->speed_mps < options_.min_peak_speed_mps) return std::nullopt;
  return peak;
}

std::optional<SwingPeak> SwingSegmenter::CurrentPeak() const {
  if (!armed_ || taken_ || !peak_ || poses_.empty()) return std::nullopt;
  if (speeds_[*peak_].mps < options_.min_peak_speed_mps) return std::nullopt;
  return Refine(*peak_, poses_.back().timestamp_ns);
}

void SwingSegmenter::TakeCurrent() { taken_ = true; }

std::optional<SwingPeak> SwingSegmenter::Flush() {
  std::optional<SwingPeak> peak;
  if (armed_ && !taken_ && peak_ && !poses_.empty() && speeds_[*peak_].mps >= options_.min_peak_speed_mps) {
    peak = Refine(*peak_, poses_.back().timestamp_ns);
  }
  Rearm(0.0);
  return peak;
}

void SwingSegmenter::Rearm(double valley_mps) {
  armed_ = true;
  taken_ = false;
  peak_.reset();
  below_ = 0;
  valley_mps_ = valley_mps;
}

namespace {

// The knot of the continuous two-piece line v = c + a1 min(t - knot, 0) + a2 max(t - knot, 0)
// that fits the samples (t, v) best in least squares, on a 0.5 ms grid in [-range_s, range_s]
// with at least two samples each side; nullopt if no knot has that.
std::optional<double> FitKink(const std::vector<std::pair<double, double>>& samples, double range_s) {
  std::optional<double> best;
  double best_sse = std::numeric_limits<double>::infinity();
  for (double knot = -range_s; knot <= range_s + 1e-12; knot += 5e-4) {
    int before = 0, after = 0;
    Eigen::Matrix3d ata = Eigen::Matrix3d::Zero();
    Eigen::Vector3d atb = Eigen::Vector3d::Zero();
    for (const auto& [t, v] : samples) {
      const Eigen::Vector3d row(1.0, std::min(t - knot, 0.0), std::max(t - knot, 0.0));
      (t < knot ? before : after) += 1;
      ata += row * row.transpose();
      atb += row * v;
    }
    if (before < 2 || after < 2) continue;
    const Eigen::Vector3d x = ata.ldlt().solve(atb);
    double sse = 0.0;
    for (const auto& [t, v] : samples) {
      const double r = x[0] + x[1] * std::min(t - knot, 0.0) + x[2] * std::max(t - knot, 0.0) - v;
      sse += r * r;
    }
    if (sse < best_sse) {
      best_sse = sse;
      best = knot;
    }
  }
  return best;
}

}  // namespace

std::optional<SwingPeak> SwingSegmenter::Refine(size_t peak_index, int64_t now_ns) const {
  const Speed& top = speeds_[peak_index];
  SwingPeak peak{top.timestamp_ns, top.mps, now_ns};
  if (fine_.empty()) return peak;
  // The speeds around the peak above fit_above_fraction of it, contiguous, without a gap.
  const double floor = options_.fit_above_fraction * top.mps;
  const int64_t reach = static_cast<int64_t>(options_.max_fit_half_width_s * 1e9);
  const int64_t max_step = static_cast<int64_t>(options_.max_gap_s * 1e9);
  const auto keep = [&](size_t inner, size_t outer) {
    return fine_[outer].mps >= floor && std::abs(fine_[outer].timestamp_ns - top.timestamp_ns) <= reach &&
           std::abs(fine_[inner].timestamp_ns - fine_[outer].timestamp_ns) <= max_step;
  };
  size_t nearest = 0;
  for (size_t i = 0; i < fine_.size(); ++i) {
    if (std::abs(fine_[i].timestamp_ns - top.timestamp_ns) < std::abs(fine_[nearest].timestamp_ns - top.timestamp_ns)) nearest = i;
  }
  size_t first = nearest, last = nearest;
  while (first > 0 && keep(first, first - 1)) --first;
  while (last + 1 < fine_.size() && keep(last, last + 1)) ++last;
  std::vector<std::pair<double, double>> samples;  // (t - top, speed)
  for (size_t i = first; i <= last; ++i) samples.emplace_back(Seconds(fine_[i].timestamp_ns - top.timestamp_ns), fine_[i].mps);
  if (const std::optional<double> knot = FitKink(samples, options_.knot_range_s)) {
    peak.timestamp_ns = top.timestamp_ns + std::llround(*knot * 1e9);
  }
  return peak;
}

const char* StrokeTypeLabel(int type) {
  static const char* const kLabels[] = {"STROKE_TYPE_UNSPECIFIED", "STROKE_TYPE_COUNTER_HIT",
                                        "STROKE_TYPE_LEFT_SPIN",   "STROKE_TYPE_RIGHT_SPIN",
                                        "STROKE_TYPE_TOP_SPIN",    "STROKE_TYPE_BACK_SPIN"};
  return type >= 1 && type <= kNumStrokeTypes ? kLabels[type] : kLabels[0];
}

Status StrokeClassifierOptions::Check() const {
  TTV_RETURN_IF_ERROR(window.Check());
  TTV_RETURN_IF_ERROR(swing.Check());
  TTV_OPTION_GE(gate_threshold, 0.0);
  TTV_OPTION_LE(gate_threshold, 1.0);
  TTV_OPTION_GE(min_interval_s, 0.0);
  TTV_OPTION_GE(ball_contact_distance_m, 0.0);
  TTV_OPTION_GE(ball_min_vx_mps, 0.0);
  TTV_OPTION_GE(abstain_below, 0.0);
  TTV_OPTION_LE(abstain_below, 1.0);
  return Status::Ok();
}

StrokeClassifier::StrokeClassifier(const StrokeClassifierOptions& options, Mlp model, Mlp gate)
    : options_(options), model_(std::move(model)), gate_(std::move(gate)), swings_(options.swing) {
  model_window_ = gate_window_ = options.window;
  model_window_.features = *options.window.FeaturesFor(model_.shape().inputs);
  gate_window_.features = *options.window.FeaturesFor(gate_.shape().inputs);
}

namespace {

// The inputs a model of `inputs` may have over `window`'s samples, for the error.
std::string ExpectedInputs(const WindowOptions& window) {
  WindowOptions o = window;
  std::string out;
  for (const WindowFeatures f : {WindowFeatures::kPose, WindowFeatures::kPoseContact, WindowFeatures::kContact}) {
    o.features = f;
    out += StrCat(out.empty() ? "" : ", ", o.size(), " (", WindowFeaturesName(f), ")");
  }
  return out;
}

Status CheckModel(const WindowOptions& window, const Mlp& model, int classes, const std::string& what) {
  if (!window.FeaturesFor(model.shape().inputs) || model.shape().classes != classes) {
    return Status::Invalid(StrCat(what, " has ", model.shape().ToString(), ", expected ", classes,
                                  " classes and inputs ", ExpectedInputs(window)));
  }
  return Status::Ok();
}

}  // namespace

Result<std::unique_ptr<StrokeClassifier>> StrokeClassifier::Create(const StrokeClassifierOptions& options,
                                                                   Mlp model,
                                                                   Mlp gate) {
  TTV_RETURN_IF_ERROR(options.Check());
  TTV_RETURN_IF_ERROR(CheckModel(options.window, model, kNumStrokeTypes, "stroke model"));
  TTV_RETURN_IF_ERROR(CheckModel(options.window, gate, 2, "stroke gate"));
  return std::unique_ptr<StrokeClassifier>(new StrokeClassifier(options, std::move(model), std::move(gate)));
}

Result<std::unique_ptr<StrokeClassifier>> StrokeClassifier::Load(const StrokeClassifierOptions& options,
                                                                 const std::string& model_path,
                                                                 const std::string& gate_path) {
  TTV_RETURN_IF_ERROR(options.Check());
  Result<Mlp> model = Mlp::Load(model_path);
  if (!model.ok()) return model.status();
  TTV_RETURN_IF_ERROR(CheckModel(options.window, *model, kNumStrokeTypes,
                                 StrCat(model_path, ": model (from `ttvision strokes train`)")));
  Result<Mlp> gate = Mlp::Load(gate_path);
  if (!gate.ok()) return gate.status();
  TTV_RETURN_IF_ERROR(CheckModel(options.window, *gate, 2,
                                 StrCat(gate_path, ": gate (from `ttvision strokes train --gate`)")));
  return Create(options, std::move(*model), std::move(*gate));
}

StrokeEvent StrokeClassifier::Classify(uint64_t frame,
                                       int64_t now_ns,
                                       const SwingPeak& peak,
                                       std::span<const PoseSample> poses,
                                       const Eigen::VectorXf& window,
                                       StrokeTrigger trigger,
                                       double gate_probability) {
  const Eigen::VectorXf p = model_.Predict(window);
  StrokeEvent event;
  event.frame = frame;
  event.timestamp_ns = peak.timestamp_ns;
  event.decided_ns = now_ns;
  Eigen::Index best = 0;
  const float top = p.maxCoeff(&best);
  // Unsure: no type rather than a guess (the probabilities say what it might be).
  event.type = top < options_.abstain_below ? 0 : static_cast<int>(best) + 1;
  event.contact = MeasureContact(ContactOptions{}, poses, peak.timestamp_ns);
  for (int i = 0; i < kNumStrokeTypes; ++i) event.probabilities[static_cast<size_t>(i)] = p[i];
  event.trigger = trigger;
  event.stroke_id = next_id_++;
  event.racket_speed_mps = peak.speed_mps;
  event.gate_probability = gate_probability;
  last_event_ns_ = peak.timestamp_ns;
  return event;
}

std::optional<StrokeEvent> StrokeClassifier::Update(uint64_t frame,
                                                    int64_t now_ns,
                                                    const PoseSample* racket,
                                                    const BallSample* ball) {
  std::optional<SwingPeak> confirmed;
  if (racket) {
    confirmed = swings_.Add(*racket);
  } else if (!swings_.poses().empty() &&
             Seconds(now_ns - swings_.poses().back().timestamp_ns) > options_.swing.max_gap_s) {
    confirmed = swings_.Flush();
  }
  bool ball_left = false;
  if (ball && ball->measured && ball->velocity.x() >= options_.ball_min_vx_mps &&
      (!last_ball_track_ || ball->track_id != *last_ball_track_) && !swings_.poses().empty()) {
    const PoseSample& latest = swings_.poses().back();
    ball_left = (ball->position - latest.position).norm() <= options_.ball_contact_distance_m &&
                std::abs(Seconds(ball->timestamp_ns - latest.timestamp_ns)) <= options_.swing.max_gap_s;
  }
  std::optional<SwingPeak> peak = confirmed;
  if (ball_left && !peak) peak = swings_.CurrentPeak();
  if (!peak) return std::nullopt;
  if (ball_left) {
    last_ball_track_ = ball->track_id;
    if (!confirmed) swings_.TakeCurrent();
  }
  if (last_event_ns_ && Seconds(peak->timestamp_ns - *last_event_ns_) < options_.min_interval_s) return std::nullopt;
  const std::vector<PoseSample> poses(swings_.poses().begin(), swings_.poses().end());
  const std::optional<Eigen::VectorXf> window = MakeWindow(model_window_, poses, peak->timestamp_ns);
  if (!window) return std::nullopt;
  if (ball_left) return Classify(frame, now_ns, *peak, poses, *window, StrokeTrigger::kBallContact, 1.0);
  const std::optional<Eigen::VectorXf> gate_window =
      gate_window_.features == model_window_.features ? window : MakeWindow(gate_window_, poses, peak->timestamp_ns);
  if (!gate_window) return std::nullopt;
  const double p = gate_.Predict(*gate_window)[1];
  if (p < options_.gate_threshold) return std::nullopt;
  return Classify(frame, now_ns, *peak, poses, *window, StrokeTrigger::kPeakSpeed, p);
}

void StrokeClassifier::Restart() {
  swings_ = SwingSegmenter(options_.swing);
  last_event_ns_.reset();
  last_ball_track_.reset();
}

Status StrokeClassifier::SetThresholds(double gate_threshold, double min_interval_s,
                                       double ball_contact_distance_m) {
  StrokeClassifierOptions o = options_;
  o.gate_threshold = gate_threshold;
  o.min_interval_s = min_interval_s;
  o.ball_contact_distance_m = ball_contact_distance_m;
  TTV_RETURN_IF_ERROR(o.Check());
  options_ = o;
  return Status::Ok();
}

}  // namespace ttv::stroke
