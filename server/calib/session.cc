#include "calib/session.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <deque>
#include <limits>
#include <map>
#include <mutex>
#include <numeric>
#include <thread>

#include <nlohmann/json.hpp>

#include "core/logging.h"
#include "core/time.h"

namespace ttv::calib {
namespace {

using json = nlohmann::json;

constexpr int kPlacementPoseBase = 1000000;
constexpr int kGrid = 8;  // coverage cells per image side
constexpr double kStepSettleS = 3.0;  // after a step change, seconds before views are kept again

// Mean distance between the corners two detections share; infinity when they share none.
double MeanCornerDistance(const BoardDetection& a, const BoardDetection& b) {
  double sum = 0.0;
  int n = 0;
  size_t j = 0;
  for (size_t i = 0; i < a.ids.size(); ++i) {
    while (j < b.ids.size() && b.ids[j] < a.ids[i]) ++j;
    if (j < b.ids.size() && b.ids[j] == a.ids[i]) {
      sum += (a.pixels[i] - b.pixels[j]).norm();
      ++n;
    }
  }
  return n >= 4 ? sum / n : std::numeric_limits<double>::infinity();
}

}  // namespace

struct CalibrationSession::Impl {
  SessionOptions options;
  Rig rig;
  std::vector<int> cams;  // session cameras (rig indices)

  mutable std::mutex mutex;
  std::condition_variable wake;
  std::condition_variable captured;
  std::optional<SourceFrameSet> pending;
  bool busy = false;
  bool stopping = false;
  bool solve_requested = false;
  int capture_requests = 0;
  uint64_t capture_done = 0;   // completed capture requests
  std::vector<std::string> capture_result;
  std::string capture_message;

  SessionProgress progress;
  std::optional<SessionSolution> solution;
  std::function<void(const SessionProgress&)> listener;
  int64_t last_publish_ns = 0;

  // Worker-only state.
  std::vector<View> views;
  int next_pose = 0;
  struct Look {
    int64_t t_ns;
    BoardDetection detection;
  };
  std::vector<std::deque<Look>> looks;                        // per rig camera
  std::vector<std::vector<BoardDetection>> kept;              // per rig camera, this step
  std::vector<std::vector<BoardDetection>> kept_before;       // per rig camera, earlier steps
  // The newest stamp of the frame set that completed the last step (frames' clock); frames up to
  // kStepSettleS after it are not kept by themselves.
  int64_t step_started_ns = std::numeric_limits<int64_t>::min() / 2;
  int64_t newest_stamp_ns = 0;
  std::vector<std::array<bool, kGrid * kGrid>> cells;        // per rig camera
  std::vector<BoardDetection> placement_refs;                 // first detection per placement
  std::vector<int> placement_ref_camera;
  std::vector<int64_t> placement_last_ns;
  std::thread worker;

  SessionStep FirstStep() const {
    switch (options.mode) {
      case SessionMode::kIntrinsics:
      case SessionMode::kFull: return SessionStep::kIntrinsics;
      case SessionMode::kExtrinsics: return SessionStep::kExtrinsics;
      case SessionMode::kTable: return SessionStep::kTable;
    }
    return SessionStep::kIntrinsics;
  }

  void Run() {
    while (true) {
      std::optional<SourceFrameSet> set;
      bool solve = false;
      {
        std::unique_lock<std::mutex> lock(mutex);
        // An applied or cancelled session has no more work: its thread ends (and with it the
        // thread's own memory, OpenCV's per-thread buffers among it), so that a long-running
        // server does not keep a thread per past session.
        const auto ended = [&] {
          return progress.state == SessionState::kApplied || progress.state == SessionState::kCancelled;
        };
        wake.wait(lock, [&] { return stopping || pending || solve_requested || ended(); });
        if (stopping || ended()) return;
        if (solve_requested) {
          solve_requested = false;
          solve = true;
        } else {
          set = std::move(pending);
          pending.reset();
        }
        busy = true;
      }
      if (solve) {
        DoSolve();
      } else {
        Examine(*set);
      }
      std::lock_guard<std::mutex> lock(mutex);
      busy = false;
    }
  }

  // --- collecting ------------------------------------------------------------------------------
  // Held still: the previous look (0.15 to 5 s before; a slow search may leave seconds between
  // looks) and every look of the last 0.3 s agree with this one.
  bool Still(int c, int64_t t_ns, const BoardDetection& d) {
    std::deque<Look>& history = looks[static_cast<size_t>(c)];
    while (!history.empty() && history.front().t_ns < t_ns - SecondsToNanos(5.0)) history.pop_front();
    bool old_enough = false, agree = true;
    for (const Look& look : history) {
      const bool recent = look.t_ns >= t_ns - SecondsToNanos(0.3);
      if (!recent && &look != &history.back()) continue;
      agree &= MeanCornerDistance(look.detection, d) <= options.still_px;
      old_enough |= look.t_ns <= t_ns - SecondsToNanos(0.15);
    }
    history.push_back({t_ns, d});
    return agree && old_enough;
  }

  bool New(int c, const BoardDetection& d) const {
    const double min_px = options.new_pose_px * rig.cameras[c].model.image_width;
    for (const BoardDetection& k : kept[static_cast<size_t>(c)]) {
      if (MeanCornerDistance(k, d) < min_px) return false;
    }
    return true;
  }

  void Keep(int c, int pose_id, int64_t t_ns, const BoardDetection& d,
            std::optional<Eigen::Isometry3d> table_from_board = std::nullopt, int placement = -1) {
    View v;
    v.camera = c;
    v.pose_id = pose_id;
    v.timestamp_ns = t_ns;
    v.detection = d;
    v.table_from_board = table_from_board;
    v.placement = placement;
    views.push_back(v);
    kept[static_cast<size_t>(c)].push_back(d);
    const CameraModel& m = rig.cameras[c].model;
    for (const Eigen::Vector2d& p : d.pixels) {
      const int gx = std::clamp(static_cast<int>(p.x() * kGrid / m.image_width), 0, kGrid - 1);
      const int gy = std::clamp(static_cast<int>(p.y() * kGrid / m.image_height), 0, kGrid - 1);
      cells[static_cast<size_t>(c)][static_cast<size_t>(gy * kGrid + gx)] = true;
    }
  }

  CameraProgress& CamProgress(int c) {
    for (CameraProgress& p : progress.cameras) {
      if (p.name == rig.cameras[c].model.name) return p;
    }
    TTV_CHECK(false) << "camera not in the session";
    return progress.cameras.front();
  }

  // A quick intrinsics solve of one camera, for the progress RMS.
  double QuickRms(int c) {
    std::vector<View> mine;
    for (const View& v : views) {
      if (v.camera == c) mine.push_back(v);
    }
    if (mine.size() < 4) return 0.0;
    IntrinsicsOptions quick = options.intrinsics;
    quick.min_views = 4;
    Result<IntrinsicsResult> r = CalibrateIntrinsics(options.board, quick, rig.cameras[c].model, mine);
    return r.ok() ? r->rms_px : 0.0;
  }

  void Examine(const SourceFrameSet& set) {
    std::vector<std::optional<BoardDetection>> found(rig.cameras.size());
    std::vector<int64_t> stamps(rig.cameras.size(), 0);
    for (int c : cams) {
      if (static_cast<size_t>(c) >= set.images.size() || set.images[c].empty()) continue;
      const bool bayer = rig.cameras[c].pixel_format == PixelFormat::kBayerRg8;
      // The board flat on the table is small and oblique: searched at full size.
      BoardDetectorOptions detector = options.detector;
      if (progress.step == SessionStep::kTable) {
        detector.downscale_above_width = std::max(detector.downscale_above_width, 1 << 20);
        detector.thorough = true;
      }
      BoardDetection d = DetectBoard(options.board, detector, set.images[c], bayer);
      stamps[c] = set.timestamps_ns[c];
      if (d.found()) found[c] = std::move(d);
    }
    bool capture = false;
    {
      std::lock_guard<std::mutex> lock(mutex);
      capture = capture_requests > 0;
    }
    std::vector<int> still;
    for (int c : cams) {
      if (found[c] && Still(c, stamps[c], *found[c])) still.push_back(c);
    }
    const SessionStep step = progress.step;
    // After a step change the board is still where the last step had it for a while (a person
    // walks to the table; the simulator builds the next scene): nothing is kept by itself then.
    for (int c : cams) newest_stamp_ns = std::max(newest_stamp_ns, stamps[c]);
    bool settling = false;
    for (int c : cams) settling |= stamps[c] > 0 && stamps[c] < step_started_ns + SecondsToNanos(kStepSettleS);
    if (settling && !capture) still.clear();
    std::vector<int> taken;
    std::string note;
    if (step == SessionStep::kIntrinsics) {
      for (int c : cams) {
        if (!found[c]) continue;
        const bool keep = capture || (options.auto_capture && std::find(still.begin(), still.end(), c) != still.end() &&
                                      New(c, *found[c]));
        if (keep) {
          Keep(c, next_pose++, stamps[c], *found[c]);
          taken.push_back(c);
        }
      }
    } else if (step == SessionStep::kExtrinsics) {
      const std::vector<int>& candidates = capture ? cams : still;
      std::vector<int> seen;
      bool any_new = false;
      for (int c : candidates) {
        if (!found[c]) continue;
        seen.push_back(c);
        any_new |= New(c, *found[c]);
      }
      if (seen.size() >= 2 && (capture || (options.auto_capture && any_new))) {
        const int pose = next_pose++;
        for (int c : seen) Keep(c, pose, stamps[c], *found[c]);
        taken = seen;
        std::lock_guard<std::mutex> lock(mutex);
        ++progress.extrinsics_views;
      } else if (capture) {
        note = seen.size() < 2 ? "the board must be seen by two or more cameras at once" : "";
      }
    } else if (step == SessionStep::kTable) {
      const std::vector<int>& candidates = capture ? cams : still;
      std::vector<int> seen;
      for (int c : candidates) {
        // A pose of an earlier step (the board not yet laid down) is not a placement.
        bool earlier = false;
        for (const BoardDetection& k : kept_before[static_cast<size_t>(c)]) {
          earlier |= found[c] && MeanCornerDistance(k, *found[c]) < options.new_pose_px * rig.cameras[c].model.image_width;
        }
        if (found[c] && !earlier) seen.push_back(c);
      }
      if (!seen.empty()) {
        // Which placement: the one whose first detection (in the same camera) is near.
        int placement = -1;
        for (size_t k = 0; k < placement_refs.size() && placement < 0; ++k) {
          const int rc = placement_ref_camera[k];
          if (found[rc] && MeanCornerDistance(placement_refs[k], *found[rc]) <
                               0.03 * rig.cameras[rc].model.image_width) {
            placement = static_cast<int>(k);
          }
        }
        if (placement < 0 && placement_refs.size() < options.placements.size()) {
          placement = static_cast<int>(placement_refs.size());
          placement_refs.push_back(*found[seen.front()]);
          placement_ref_camera.push_back(seen.front());
          placement_last_ns.push_back(0);
        }
        const int64_t t = stamps[seen.front()];
        if (placement >= 0 && progress.placement_views[placement] < options.table_views &&
            (capture || (options.auto_capture && t - placement_last_ns[placement] >= SecondsToNanos(0.15)))) {
          const Eigen::Isometry3d table_from_board = options.placements[placement].TableFromBoard(options.board);
          for (int c : seen) Keep(c, kPlacementPoseBase + placement, stamps[c], *found[c], table_from_board, placement);
          placement_last_ns[placement] = t;
          taken = seen;
          std::lock_guard<std::mutex> lock(mutex);
          ++progress.placement_views[placement];
        } else if (capture && placement < 0) {
          note = "the board is not at a new placement and matches none seen so far";
        }
      }
    }

    if (step == SessionStep::kDone && capture) note = "every step has its views: solve";
    bool changed = !taken.empty();
    {
      std::lock_guard<std::mutex> lock(mutex);
      ++progress.frame_sets_examined;
      for (int c : cams) {
        CameraProgress& p = CamProgress(c);
        if (p.board_visible != found[c].has_value()) changed = true;
        p.board_visible = found[c].has_value();
        int views_of_c = 0;
        for (const View& v : views) views_of_c += v.camera == c ? 1 : 0;
        p.views = views_of_c;
        p.coverage = std::count(cells[c].begin(), cells[c].end(), true) / double(kGrid * kGrid);
      }
    }
    if (step == SessionStep::kIntrinsics) {
      for (int c : taken) {
        const double rms = QuickRms(c);
        std::lock_guard<std::mutex> lock(mutex);
        CamProgress(c).rms_px = rms;
      }
    }
    if (capture) {
      std::lock_guard<std::mutex> lock(mutex);
      capture_requests = std::max(0, capture_requests - 1);
      capture_result.clear();
      for (int c : taken) capture_result.push_back(rig.cameras[c].model.name);
      capture_message = note.empty() && taken.empty() ? "the board was not found in any of the session's cameras" : note;
      ++capture_done;
      captured.notify_all();
    }
    if (AdvanceStep()) changed = true;
    Publish(changed);
  }

  // Moves to the next step when this one has what it needs; true when the step changed.
  bool AdvanceStep() {
    std::lock_guard<std::mutex> lock(mutex);
    const SessionStep step = progress.step;
    bool complete = false;
    if (step == SessionStep::kIntrinsics) {
      complete = true;
      for (int c : cams) {
        const CameraProgress& p = CamProgress(c);
        complete &= p.views >= options.intrinsics_views && p.coverage >= options.intrinsics_coverage;
      }
    } else if (step == SessionStep::kExtrinsics) {
      complete = progress.extrinsics_views >= options.extrinsics_views && Linked();
    } else if (step == SessionStep::kTable) {
      complete = std::all_of(progress.placement_views.begin(), progress.placement_views.end(),
                             [&](int n) { return n >= options.table_views; });
    }
    if (!complete) {
      progress.message = StepMessage(step);
      return false;
    }
    SessionStep next = SessionStep::kDone;
    if (options.mode == SessionMode::kFull && step == SessionStep::kIntrinsics) next = SessionStep::kExtrinsics;
    if (options.mode == SessionMode::kFull && step == SessionStep::kExtrinsics) next = SessionStep::kTable;
    progress.step = next;
    for (size_t c = 0; c < kept.size(); ++c) {
      kept_before[c].insert(kept_before[c].end(), kept[c].begin(), kept[c].end());
      kept[c].clear();
    }
    step_started_ns = newest_stamp_ns;
    progress.message = StepMessage(next);
    return true;
  }

  // Every session camera joined to the others through poses seen together.
  bool Linked() const {
    if (cams.size() < 2) return true;
    std::vector<int> group(rig.cameras.size());
    std::iota(group.begin(), group.end(), 0);
    std::function<int(int)> find = [&](int x) { return group[x] == x ? x : group[x] = find(group[x]); };
    std::map<int, int> first_camera_of_pose;
    for (const View& v : views) {
      auto [it, inserted] = first_camera_of_pose.emplace(v.pose_id, v.camera);
      if (!inserted) group[find(v.camera)] = find(it->second);
    }
    for (int c : cams) {
      if (find(c) != find(cams.front())) return false;
    }
    return true;
  }

  std::string StepMessage(SessionStep step) const {
    switch (step) {
      case SessionStep::kIntrinsics:
        return StrCat("intrinsics: hold the board still in front of each camera, near and far, tilted, "
                      "into the image corners (", options.intrinsics_views, " views and ",
                      static_cast<int>(options.intrinsics_coverage * 100), " % coverage per camera)");
      case SessionStep::kExtrinsics:
        return StrCat("extrinsics: hold the board still where two or more cameras see it (",
                      progress.extrinsics_views, " of ", options.extrinsics_views, " poses)");
      case SessionStep::kTable: {
        const size_t k = std::min(placement_refs.size(), options.placements.size() - 1);
        const TablePlacement& p = options.placements[k];
        return StrCat("table: lay the board flat, printed side up, centred at x = ", p.x_m, " m, y = ", p.y_m,
                      " m, its x along the table's length (placement ", k + 1, " of ",
                      options.placements.size(), ")");
      }
      case SessionStep::kDone: return "every view needed is in: solve";
    }
    return "";
  }

  void Publish(bool changed) {
    std::function<void(const SessionProgress&)> l;
    SessionProgress p;
    {
      std::lock_guard<std::mutex> lock(mutex);
      const int64_t now = NowMonotonicNs();
      if (!changed && now - last_publish_ns < SecondsToNanos(0.25)) return;
      last_publish_ns = now;
      l = listener;
      p = progress;
    }
    if (l) l(p);
  }

  // --- solving ---------------------------------------------------------------------------------
  void DoSolve() {
    Result<SessionSolution> r = SolveViews(options, rig, views);
    {
      std::lock_guard<std::mutex> lock(mutex);
      if (progress.state != SessionState::kSolving) return;  // cancelled meanwhile
      if (r.ok()) {
        progress.state = SessionState::kSolved;
        progress.rms_px = r->rms_px;
        progress.message = StrCat("solved: RMS ", r->rms_px, " px; apply to use it");
        const json report = json::parse(r->report_json);
        for (int c : cams) {
          CameraProgress& p = CamProgress(c);
          const json& list = report.contains("bundle") ? report["bundle"]["cameras"] : report["intrinsics"];
          for (const json& j : list) {
            if (j["camera"] == p.name) {
              p.rms_px = j["rms_px"].get<double>();
              p.views_rejected = j["views_rejected"].get<int>();
            }
          }
        }
        solution = std::move(r).value();
      } else {
        progress.state = SessionState::kFailed;
        progress.message = r.status().ToString();
      }
    }
    Publish(true);
  }
};

CalibrationSession::CalibrationSession(std::string id, const SessionOptions& options, std::unique_ptr<Impl> impl)
    : id_(std::move(id)), options_(options), impl_(std::move(impl)) {}

Result<std::unique_ptr<CalibrationSession>> CalibrationSession::Create(std::string id, const SessionOptions& options,
                                                                      const Rig& rig) {
  TTV_RETURN_IF_ERROR(options.Check());
  TTV_RETURN_IF_ERROR(rig.Check());
  auto impl = std::make_unique<Impl>();
  impl->options = options;
  impl->rig = rig;
  for (const std::string& name : options.cameras) {
    if (!rig.Find(name)) {
      std::string names;
      for (const RigCamera& c : rig.cameras) names += (names.empty() ? "" : ", ") + c.model.name;
      return Status::BadField("cameras", StrCat("no camera \"", name, "\" in the rig (", names, ")"));
    }
  }
  for (size_t c = 0; c < rig.cameras.size(); ++c) {
    if (options.cameras.empty() || std::find(options.cameras.begin(), options.cameras.end(),
                                             rig.cameras[c].model.name) != options.cameras.end()) {
      impl->cams.push_back(static_cast<int>(c));
    }
  }
  if (options.mode != SessionMode::kIntrinsics && options.mode != SessionMode::kTable && impl->cams.size() < 2) {
    return Status::BadField("cameras", "extrinsics need two or more cameras");
  }
  impl->looks.resize(rig.cameras.size());
  impl->kept.resize(rig.cameras.size());
  impl->kept_before.resize(rig.cameras.size());
  impl->cells.resize(rig.cameras.size());
  for (auto& c : impl->cells) c.fill(false);
  impl->progress.id = id;
  impl->progress.mode = options.mode;
  impl->progress.state = SessionState::kCollecting;
  impl->progress.step = impl->FirstStep();
  impl->progress.placement_views.assign(
      options.mode == SessionMode::kTable || options.mode == SessionMode::kFull ? options.placements.size() : 0, 0);
  for (int c : impl->cams) {
    CameraProgress p;
    p.name = rig.cameras[c].model.name;
    impl->progress.cameras.push_back(p);
  }
  impl->progress.message = impl->StepMessage(impl->progress.step);
  std::unique_ptr<CalibrationSession> session(new CalibrationSession(std::move(id), options, std::move(impl)));
  Impl* p = session->impl_.get();
  p->worker = std::thread([p] { p->Run(); });
  return session;
}

CalibrationSession::~CalibrationSession() {
  {
    std::lock_guard<std::mutex> lock(impl_->mutex);
    impl_->stopping = true;
    impl_->wake.notify_all();
    impl_->captured.notify_all();
  }
  if (impl_->worker.joinable()) impl_->worker.join();
}

void CalibrationSession::Offer(const SourceFrameSet& set) {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  ++impl_->progress.frame_sets_seen;
  const SessionState state = impl_->progress.state;
  // A failed solve keeps collecting: more views, then solve again.
  if ((state != SessionState::kCollecting && state != SessionState::kFailed) || impl_->busy) return;
  if (!impl_->options.auto_capture && impl_->capture_requests == 0) return;
  impl_->pending = set;
  impl_->wake.notify_all();
}

Result<std::vector<std::string>> CalibrationSession::Capture(double timeout_s) {
  std::unique_lock<std::mutex> lock(impl_->mutex);
  if (impl_->progress.state != SessionState::kCollecting && impl_->progress.state != SessionState::kFailed) {
    return Status(StatusCode::kFailedPrecondition,
                  StrCat("the session is ", SessionStateName(impl_->progress.state), ", not collecting"));
  }
  const uint64_t target = impl_->capture_done + 1;
  ++impl_->capture_requests;
  const bool done = impl_->captured.wait_for(lock, std::chrono::duration<double>(timeout_s), [&] {
    return impl_->stopping || impl_->capture_done >= target;
  });
  if (!done) {
    impl_->capture_requests = std::max(0, impl_->capture_requests - 1);
    return Status(StatusCode::kUnavailable, StrCat("no frame set arrived within ", timeout_s, " s"));
  }
  if (impl_->capture_result.empty()) return Status(StatusCode::kFailedPrecondition, impl_->capture_message);
  return impl_->capture_result;
}

Status CalibrationSession::Solve() {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  const SessionState s = impl_->progress.state;
  if (s != SessionState::kCollecting && s != SessionState::kFailed && s != SessionState::kSolved) {
    return Status(StatusCode::kFailedPrecondition, StrCat("the session is ", SessionStateName(s)));
  }
  impl_->progress.state = SessionState::kSolving;
  impl_->progress.message = "solving";
  impl_->solution.reset();
  impl_->solve_requested = true;
  impl_->wake.notify_all();
  return Status::Ok();
}

Status CalibrationSession::MarkApplied() {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  if (impl_->progress.state != SessionState::kSolved) {
    return Status(StatusCode::kFailedPrecondition,
                  StrCat("the session is ", SessionStateName(impl_->progress.state), ": only a solved one can be applied"));
  }
  impl_->progress.state = SessionState::kApplied;
  impl_->progress.message = "applied: the pipeline runs on this calibration";
  impl_->wake.notify_all();
  return Status::Ok();
}

void CalibrationSession::Cancel() {
  {
    std::lock_guard<std::mutex> lock(impl_->mutex);
    if (impl_->progress.state == SessionState::kApplied) return;
    impl_->progress.state = SessionState::kCancelled;
    impl_->progress.message = "cancelled";
    impl_->pending.reset();
    impl_->wake.notify_all();
  }
  impl_->Publish(true);
}

void CalibrationSession::Fail(const std::string& reason) {
  {
    std::lock_guard<std::mutex> lock(impl_->mutex);
    if (impl_->progress.state != SessionState::kCollecting) return;
    impl_->progress.state = SessionState::kFailed;
    impl_->progress.message = reason;
    impl_->pending.reset();
  }
  impl_->Publish(true);
}

SessionProgress CalibrationSession::progress() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  return impl_->progress;
}

Result<SessionSolution> CalibrationSession::solution() const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  if (!impl_->solution) {
    return Status(StatusCode::kFailedPrecondition,
                  StrCat("no solution: the session is ", SessionStateName(impl_->progress.state)));
  }
  return *impl_->solution;
}

void CalibrationSession::SetListener(std::function<void(const SessionProgress&)> listener) {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  impl_->listener = std::move(listener);
}

}  // namespace ttv::calib
