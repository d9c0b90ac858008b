#include "pipeline/pipeline.h"

#include <algorithm>
#include <chrono>
#include <opencv2/core.hpp>
#include <opencv2/core/utility.hpp>

#include "core/ball_physics.h"
#include "core/time.h"

namespace ttv {
namespace {

class PipelineImpl final : public Pipeline {
 public:
  PipelineImpl(const PipelineOptions& options, const Rig& rig) : options_(options), rig_(rig) {}

  Status Init() {
    for (size_t i = 0; i < rig_.cameras.size(); ++i) {
      const RigCamera& c = rig_.cameras[i];
      if (!c.SeesBall()) {
        detectors_.push_back(nullptr);
        continue;
      }
      Result<std::unique_ptr<ball::BallDetector>> d = ball::BallDetector::Create(
          options_.detector, c.pixel_format, c.model.image_width, c.model.image_height);
      if (!d.ok()) return Status::Invalid(StrCat("camera ", c.model.name, ": ", d.status().message()));
      detectors_.push_back(std::move(*d));
    }
    Result<std::unique_ptr<ball::BallTracker>> tracker = ball::BallTracker::Create(options_.tracker);
    if (!tracker.ok()) return tracker.status();
    tracker_ = std::move(*tracker);
    return Status::Ok();
  }

  const Rig& rig() const override { return rig_; }

  Result<PipelineResult> Process(const PipelineInput& input) override {
    const size_t n = rig_.cameras.size();
    if (input.images.size() != n || input.timestamps_ns.size() != n) {
      return Status::Invalid(StrCat("frame ", input.frame, ": ", input.images.size(), " images and ",
                                    input.timestamps_ns.size(), " timestamps for ", n, " cameras"));
    }
    for (size_t i = 0; i < n; ++i) {
      const cv::Mat* image = input.images[i];
      if (image == nullptr || image->empty() || input.timestamps_ns[i] < 0) continue;
      const RigCamera& c = rig_.cameras[i];
      const int type = c.pixel_format == PixelFormat::kBgr8 ? CV_8UC3 : CV_8UC1;
      if (image->cols != c.model.image_width || image->rows != c.model.image_height || image->type() != type) {
        return Status::Invalid(StrCat("frame ", input.frame, ", camera ", c.model.name, ": image ",
                                      image->cols, "x", image->rows, " of type ", image->type(),
                                      " does not match the rig"));
      }
    }
    PipelineResult result;
    result.frame = input.frame;
    // Per camera: the track's prediction at its own instant is the hint.
    std::vector<size_t> active;
    for (size_t i = 0; i < n; ++i) {
      const cv::Mat* image = input.images[i];
      if (detectors_[i] && image != nullptr && !image->empty() && input.timestamps_ns[i] >= 0) active.push_back(i);
    }
    std::vector<std::optional<ball::DetectionHint>> hints(active.size());
    for (size_t k = 0; k < active.size(); ++k) hints[k] = Hint(active[k], input.timestamps_ns[active[k]]);
    result.cameras.resize(active.size());
    auto detect = [&](size_t k) {
      const size_t i = active[k];
      const auto start = std::chrono::steady_clock::now();
      CameraResult& r = result.cameras[k];
      r.camera = i;
      r.frame = input.frame;
      r.timestamp_ns = input.timestamps_ns[i];
      r.balls = detectors_[i]->Detect(*input.images[i], options_.ball_roi ? hints[k] : std::nullopt);
      r.roi = detectors_[i]->last_used_roi();
      // A streak whose direction was unknown gives its midpoint: the ball at mid-exposure.
      if (options_.detector.shadow_correction) {
        for (ball::BallCandidate& b : r.balls) {
          if (!b.shadow_corrected) b.before_end_ns = SecondsToNanos(0.5 * rig_.cameras[i].exposure_s);
        }
      }
      r.used.assign(r.balls.size(), false);
      r.processing_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    };
    if (options_.threads > 1 && active.size() > 1) {
      cv::parallel_for_(cv::Range(0, static_cast<int>(active.size())), [&](const cv::Range& range) {
        for (int k = range.start; k < range.end; ++k) detect(static_cast<size_t>(k));
      }, options_.threads);
    } else {
      for (size_t k = 0; k < active.size(); ++k) detect(k);
    }
    // Fusion, with the track's state at the latest instant as the prior.
    std::vector<ball::CameraBalls> views;
    for (const CameraResult& r : result.cameras) {
      views.push_back({&rig_.cameras[r.camera].model, r.timestamp_ns, r.balls});
    }
    // The frame set's latest end of exposure (any camera).
    const int64_t latest = input.timestamps_ns.empty()
                               ? -1
                               : *std::max_element(input.timestamps_ns.begin(), input.timestamps_ns.end());
    std::optional<ball::MotionPrior> prior;
    if (latest >= 0) {
      if (const std::optional<ball::BallTrackState> p = tracker_->PredictTo(latest)) {
        prior = ball::MotionPrior{latest, p->position, p->velocity};
      }
    }
    const std::optional<ball::FusedBall> fused = ball::FuseBall(options_.fusion, views, prior);
    if (fused) {
      for (size_t k = 0; k < result.cameras.size(); ++k) {
        const int used = fused->used[k];
        if (used >= 0) result.cameras[k].used[static_cast<size_t>(used)] = true;
      }
      ball::BallObservation observation;
      observation.frame = input.frame;
      observation.timestamp_ns = fused->timestamp_ns;
      observation.position_in_table = fused->position_in_table;
      observation.covariance = fused->covariance;
      observation.num_cameras = fused->num_cameras;
      observation.reprojection_rms_px = fused->rms_px;
      result.ball = tracker_->Update(observation);
      if (!result.ball) {
        // Not (yet) a track's: reported measured with track_id 0 when no track lives; a live
        // track that rejected it as an outlier still gives its predicted state.
        if (tracker_->has_track()) {
          result.ball = tracker_->Coast(input.frame, fused->timestamp_ns);
        } else if (fused->rms_px <= options_.fusion.max_reprojection_px) {
          result.ball = Tentative(observation);  // (a loose association is not reported)
        }
      }
    } else if (latest >= 0) {
      result.ball = tracker_->Coast(input.frame, latest);
    }
    if (result.ball && result.ball->track_id != 0) result.forecast = tracker_->Forecast();
    return result;
  }

 private:
  // A measured ball that no track holds yet (the first frames of a flight): track_id 0,
  // velocity unknown.
  static ball::BallTrackState Tentative(const ball::BallObservation& o) {
    ball::BallTrackState s;
    s.frame = o.frame;
    s.timestamp_ns = o.timestamp_ns;
    s.position = o.position_in_table;
    s.measured = true;
    s.track_id = 0;
    s.position_covariance = o.covariance;
    s.velocity_covariance = Eigen::Matrix3d::Identity() * 100.0;
    s.num_cameras = o.num_cameras;
    s.reprojection_rms_px = o.reprojection_rms_px;
    return s;
  }

  std::optional<ball::DetectionHint> Hint(size_t camera, int64_t timestamp_ns) const {
    const std::optional<ball::BallTrackState> state = tracker_->PredictTo(timestamp_ns);
    if (!state) return std::nullopt;
    const RigCamera& c = rig_.cameras[camera];
    const std::optional<Eigen::Vector2d> end = c.model.Project(state->position);
    const std::optional<Eigen::Vector2d> start = c.model.Project(state->position - c.exposure_s * state->velocity);
    if (!end || !start || !c.model.InImage(*end)) return std::nullopt;
    ball::DetectionHint hint;
    hint.position_px = *end;
    hint.streak_px = *end - *start;
    const double z = c.model.CamFromTable(state->position).z();
    hint.radius_px = z > 0.05 ? c.model.fx * kBallRadius / z : 0.0;
    return hint;
  }

  PipelineOptions options_;
  Rig rig_;
  std::vector<std::unique_ptr<ball::BallDetector>> detectors_;
  std::unique_ptr<ball::BallTracker> tracker_;
};

}  // namespace

Status PipelineOptions::Check() const {
  TTV_RETURN_IF_ERROR(detector.Check());
  TTV_RETURN_IF_ERROR(fusion.Check());
  TTV_RETURN_IF_ERROR(tracker.Check());
  TTV_OPTION_GE(threads, 1);
  return Status::Ok();
}

Result<std::unique_ptr<Pipeline>> Pipeline::Create(const PipelineOptions& options, const Rig& rig) {
  TTV_RETURN_IF_ERROR(options.Check());
  TTV_RETURN_IF_ERROR(rig.Check());
  auto pipeline = std::make_unique<PipelineImpl>(options, rig);
  TTV_RETURN_IF_ERROR(pipeline->Init());
  return std::unique_ptr<Pipeline>(std::move(pipeline));
}

}  // namespace ttv
