#include "pipeline/pipeline.h"

#include <deque>

#include <algorithm>
#include <array>
#include <limits>
#include <chrono>
#include <opencv2/core.hpp>
#include <opencv2/core/utility.hpp>

#include "core/ball_physics.h"
#include "core/file_util.h"
#include "core/time.h"

namespace ttv {
namespace {

class PipelineImpl final : public Pipeline {
 public:
  PipelineImpl(const PipelineOptions& options, const Rig& rig) : options_(options), rig_(rig) {}

  Status Init() {
    for (size_t i = 0; i < rig_.cameras.size(); ++i) {
      const RigCamera& c = rig_.cameras[i];
      racket_detectors_.push_back(nullptr);
      if (options_.racket.enabled && c.SeesRacket()) {
        racket::RacketDetectorOptions o = options_.racket.detector;
        Distances(c.model, &o.near_m, &o.far_m);
        racket_distances_.resize(rig_.cameras.size());
        racket_distances_[i] = {o.near_m, o.far_m};
        Result<std::unique_ptr<racket::RacketDetector>> d = racket::RacketDetector::Create(
            o, c.pixel_format, c.model.image_width, c.model.image_height, c.model.fx);
        if (!d.ok()) return Status::Invalid(StrCat("camera ", c.model.name, ": ", d.status().message()));
        racket_detectors_.back() = std::move(*d);
      }
      if (!c.SeesBall()) {
        detectors_.push_back(nullptr);
        continue;
      }
      Result<std::unique_ptr<ball::BallDetector>> d = ball::BallDetector::Create(
          options_.detector, c.pixel_format, c.model.image_width, c.model.image_height, rig_.frame_rate);
      if (!d.ok()) return Status::Invalid(StrCat("camera ", c.model.name, ": ", d.status().message()));
      detectors_.push_back(std::move(*d));
    }
    seen_.resize(rig_.cameras.size());
    // One ball camera registered to the table: its bounces from the 2D track (motion method).
    monocular_.resize(rig_.cameras.size());
    size_t ball_cameras = 0;
    for (const RigCamera& c : rig_.cameras) ball_cameras += c.SeesBall() ? 1 : 0;
    if (options_.monocular.enabled && ball_cameras == 1 && options_.detector.method == ball::DetectionMethod::kMotion) {
      for (size_t i = 0; i < rig_.cameras.size(); ++i) {
        const RigCamera& c = rig_.cameras[i];
        if (!c.SeesBall() || !ball::RegisteredToTable(c.model)) continue;
        monocular_[i] = std::make_unique<ball::MonocularBounceFinder>(c.model, options_.monocular, options_.tracker.model.aero,
                                                                      rig_.frame_rate);
      }
    }
    Result<std::unique_ptr<ball::BallTracker>> tracker = ball::BallTracker::Create(options_.tracker);
    if (!tracker.ok()) return tracker.status();
    tracker_ = std::move(*tracker);
    Result<std::unique_ptr<racket::RacketTracker>> racket_tracker = racket::RacketTracker::Create(options_.racket.tracker);
    if (!racket_tracker.ok()) return racket_tracker.status();
    racket_tracker_ = std::move(*racket_tracker);
    shape_learner_ = std::make_unique<racket::RacketShapeLearner>(options_.racket.pose);
    if (options_.stroke.enabled && options_.racket.enabled) {
      Result<std::unique_ptr<stroke::StrokeClassifier>> classifier =
          stroke::StrokeClassifier::Load(options_.stroke.classifier, ResolveConfigPath(options_.stroke.model_path),
                                         ResolveConfigPath(options_.stroke.gate_path));
      if (!classifier.ok()) {
        return Status::Invalid(StrCat("stroke: ", classifier.status().message(), " (stroke.enabled: false runs without)"));
      }
      strokes_ = std::move(*classifier);
    }
    return Status::Ok();
  }

  void ClassifyStroke(uint64_t frame, PipelineResult* result) {
    std::optional<stroke::PoseSample> pose;
    if (result->racket && result->racket->track_id != 0) {
      pose = stroke::PoseSample{result->racket->timestamp_ns, result->racket->position, result->racket->normal};
    }
    std::optional<stroke::BallSample> ball;
    if (result->ball && result->ball->track_id != 0) {
      const ball::BallTrackState& b = *result->ball;
      ball = stroke::BallSample{b.timestamp_ns, b.position, b.velocity, b.track_id, b.measured};
    }
    int64_t now_ns = pose ? pose->timestamp_ns : 0;
    for (const CameraResult& c : result->cameras) now_ns = std::max(now_ns, c.timestamp_ns);
    if (result->ball) now_ns = std::max(now_ns, result->ball->timestamp_ns);
    result->stroke = strokes_->Update(frame, now_ns, pose ? &*pose : nullptr, ball ? &*ball : nullptr);
  }

  // The nearest and farthest a racket in the volume can be from the camera.
  void Distances(const CameraModel& m, double* near_m, double* far_m) const {
    const Eigen::Vector3d c = m.CenterInTable();
    const Eigen::Vector3d& lo = options_.racket.volume_min;
    const Eigen::Vector3d& hi = options_.racket.volume_max;
    const Eigen::Vector3d nearest = c.cwiseMax(lo).cwiseMin(hi);
    double far = 0.0;
    for (int k = 0; k < 8; ++k) {
      const Eigen::Vector3d corner((k & 1) ? hi.x() : lo.x(), (k & 2) ? hi.y() : lo.y(), (k & 4) ? hi.z() : lo.z());
      far = std::max(far, (corner - c).norm());
    }
    *near_m = std::max(0.3, (nearest - c).norm());
    *far_m = std::max(*near_m + 0.5, far);
  }

  const Rig& rig() const override { return rig_; }
  const PipelineOptions& options() const override { return options_; }

  Status UpdateLive(const PipelineOptions& options) override {
    PipelineOptions next = options_;
    CopyLiveOptions(options, &next);
    TTV_RETURN_IF_ERROR(next.Check());
    for (size_t i = 0; i < detectors_.size(); ++i) {
      if (detectors_[i]) TTV_RETURN_IF_ERROR(detectors_[i]->SetOptions(next.detector));
    }
    for (size_t i = 0; i < racket_detectors_.size(); ++i) {
      if (!racket_detectors_[i]) continue;
      racket::RacketDetectorOptions o = next.racket.detector;
      o.near_m = racket_distances_[i].first;
      o.far_m = racket_distances_[i].second;
      TTV_RETURN_IF_ERROR(racket_detectors_[i]->SetOptions(o));
    }
    tracker_->SetForecastOptions(next.tracker.forecast);
    if (strokes_) {
      const stroke::StrokeClassifierOptions& c = next.stroke.classifier;
      TTV_RETURN_IF_ERROR(strokes_->SetThresholds(c.gate_threshold, c.min_interval_s, c.ball_contact_distance_m));
    }
    options_ = next;
    return Status::Ok();
  }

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
    std::optional<ball::BallTrackState> ended_ball;
    std::optional<racket::RacketTrackState> ended_racket;
    const int64_t newest_ns = *std::max_element(input.timestamps_ns.begin(), input.timestamps_ns.end());
    if (newest_ns >= 0) {
      if (newest_ns < newest_ns_ - kTimeBackwardsNs) {
        RestartTimeline(newest_ns_ - newest_ns, &ended_ball, &ended_racket);
      }
      newest_ns_ = newest_ns;
    }
    PipelineResult result;
    result.frame = input.frame;
    // Per camera: the track's prediction at its own instant is the hint.
    std::vector<size_t> active;
    for (size_t i = 0; i < n; ++i) {
      const cv::Mat* image = input.images[i];
      if ((detectors_[i] || racket_detectors_[i]) && image != nullptr && !image->empty() &&
          input.timestamps_ns[i] >= 0) {
        active.push_back(i);
      }
    }
    std::vector<std::optional<ball::DetectionHint>> hints(active.size());
    std::vector<std::optional<racket::RacketHint>> racket_hints(active.size());
    for (size_t k = 0; k < active.size(); ++k) {
      if (detectors_[active[k]]) hints[k] = Hint(active[k], input.timestamps_ns[active[k]]);
      if (racket_detectors_[active[k]] && options_.racket.roi) {
        racket_hints[k] = RacketHintFor(active[k], input.timestamps_ns[active[k]]);
      }
    }
    result.cameras.resize(active.size());
    auto detect = [&](size_t k) {
      const size_t i = active[k];
      const auto start = std::chrono::steady_clock::now();
      CameraResult& r = result.cameras[k];
      r.camera = i;
      r.frame = input.frame;
      r.timestamp_ns = input.timestamps_ns[i];
      if (racket_detectors_[i]) {
        r.racket = racket_detectors_[i]->Detect(*input.images[i], racket_hints[k]);
        r.rubber = racket_detectors_[i]->learnt_colour();
      }
      if (!detectors_[i]) {
        r.processing_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        return;
      }
      r.balls = detectors_[i]->Detect(*input.images[i], options_.ball_roi ? hints[k] : std::nullopt);
      r.roi = detectors_[i]->last_used_roi();
      if (options_.detector.method == ball::DetectionMethod::kMotion) r.learnt = detectors_[i]->learnt();
      std::deque<std::pair<uint64_t, int64_t>>& seen = seen_[i];
      seen.emplace_front(input.frame, r.timestamp_ns);
      if (seen.size() > 16) seen.pop_back();
      for (const auto& [back, ball] : detectors_[i]->revisions()) {
        if (back <= 0 || static_cast<size_t>(back) >= seen.size()) continue;
        r.revisions.push_back({seen[static_cast<size_t>(back)].first, seen[static_cast<size_t>(back)].second, ball});
      }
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
    FindMonocularBounces(input.frame, &result);
    // The racket first: its handle's wood looks like a ball to the ball detector.
    if (options_.racket.enabled) {
      ProcessRacket(input, &result);
      DropHandleBalls(&result);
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
    std::optional<ball::FusedBall> fused = ball::FuseBall(options_.fusion, views, prior);
    if (fused && OnTheBlade(result, fused->position_in_table, fused->timestamp_ns)) fused.reset();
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
    if (strokes_) ClassifyStroke(input.frame, &result);
    NoteEndedTracks(&result);
    if (ended_ball) result.ball_ended = ended_ball;
    if (ended_racket) result.racket_ended = ended_racket;
    return result;
  }

 private:
  // Time went back (the host's realtime clock was stepped back: core/time.h): the tracks, the
  // swing under way and the bounce finders' histories end here, and what follows starts afresh.
  // What was learnt (backgrounds, appearance, the table's restitution) is kept. A step ahead
  // needs nothing: it looks like a pause, after which tracks end by their own gap limits.
  void RestartTimeline(int64_t back_ns,
                       std::optional<ball::BallTrackState>* ball,
                       std::optional<racket::RacketTrackState>* racket) {
    TTV_LOG(WARNING) << "frame timestamps went back by " << NanosToSeconds(back_ns)
                     << " s (the host clock was stepped?): the tracks restart";
    *ball = last_ball_;
    *racket = last_racket_;
    last_ball_.reset();
    last_racket_.reset();
    tracker_->Restart();
    racket_tracker_->Reset();
    if (strokes_) strokes_->Restart();
    for (size_t i = 0; i < monocular_.size(); ++i) {
      if (monocular_[i]) {
        monocular_[i] = std::make_unique<ball::MonocularBounceFinder>(
            rig_.cameras[i].model, options_.monocular, options_.tracker.model.aero, rig_.frame_rate);
      }
    }
    for (auto& seen : seen_) seen.clear();
  }

  // A track whose id is not this frame's any more has ended: its last state is repeated once,
  // marked ended, so that a client knows that no more messages of it will come.
  void NoteEndedTracks(PipelineResult* result) {
    const uint32_t ball_id = result->ball ? result->ball->track_id : 0;
    if (last_ball_ && last_ball_->track_id != ball_id) result->ball_ended = last_ball_;
    if (ball_id != 0) {
      last_ball_ = result->ball;
    } else {
      last_ball_.reset();
    }
    const uint32_t racket_id = result->racket ? result->racket->track_id : 0;
    if (last_racket_ && last_racket_->track_id != racket_id) result->racket_ended = last_racket_;
    if (racket_id != 0) {
      last_racket_ = result->racket;
    } else {
      last_racket_.reset();
    }
  }

  // Whether a fused "ball" lies in the racket's blade (its wooden edge): a ball's centre stays a
  // radius away from the blade's plane, so nothing nearer than blade_clearance_m is a ball.
  bool OnTheBlade(const PipelineResult& result, const Eigen::Vector3d& point, int64_t timestamp_ns) const {
    if (!options_.racket.enabled || !result.racket) return false;
    const racket::RacketTrackState& r = *result.racket;
    const Eigen::Vector3d centre = r.position + r.velocity * (1e-9 * static_cast<double>(timestamp_ns - r.timestamp_ns));
    const Eigen::Vector3d d = point - centre;
    const double out = d.dot(r.normal);
    const double in_plane = (d - out * r.normal).norm();
    return std::abs(out) < options_.racket.blade_clearance_m && in_plane < options_.racket.blade_reach_m;
  }

  // Ball candidates on the racket's handle (moved to each camera's instant) are dropped: its
  // wooden end is ball-sized and nearly ball-coloured. A ball at contact lies on the face, not
  // there.
  void DropHandleBalls(PipelineResult* result) const {
    if (!result->racket || !result->racket->orientation_valid) return;
    const racket::RacketTrackState& r = *result->racket;
    const Eigen::Vector3d tip = r.orientation * Eigen::Vector3d::UnitX();
    for (CameraResult& c : result->cameras) {
      if (c.balls.empty()) continue;
      const CameraModel& m = rig_.cameras[c.camera].model;
      const Eigen::Vector3d centre = r.position + r.velocity * (1e-9 * static_cast<double>(c.timestamp_ns - r.timestamp_ns));
      const Eigen::Vector3d a = centre - options_.racket.handle_from_m * tip, b = centre - options_.racket.handle_to_m * tip;
      const std::optional<Eigen::Vector2d> pa = m.Project(a), pb = m.Project(b);
      if (!pa || !pb) continue;
      const double z = std::max(0.1, m.CamFromTable(0.5 * (a + b)).z());
      const double reach_px = m.fx * options_.racket.handle_radius_m / z;
      const Eigen::Vector2d ab = *pb - *pa;
      std::vector<ball::BallCandidate> kept;
      for (const ball::BallCandidate& ball : c.balls) {
        const double s = ab.squaredNorm() > 1e-9 ? std::clamp((ball.centre_px - *pa).dot(ab) / ab.squaredNorm(), 0.0, 1.0) : 0.0;
        if ((ball.centre_px - (*pa + s * ab)).norm() > reach_px) kept.push_back(ball);
      }
      if (kept.size() == c.balls.size()) continue;
      c.balls = std::move(kept);
      c.used.assign(c.balls.size(), false);
    }
  }

  // The racket's pose from this frame's outlines, then its track (measured or coasted).
  void ProcessRacket(const PipelineInput& input, PipelineResult* result) {
    std::vector<racket::RacketView> views, dark_views;
    std::vector<size_t> view_camera, dark_camera;  // index into result->cameras
    int64_t latest = -1;
    for (size_t k = 0; k < result->cameras.size(); ++k) {
      const CameraResult& r = result->cameras[k];
      const size_t i = r.camera;
      if (!racket_detectors_[i]) continue;
      latest = std::max(latest, r.timestamp_ns);
      if (!r.racket) continue;
      racket::RacketView v;
      v.camera = &rig_.cameras[i].model;
      v.timestamp_ns = r.timestamp_ns;
      v.exposure_s = rig_.cameras[i].exposure_s;
      v.detection = &*r.racket;
      v.image = input.images[i];
      v.format = rig_.cameras[i].pixel_format;
      v.detector = racket_detectors_[i].get();
      (r.racket->dark ? dark_views : views).push_back(v);
      (r.racket->dark ? dark_camera : view_camera).push_back(k);
    }
    if (latest < 0) return;
    // The coloured face in two cameras (of one colour: the one most cameras found), else the
    // black side's silhouette (best effort).
    if (views.size() > 2) {
      std::array<int, racket::kRubberColours> count{};
      for (const racket::RacketView& v : views) ++count[static_cast<size_t>(v.detection->colour)];
      const int colour = static_cast<int>(std::max_element(count.begin(), count.end()) - count.begin());
      for (size_t v = views.size(); v-- > 0;) {
        if (views[v].detection->colour == colour) continue;
        views.erase(views.begin() + static_cast<std::ptrdiff_t>(v));
        view_camera.erase(view_camera.begin() + static_cast<std::ptrdiff_t>(v));
      }
    } else if (views.size() == 2 && views[0].detection->colour != views[1].detection->colour) {
      views.clear();
      view_camera.clear();
    }
    bool black = false;
    if (views.size() < 2 && dark_views.size() >= 2) {
      views = std::move(dark_views);
      view_camera = std::move(dark_camera);
      black = true;
    }
    std::optional<racket::RacketPoseEstimate> estimate;
    if (views.size() >= 2) {
      int64_t t_ref = views[0].timestamp_ns;
      for (const racket::RacketView& v : views) t_ref = std::max(t_ref, v.timestamp_ns);
      std::optional<racket::RacketPrior> prior;
      if (const std::optional<racket::RacketTrackState> p = racket_tracker_->PredictTo(t_ref)) {
        racket::RacketPrior q;
        q.position = p->position;
        q.velocity = p->velocity;
        q.acceleration = p->acceleration;
        q.normal = p->normal;
        q.angular_velocity = p->angular_velocity;
        if (p->orientation_valid) q.tip = p->orientation * Eigen::Vector3d::UnitX();
        prior = q;
      }
      // The fit's priors centred on the player's learnt rubber outline.
      estimate = racket::EstimateRacketPose(shape_learner_->Apply(options_.racket.pose), views, prior, black);
      if (estimate) shape_learner_->Add(*estimate, prior ? prior->velocity.norm() : std::numeric_limits<double>::infinity());
    }
    result->racket_shape = shape_learner_->shape();
    if (estimate) {
      for (size_t v = 0; v < views.size(); ++v) {
        if (!estimate->used[v]) continue;
        CameraResult& c = result->cameras[view_camera[v]];
        c.racket_used = true;
        // The colour held a pose (the model fit's: the paper's fall-back is the weaker).
        if (estimate->method == racket::RacketPoseMethod::kModelFit) racket_detectors_[c.camera]->Confirm(*c.racket);
      }
      racket::RacketMeasurement m;
      m.frame = input.frame;
      m.timestamp_ns = estimate->timestamp_ns;
      m.position = estimate->position;
      m.normal = estimate->normal;
      if (estimate->tip_known) m.tip = estimate->axis;
      const double variance = estimate->position_covariance.trace() / 3.0;
      m.position_sigma_m = std::max(options_.racket.min_position_sigma_m, std::sqrt(std::max(0.0, variance)));
      m.normal_sigma_rad = std::max(options_.racket.min_normal_sigma_rad, estimate->normal_sigma_rad);
      m.num_cameras = estimate->num_cameras;
      m.confidence = estimate->confidence;
      m.face = estimate->black ? racket::RacketFace::kBlack : racket::RacketFace::kRed;
      m.method = estimate->method;
      m.colour = views.front().detection->colour;  // one colour (grouped above)
      result->racket = racket_tracker_->Update(m);
      result->racket_pose = std::move(estimate);
    } else {
      result->racket = racket_tracker_->Coast(input.frame, latest);
    }
  }

  std::optional<racket::RacketHint> RacketHintFor(size_t camera, int64_t timestamp_ns) const {
    const std::optional<racket::RacketTrackState> state = racket_tracker_->PredictTo(timestamp_ns);
    if (!state) return std::nullopt;
    const RigCamera& c = rig_.cameras[camera];
    const std::optional<Eigen::Vector2d> end = c.model.Project(state->position);
    const std::optional<Eigen::Vector2d> start = c.model.Project(state->position - c.exposure_s * state->velocity);
    if (!end || !start || !c.model.InImage(*end)) return std::nullopt;
    const double z = c.model.CamFromTable(state->position).z();
    if (z < 0.1) return std::nullopt;
    racket::RacketHint hint;
    hint.centre_px = *end;
    hint.motion_px = *end - *start;
    hint.radius_px = c.model.fx * options_.racket.pose.rubber_semi_along_m / z;
    return hint;
  }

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

  // The marks (the ball at mid-exposure) of this frame and the revised earlier ones, to the
  // monocular bounce finders.
  void FindMonocularBounces(uint64_t frame, PipelineResult* result) {
    for (const CameraResult& r : result->cameras) {
      ball::MonocularBounceFinder* finder = monocular_[r.camera].get();
      if (finder == nullptr) continue;
      const int64_t half = SecondsToNanos(0.5 * rig_.cameras[r.camera].exposure_s);
      for (const BallRevisionResult& revision : r.revisions) {
        finder->AddMark(revision.frame, revision.timestamp_ns - half, revision.ball.midpoint_px, revision.ball.track_id);
      }
      for (const ball::BallCandidate& b : r.balls) {
        if (b.is_ball) finder->AddMark(frame, r.timestamp_ns - half, b.midpoint_px, b.track_id);
      }
    }
    for (size_t i = 0; i < monocular_.size(); ++i) {
      if (monocular_[i] == nullptr) continue;
      for (const ball::MonocularBounce& b : monocular_[i]->Update(frame)) result->bounces.push_back({i, b});
    }
  }

  PipelineOptions options_;
  Rig rig_;
  std::vector<std::unique_ptr<ball::MonocularBounceFinder>> monocular_;  // per camera, or null
  std::vector<std::unique_ptr<ball::BallDetector>> detectors_;
  // Per camera: the frames and end of exposure of its last images, newest first.
  std::vector<std::deque<std::pair<uint64_t, int64_t>>> seen_;
  std::unique_ptr<ball::BallTracker> tracker_;
  std::vector<std::pair<double, double>> racket_distances_;  // per camera: near_m, far_m
  // Time may go back this far between frame sets (cameras' stamps jitter) before the pipeline
  // takes it for a step of the host clock.
  static constexpr int64_t kTimeBackwardsNs = 50'000'000;
  int64_t newest_ns_ = -1;                                     // of the previous frame set
  std::optional<ball::BallTrackState> last_ball_;             // of a live track (id != 0)
  std::optional<racket::RacketTrackState> last_racket_;
  std::vector<std::unique_ptr<racket::RacketDetector>> racket_detectors_;
  std::unique_ptr<racket::RacketTracker> racket_tracker_;
  std::unique_ptr<racket::RacketShapeLearner> shape_learner_;
  std::unique_ptr<stroke::StrokeClassifier> strokes_;
};

}  // namespace

Status RacketStageOptions::Check() const {
  TTV_RETURN_IF_ERROR(detector.Check());
  TTV_RETURN_IF_ERROR(pose.Check());
  TTV_RETURN_IF_ERROR(tracker.Check());
  TTV_OPTION_GT(min_position_sigma_m, 0.0);
  TTV_OPTION_GT(min_normal_sigma_rad, 0.0);
  TTV_OPTION_GT(handle_to_m, handle_from_m);
  TTV_OPTION_GE(handle_radius_m, 0.0);
  TTV_OPTION_GE(blade_clearance_m, 0.0);
  TTV_OPTION_GE(blade_reach_m, 0.0);
  if (!(volume_min.array() < volume_max.array()).all()) {
    return Status::BadField("volume", "volume_min must be below volume_max on every axis");
  }
  return Status::Ok();
}

Status StrokeStageOptions::Check() const {
  TTV_RETURN_IF_ERROR(classifier.Check());
  if (enabled && model_path.empty()) return Status::BadField("model_path", "the stroke stage needs a classifier file");
  if (enabled && gate_path.empty()) return Status::BadField("gate_path", "the stroke stage needs a gate file");
  return Status::Ok();
}

Status PipelineOptions::Check() const {
  TTV_RETURN_IF_ERROR(racket.Check());
  TTV_RETURN_IF_ERROR(stroke.Check());
  TTV_RETURN_IF_ERROR(detector.Check());
  TTV_RETURN_IF_ERROR(fusion.Check());
  TTV_RETURN_IF_ERROR(tracker.Check());
  TTV_RETURN_IF_ERROR(monocular.Check().WithPrefix("monocular"));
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
