// The calibration session's options and names, and the solve shared by the session and
// `ttvision calibrate` (SolveViews): intrinsics per camera, then the bundle over the views.
#include <cmath>
#include <map>

#include <nlohmann/json.hpp>

#include "calib/session.h"
#include "core/enum_names.h"
#include "core/logging.h"

namespace ttv::calib {
namespace {

using json = nlohmann::json;

json ViewsJson(const std::vector<ViewError>& views, const Rig& rig) {
  json out = json::array();
  for (const ViewError& v : views) {
    json j{{"camera", rig.cameras[v.camera].model.name}, {"pose", v.pose_id}, {"rms_px", v.rms_px}, {"used", v.used}};
    if (!v.reason.empty()) j["reason"] = v.reason;
    out.push_back(j);
  }
  return out;
}

// The rigid motion that takes `before`'s table frame to `solved`'s, averaged over the cameras
// `solved` re-posed (those that saw a placement), applied to every camera of `before`.
Result<json> MoveRigRigidly(const Rig& before, const Rig& solved, const std::vector<int>& cams,
                            const std::vector<View>& views, Rig* out) {
  std::vector<Eigen::Isometry3d> motions;
  std::vector<std::string> seen;
  for (int c : cams) {
    if (std::none_of(views.begin(), views.end(), [&](const View& v) { return v.camera == c; })) continue;
    auto pose = [](const CameraModel& m) {
      Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
      t.linear() = m.rotation_cam_from_table;
      t.translation() = m.translation_cam_from_table;
      return t;
    };
    // old_table_from_new_table = cam_from_old^-1 * cam_from_new
    motions.push_back(pose(before.cameras[c].model).inverse() * pose(solved.cameras[c].model));
    seen.push_back(before.cameras[c].model.name);
  }
  if (motions.empty()) {
    return Status(StatusCode::kFailedPrecondition, "no camera saw the board at a placement: the table cannot be registered");
  }
  Eigen::Vector4d q_sum = Eigen::Vector4d::Zero();
  Eigen::Vector3d t_sum = Eigen::Vector3d::Zero();
  const Eigen::Quaterniond q0(motions.front().linear());
  for (const Eigen::Isometry3d& m : motions) {
    Eigen::Quaterniond q(m.linear());
    if (q.dot(q0) < 0) q.coeffs() *= -1.0;
    q_sum += q.coeffs();
    t_sum += m.translation();
  }
  Eigen::Quaterniond q_mean;
  q_mean.coeffs() = q_sum.normalized();
  Eigen::Isometry3d mean = Eigen::Isometry3d::Identity();
  mean.linear() = q_mean.toRotationMatrix();
  mean.translation() = t_sum / static_cast<double>(motions.size());
  json spread = json::array();
  for (size_t i = 0; i < motions.size(); ++i) {
    const Eigen::Isometry3d d = mean.inverse() * motions[i];
    spread.push_back({{"camera", seen[i]}, {"rotation_deg", Eigen::AngleAxisd(d.linear()).angle() * 180.0 / M_PI},
                      {"translation_m", d.translation().norm()}});
  }
  // Every camera of the rig (not only the session's): the rig stays one rigid body.
  *out = before;
  for (RigCamera& camera : out->cameras) {
    CameraModel& m = camera.model;
    Eigen::Isometry3d cam_from_old = Eigen::Isometry3d::Identity();
    cam_from_old.linear() = m.rotation_cam_from_table;
    cam_from_old.translation() = m.translation_cam_from_table;
    const Eigen::Isometry3d cam_from_new = cam_from_old * mean;
    m.rotation_cam_from_table = cam_from_new.linear();
    m.translation_cam_from_table = cam_from_new.translation();
  }
  return json{{"cameras_at_placements", seen},
              {"motion_rotation_deg", Eigen::AngleAxisd(mean.linear()).angle() * 180.0 / M_PI},
              {"motion_translation_m", mean.translation().norm()},
              {"per_camera_disagreement", spread}};
}

// RMS reprojection of the placement views' corners (known on the table) through `rig`.
double PlacementRms(const BoardSpec& board, const Rig& rig, const std::vector<View>& views) {
  double sq = 0.0;
  int n = 0;
  for (const View& v : views) {
    if (!v.table_from_board) continue;
    const CameraModel& m = rig.cameras[v.camera].model;
    for (size_t i = 0; i < v.detection.ids.size(); ++i) {
      const std::optional<Eigen::Vector2d> px = m.Project(*v.table_from_board * board.CornerInBoard(v.detection.ids[i]));
      if (!px) continue;
      sq += (*px - v.detection.pixels[i]).squaredNorm();
      ++n;
    }
  }
  return n > 0 ? std::sqrt(sq / n) : 0.0;
}

}  // namespace

namespace {
constexpr auto kModes = MakeEnumNames<SessionMode>({{SessionMode::kIntrinsics, "intrinsics"},
                                                    {SessionMode::kExtrinsics, "extrinsics"},
                                                    {SessionMode::kTable, "table"},
                                                    {SessionMode::kFull, "full"}});
constexpr auto kSteps = MakeEnumNames<SessionStep>({{SessionStep::kIntrinsics, "intrinsics"},
                                                    {SessionStep::kExtrinsics, "extrinsics"},
                                                    {SessionStep::kTable, "table"},
                                                    {SessionStep::kDone, "done"}});
constexpr auto kStates = MakeEnumNames<SessionState>(
    {{SessionState::kCollecting, "collecting"}, {SessionState::kSolving, "solving"}, {SessionState::kSolved, "solved"},
     {SessionState::kApplied, "applied"}, {SessionState::kFailed, "failed"}, {SessionState::kCancelled, "cancelled"}});
}  // namespace

std::string_view SessionModeName(SessionMode mode) { return kModes.Name(mode, "full"); }

std::string_view SessionStepName(SessionStep step) { return kSteps.Name(step, "done"); }

std::string_view SessionStateName(SessionState state) { return kStates.Name(state, "failed"); }

bool ParseSessionMode(std::string_view text, SessionMode* mode) { return kModes.Parse(text, mode); }

Status SessionOptions::Check() const {
  TTV_RETURN_IF_ERROR(board.Check().WithPrefix("board"));
  TTV_OPTION_GE(intrinsics_views, 4);
  TTV_OPTION_GE(intrinsics_coverage, 0.0);
  TTV_OPTION_LE(intrinsics_coverage, 1.0);
  TTV_OPTION_GE(extrinsics_views, 1);
  TTV_OPTION_GE(table_views, 1);
  TTV_OPTION_GT(still_px, 0.0);
  TTV_OPTION_GE(new_pose_px, 0.0);
  TTV_OPTION_GT(max_rms_px, 0.0);
  TTV_OPTION_GT(time_limit_s, 0.0);
  TTV_OPTION_LE(time_limit_s, 86400.0);
  if ((mode == SessionMode::kTable || mode == SessionMode::kFull) && placements.empty()) {
    return Status::BadField("placements", "table registration needs at least one placement");
  }
  TTV_RETURN_IF_ERROR(detector.Check().WithPrefix("detector"));
  TTV_RETURN_IF_ERROR(intrinsics.Check().WithPrefix("intrinsics"));
  TTV_RETURN_IF_ERROR(bundle.Check().WithPrefix("bundle"));
  return Status::Ok();
}


// ---------------------------------------------------------------------------------------------
// The solve, shared by the session and `ttvision calibrate`.

Result<SessionSolution> SolveViews(const SessionOptions& options, const Rig& rig,
                                   const std::vector<View>& views) {
  TTV_RETURN_IF_ERROR(options.Check());
  std::vector<int> cams;
  for (size_t c = 0; c < rig.cameras.size(); ++c) {
    if (options.cameras.empty() ||
        std::find(options.cameras.begin(), options.cameras.end(), rig.cameras[c].model.name) != options.cameras.end()) {
      cams.push_back(static_cast<int>(c));
    }
  }
  std::vector<std::string> unseen;
  for (int c : cams) {
    if (std::none_of(views.begin(), views.end(), [&](const View& v) { return v.camera == c; })) {
      unseen.push_back(rig.cameras[c].model.name);
    }
  }
  if (views.empty()) return Status(StatusCode::kFailedPrecondition, "no views: the board was not found in any camera");

  SessionSolution out;
  out.rig = rig;
  json report{{"board", options.board.Describe()}, {"mode", std::string(SessionModeName(options.mode))}};
  const bool intrinsics = options.mode == SessionMode::kIntrinsics || options.mode == SessionMode::kFull;
  const bool extrinsics = options.mode != SessionMode::kIntrinsics;

  // Per-camera intrinsics: the session's intrinsics result, or the starting point of the bundle.
  if (intrinsics) {
    if (!unseen.empty()) {
      std::string names;
      for (const std::string& n : unseen) names += (names.empty() ? "" : ", ") + n;
      return Status(StatusCode::kFailedPrecondition, "no views of " + names + ": the board was never found there");
    }
    json cams_json = json::array();
    for (int c : cams) {
      std::vector<View> mine;
      for (const View& v : views) {
        if (v.camera == c) mine.push_back(v);
      }
      // The step is complete at intrinsics_views: the solver takes that many (4 at the least).
      IntrinsicsOptions per_camera = options.intrinsics;
      per_camera.min_views = std::min(per_camera.min_views, std::max(4, options.intrinsics_views));
      Result<IntrinsicsResult> r = CalibrateIntrinsics(options.board, per_camera, rig.cameras[c].model, mine);
      if (!r.ok()) return r.status().WithPrefix(rig.cameras[c].model.name);
      CameraModel& m = out.rig.cameras[c].model;
      m.fx = r->model.fx;
      m.fy = r->model.fy;
      m.cx = r->model.cx;
      m.cy = r->model.cy;
      m.distortion = r->model.distortion;
      int rejected = 0;
      for (const ViewError& e : r->views) rejected += e.used ? 0 : 1;
      cams_json.push_back({{"camera", m.name}, {"rms_px", r->rms_px}, {"views", static_cast<int>(mine.size()) - rejected},
                           {"views_rejected", rejected}, {"fx", m.fx}, {"fy", m.fy}, {"cx", m.cx}, {"cy", m.cy},
                           {"distortion", m.distortion}, {"per_view", ViewsJson(r->views, rig)}});
    }
    report["intrinsics"] = cams_json;
  }

  if (extrinsics) {
    BundleOptions bundle = options.bundle;
    bundle.refine_intrinsics = options.mode == SessionMode::kFull && options.bundle.refine_intrinsics;
    std::vector<View> used;
    for (const View& v : views) {
      if (std::find(cams.begin(), cams.end(), v.camera) == cams.end()) continue;
      if (options.mode == SessionMode::kTable && !v.table_from_board) continue;
      used.push_back(v);
    }
    // The table is registered from the placements' views; full without any keeps the table
    // where the rig had it (relative to the first camera) and says so.
    const bool placed = std::any_of(used.begin(), used.end(), [](const View& v) { return v.table_from_board.has_value(); });
    if (options.mode == SessionMode::kTable && !placed) {
      return Status(StatusCode::kFailedPrecondition,
                    "no view of the board laid at a placement on the table: the table cannot be registered");
    }
    bundle.register_table = placed;
    if (options.mode == SessionMode::kFull && !placed) {
      report["warning"] = "no view of the board at a table placement: the table frame is kept where the rig "
                          "had it, relative to the first camera";
    }
    Result<BundleResult> b = SolveBundle(options.board, bundle, out.rig, used);
    if (!b.ok()) return b.status();
    if (options.mode != SessionMode::kTable && cams.size() > 1 && !b->message.empty()) {
      return Status(StatusCode::kFailedPrecondition, "cameras " + b->message);
    }
    if (options.mode == SessionMode::kTable) {
      // Table registration moves the whole rig rigidly: the cameras keep their poses relative
      // to each other; the motion is the mean over the cameras that saw a placement.
      Result<json> moved = MoveRigRigidly(rig, b->rig, cams, used, &out.rig);
      if (!moved.ok()) return moved.status();
      report["table"] = *moved;
      out.rms_px = PlacementRms(options.board, out.rig, used);
    } else {
      out.rig = b->rig;
      out.rms_px = b->rms_px;
    }
    json cams_json = json::array();
    for (int c : cams) {
      const CameraError& e = b->cameras[static_cast<size_t>(c)];
      const CameraModel& m = out.rig.cameras[c].model;
      cams_json.push_back({{"camera", e.name}, {"rms_px", e.rms_px}, {"views", e.views},
                           {"views_rejected", e.views_rejected}, {"observations", e.observations},
                           {"outliers", e.outliers}, {"fx", m.fx}, {"fy", m.fy}, {"cx", m.cx}, {"cy", m.cy},
                           {"distortion", m.distortion},
                           {"centre_in_table_m", {m.CenterInTable().x(), m.CenterInTable().y(), m.CenterInTable().z()}}});
      if (e.uncertainty.available) {
        const CameraUncertainty& u = e.uncertainty;
        // One standard deviation (ceres::Covariance), the intrinsics in fx fy cx cy k1 k2 p1 p2 k3 order.
        cams_json.back()["std_dev"] = {{"intrinsics", u.intrinsics_std},
                                       {"rotation_deg", u.rotation_std_deg},
                                       {"translation_m", {u.translation_std_m.x(), u.translation_std_m.y(), u.translation_std_m.z()}}};
      }
    }
    json pairs = json::array();
    for (const PairError& p : b->pairs) {
      pairs.push_back({{"cameras", {rig.cameras[p.camera_a].model.name, rig.cameras[p.camera_b].model.name}},
                       {"views", p.views}, {"stereo_rms_px", p.rms_px}, {"epipolar_px", p.epipolar_px}});
    }
    report["bundle"] = {{"rms_px", b->rms_px}, {"iterations", b->iterations},
                        {"termination", b->termination}, {"solver_message", b->solver_message},
                        {"covariance", b->covariance_available}, {"solve_s", b->solve_s},
                        {"table_registered", b->table_registered}, {"cameras", cams_json},
                        {"pairs", pairs}, {"per_view", ViewsJson(b->views, rig)}};
    if (!b->message.empty()) report["bundle"]["message"] = b->message;
  } else {
    double sum = 0.0;
    int n = 0;
    for (const json& c : report["intrinsics"]) {
      sum += c["rms_px"].get<double>() * c["rms_px"].get<double>() * c["views"].get<int>();
      n += c["views"].get<int>();
    }
    out.rms_px = n > 0 ? std::sqrt(sum / n) : 0.0;
  }
  report["rms_px"] = out.rms_px;
  report["max_rms_px"] = options.max_rms_px;
  out.report_json = report.dump(2);
  if (out.rms_px > options.max_rms_px) {
    return Status(StatusCode::kFailedPrecondition,
                  StrCat("the solution's RMS ", out.rms_px, " px is over the limit of ", options.max_rms_px,
                         " px (max_rms_px): refused"));
  }
  TTV_RETURN_IF_ERROR(out.rig.Check());
  return out;
}


}  // namespace ttv::calib
