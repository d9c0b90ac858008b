#include "sim/simulator.h"

#include <algorithm>
#include <cctype>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>
#include <random>
#include <sstream>
#include <thread>

#include "core/config_reader.h"
#include "core/file_util.h"
#include "core/time.h"
#include "sim/racket_look.h"

namespace ttv::sim {
namespace {

namespace fs = std::filesystem;

constexpr double kFirstExposureEnd = 0.01;  // s: the first frame ends after its exposure

// Uniform [0, 1) from a hash, so per-frame randomness does not depend on the rendering order.
double HashUniform(uint64_t a, uint64_t b, uint64_t c) {
  uint64_t h = a * 0x9E3779B97F4A7C15ULL ^ (b + 0x632BE59BD9B4E019ULL) * 0xBF58476D1CE4E5B9ULL ^
               (c + 1) * 0x94D049BB133111EBULL;
  h ^= h >> 31;
  h *= 0xD6E8FEB86659FD93ULL;
  h ^= h >> 32;
  return static_cast<double>(h >> 11) * (1.0 / 9007199254740992.0);
}

std::string Json3(const Eigen::Vector3d& v) {
  std::ostringstream out;
  out << std::setprecision(9) << "[" << v.x() << ", " << v.y() << ", " << v.z() << "]";
  return out.str();
}

std::string JsonList(const std::vector<std::string>& names) {
  std::string out = "[";
  for (size_t i = 0; i < names.size(); ++i) out += (i ? ", \"" : "\"") + names[i] + "\"";
  return out + "]";
}

// Whether `renderer`'s camera sees the sample's ball: in the image, not behind the static scene,
// not behind the racket or the player.
bool BallSeen(const CameraRenderer& renderer, const SceneSample& sample) {
  const Eigen::Vector3d centre = renderer.camera().model.CenterInTable();
  const Eigen::Vector3d to_ball = sample.ball->position - centre;
  if (!renderer.Sees(sample.ball->position)) return false;
  return NearestDynamicHit(centre, to_ball.normalized(), sample, false, true) >= to_ball.norm() - kBallRadius;
}

// A ball slower than this is not in play (2D labels).
constexpr double kInPlaySpeed = 1.5;  // m/s

}  // namespace

Status SimulatorOptions::Check() const {
  TTV_RETURN_IF_ERROR(scene.Check());
  TTV_RETURN_IF_ERROR(rig.Check());
  TTV_RETURN_IF_ERROR(render.Check().WithPrefix("render"));
  TTV_OPTION_GE(time_offset_max_s, 0.0);
  TTV_OPTION_LE(time_offset_max_s, 0.1);
  for (const double offset : time_offsets_s) {
    if (!(offset >= 0.0 && offset <= 0.1)) {
      return Status::BadField("time_offsets_s", StrCat("offsets must be in [0, 0.1] s, got ", offset));
    }
  }
  TTV_OPTION_GE(timestamp_jitter_s, 0.0);
  TTV_OPTION_LE(timestamp_jitter_s, 0.001);
  TTV_OPTION_GE(drop_probability, 0.0);
  TTV_OPTION_LT(drop_probability, 0.5);
  return Status::Ok();
}

Status CheckRenderableInMemory(const SimulatorOptions& options) {
  if (options.render.compression == RenderOptions::Compression::kH264) {
    return Status::BadField("render.compression", StrCat("scenario ", options.name, ": h264 needs a "
                                                         "written dataset (ttvision simulate, then "
                                                         "process its folder); jpeg works in memory"));
  }
  return Status::Ok();
}

Result<SimulatorOptions> LoadScenario(const std::string& name_or_file,
                                      const std::string& scenarios_dir) {
  std::error_code ec;
  const bool is_file = name_or_file.find('/') != std::string::npos || name_or_file.ends_with(".yaml") ||
                       name_or_file.ends_with(".yml");
  std::string path = name_or_file;
  if (!is_file) {
    // A name: looked up in the scenarios folder (outside the source tree, the one the build came
    // from).
    const bool valid = !name_or_file.empty() && name_or_file.size() <= 64 &&
                       std::all_of(name_or_file.begin(), name_or_file.end(), [](char c) {
                         return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-';
                       });
    const std::string scenarios_dir_used = ResolveConfigPath(scenarios_dir);
    path = scenarios_dir_used + "/" + name_or_file + ".yaml";
    if (!valid || !fs::is_regular_file(path, ec)) {
      std::string known;
      if (fs::is_directory(scenarios_dir_used, ec)) {
        for (const auto& entry : fs::directory_iterator(scenarios_dir_used, ec)) {
          if (entry.path().extension() == ".yaml") {
            known += (known.empty() ? "" : " | ") + entry.path().stem().string();
          }
        }
      }
      const std::string shown = name_or_file.size() > 64 ? name_or_file.substr(0, 64) + "..." : name_or_file;
      return Status::NotFound(StrCat("unknown scenario \"", shown, "\" (", known, ", or a .yaml file)"));
    }
  } else {
    // A file: a regular .yaml file of at most 1 MiB (never a device, a folder or anything else
    // whose content an error message could quote).
    if (!name_or_file.ends_with(".yaml") && !name_or_file.ends_with(".yml")) {
      return Status::Invalid("a scenario file must end in .yaml or .yml");
    }
    if (name_or_file.size() > 4096 || !fs::is_regular_file(path, ec)) {
      return Status::NotFound(StrCat("no scenario file ", name_or_file.substr(0, 256)));
    }
    const uintmax_t size = fs::file_size(path, ec);
    if (ec || size > (1u << 20)) return Status::Invalid(StrCat(name_or_file, ": a scenario file is at most 1 MiB"));
  }
  Result<ConfigReader> reader = ConfigReader::FromFile(path);
  if (!reader.ok()) return reader.status();
  SimulatorOptions options;
  options.name = fs::path(path).stem().string();
  ConfigSection root = reader->Root();
  SceneOptions& scene = options.scene;
  root.GetEnum("type", kScenarioTypes, &scene.type);
  scene.duration_s = -1.0;  // not given: below
  root.Get("duration_s", &scene.duration_s);
  int64_t seed = static_cast<int64_t>(scene.seed);
  root.Get("seed", &seed);
  if (seed < 0) root.Fail("seed", "must be >= 0");
  scene.seed = static_cast<uint64_t>(seed);
  root.Get("player", &scene.player);
  std::vector<std::string> strokes;
  root.Get("strokes", &strokes);
  for (const std::string& name : strokes) {
    StrokeType type;
    if (!ParseStrokeType(name, &type)) {
      root.Fail("strokes", StrCat("unknown stroke type \"", name,
                                  "\" (counter_hit | left_spin | right_spin | top_spin | "
                                  "back_spin)"));
      break;
    }
    scene.stroke_types.push_back(type);
  }
  root.Get("racket_poses", &scene.racket_poses);
  root.Get("pose_hold_s", &scene.pose_hold_s);
  if (scene.duration_s == -1.0) {
    // racket_poses lasts as long as its poses, calibration_board as its plan (0); the others 10 s.
    scene.duration_s = scene.type == ScenarioType::kRacketPoses
                           ? scene.racket_poses * scene.pose_hold_s
                       : scene.type == ScenarioType::kCalibrationBoard ? 0.0
                                                                       : 10.0;
  }
  root.GetEnum("board", {{"checkerboard", BoardType::kCheckerboard}, {"charuco", BoardType::kCharuco}},
               &scene.board);
  root.Get("board_columns", &scene.board_columns);
  root.Get("board_rows", &scene.board_rows);
  root.Get("board_square_m", &scene.board_square_m);
  root.Get("board_hold_s", &scene.board_hold_s);
  root.GetEnum("calibration_mode",
               {{"intrinsics", CalibrationMode::kIntrinsics},
                {"extrinsics", CalibrationMode::kExtrinsics},
                {"table", CalibrationMode::kTable},
                {"full", CalibrationMode::kFull}},
               &scene.calibration_mode);
  root.Get("board_cameras", &scene.board_cameras);
  root.Get("intrinsics_views", &scene.intrinsics_views);
  root.Get("extrinsics_views", &scene.extrinsics_views);
  root.Get("board_thickness_m", &scene.board_thickness_m);
  if (root.Has("table_placements")) {
    // A list of maps {x_m, y_m, yaw_deg} (the config reader reads no lists of lists).
    scene.table_placements.clear();
    for (ConfigSection item : root.List("table_placements")) {
      BoardPlacement placement;
      item.Get("x_m", &placement.x_m);
      item.Get("y_m", &placement.y_m);
      item.Get("yaw_deg", &placement.yaw_deg);
      scene.table_placements.push_back(placement);
    }
  }
  root.Get("launch_speed_min_mps", &scene.launch_speed_min_mps);
  root.Get("racket_looks", &scene.racket_looks);
  // "all": every standard look, in order.
  if (scene.racket_looks.size() == 1 && scene.racket_looks[0] == "all") {
    scene.racket_looks.clear();
    for (const RacketLook& look : StandardRacketLooks()) scene.racket_looks.push_back(look.name);
  }
  root.Get("launch_speed_max_mps", &scene.launch_speed_max_mps);
  root.Get("launch_spin_max_rad_s", &scene.launch_spin_max_rad_s);
  root.Check(scene.Check());

  ConfigSection physics = root.Section("physics");
  physics.GetEnum("bounce_model",
                  {{"physical", BounceModel::kPhysical}, {"linear", BounceModel::kLinear}},
                  &scene.physics.bounce_model);
  physics.Get("table_restitution", &scene.physics.table.restitution);
  physics.Get("table_friction", &scene.physics.table.friction);
  physics.Get("rubber_restitution", &scene.rubber.restitution);
  physics.Get("rubber_friction", &scene.rubber.friction);
  physics.Get("drag_kd", &scene.physics.aero.drag_kd);
  physics.Get("magnus_km", &scene.physics.aero.magnus_km);
  physics.Check(scene.physics.Check());

  ConfigSection rig = root.Section("rig");
  rig.Get("preset", &options.rig.name);
  rig.Get("image_width", &options.rig.image_width);
  rig.Get("image_height", &options.rig.image_height);
  rig.Get("frame_rate", &options.rig.frame_rate);
  rig.Get("exposure_s", &options.rig.exposure_s);
  rig.Get("time_offset_max_s", &options.time_offset_max_s);
  rig.Get("time_offsets_s", &options.time_offsets_s);
  rig.Get("timestamp_jitter_s", &options.timestamp_jitter_s);
  rig.Get("drop_probability", &options.drop_probability);
  rig.Check(options.rig.Check());

  ConfigSection render = root.Section("render");
  render.Get("motion_samples", &options.render.motion_samples);
  render.Get("noise", &options.render.noise);
  render.Get("noise_sigma", &options.render.noise_sigma);
  render.Get("exposure_drift", &options.render.exposure_drift);
  render.Get("white_balance_drift", &options.render.white_balance_drift);
  render.Get("distractors", &options.render.distractors);
  render.GetEnum("ball_color", {{"orange", BallColor::kOrange}, {"white", BallColor::kWhite}},
                 &options.render.ball_color);
  render.Get("bayer", &options.render.bayer);
  render.Get("mono", &options.render.mono);
  render.Get("white_clothes", &options.render.white_clothes);
  using Compression = RenderOptions::Compression;
  render.GetEnum("compression",
                 {{"none", Compression::kNone}, {"jpeg", Compression::kJpeg}, {"h264", Compression::kH264}},
                 &options.render.compression);
  render.Get("jpeg_quality", &options.render.jpeg_quality);
  render.Check(options.render.Check());

  TTV_RETURN_IF_ERROR(reader->Finish());
  const Status check = options.Check();
  if (!check.ok()) return check.WithPrefix(path);
  return options;
}

Result<std::unique_ptr<Simulator>> Simulator::Create(const SimulatorOptions& options) {
  TTV_RETURN_IF_ERROR(options.Check());
  std::unique_ptr<Simulator> sim(new Simulator());
  sim->options_ = options;
  Result<Rig> rig = MakePresetRig(options.rig);
  if (!rig.ok()) return rig.status();
  sim->rig_ = *rig;
  for (RigCamera& camera : sim->rig_.cameras) {
    if (options.render.bayer) camera.pixel_format = PixelFormat::kBayerRg8;
    if (options.render.mono) camera.pixel_format = PixelFormat::kMono8;
    // H.264: the dataset holds one video per camera (WriteDataset).
    if (options.render.compression == RenderOptions::Compression::kH264) camera.source = camera.model.name + ".mkv";
  }
  SceneOptions scene_options = options.scene;
  scene_options.cameras.clear();
  for (const RigCamera& camera : sim->rig_.cameras) scene_options.cameras.push_back(camera.model);
  scene_options.frame_period_s = 1.0 / options.rig.frame_rate;
  scene_options.exposure_s = options.rig.exposure_s;
  scene_options.first_exposure_end_s = kFirstExposureEnd;
  Result<Scene> scene = Scene::Build(scene_options);
  if (!scene.ok()) return scene.status();
  sim->scene_ = std::make_unique<Scene>(std::move(scene).value());
  std::mt19937_64 rng(options.scene.seed * 7919 + 17);
  if (!options.time_offsets_s.empty() && options.time_offsets_s.size() != sim->rig_.cameras.size()) {
    return Status::BadField("time_offsets_s", StrCat(options.time_offsets_s.size(), " offsets for ",
                                                     sim->rig_.cameras.size(), " cameras"));
  }
  for (size_t i = 0; i < sim->rig_.cameras.size(); ++i) {
    sim->renderers_.push_back(std::make_unique<CameraRenderer>(
        sim->rig_.cameras[i], options.render, options.scene.seed * 131 + i));
    // cam0 is the reference clock; the others are offset.
    const double random =
        std::uniform_real_distribution<double>(0.0, options.time_offset_max_s)(rng);
    sim->offsets_s_.push_back(!options.time_offsets_s.empty() ? options.time_offsets_s[i]
                              : i == 0                        ? 0.0
                                                              : random);
  }
  const double max_offset = *std::max_element(sim->offsets_s_.begin(), sim->offsets_s_.end());
  const double usable = sim->scene_->duration_s() - kFirstExposureEnd - max_offset;
  sim->num_frames_ = static_cast<uint64_t>(std::max(0.0, usable) * options.rig.frame_rate);
  return sim;
}

std::optional<double> Simulator::ExposureEnd(size_t camera, uint64_t frame) const {
  const uint64_t seed = options_.scene.seed;
  if (camera != 0 && HashUniform(seed, camera, frame * 2 + 1) < options_.drop_probability) {
    return std::nullopt;
  }
  // Box-Muller from two hashed uniforms: trigger jitter.
  const double u1 = std::max(1e-12, HashUniform(seed, camera, frame * 4 + 2));
  const double u2 = HashUniform(seed, camera, frame * 4 + 3);
  const double jitter =
      options_.timestamp_jitter_s * std::sqrt(-2.0 * std::log(u1)) * std::cos(2 * M_PI * u2);
  return kFirstExposureEnd + frame / options_.rig.frame_rate + offsets_s_[camera] + jitter;
}

FrameSet Simulator::Render(uint64_t frame) const {
  FrameSet set;
  Render(frame, &set);
  return set;
}

void Simulator::Render(uint64_t frame, FrameSet* out) const {
  FrameSet& set = *out;
  set.frame = frame;
  set.images.resize(renderers_.size());
  set.timestamps_ns.assign(renderers_.size(), -1);
  // Cameras render in parallel, two at a time (the machine's cores).
  auto render = [&](size_t i) {
    const std::optional<double> t = ExposureEnd(i, frame);
    if (!t) {
      set.images[i] = cv::Mat();
      return;
    }
    renderers_[i]->Render(*scene_, *t, frame, &set.images[i]);
    set.timestamps_ns[i] = options_.start_time_ns + SecondsToNanos(*t);
  };
  const size_t n = renderers_.size();
  std::thread helper([&] {
    for (size_t i = 1; i < n; i += 2) render(i);
  });
  for (size_t i = 0; i < n; i += 2) render(i);
  helper.join();
}

std::string Simulator::TruthJson(uint64_t frame) const {
  const double t = kFirstExposureEnd + frame / options_.rig.frame_rate + offsets_s_[0];
  const double previous = t - 1.0 / options_.rig.frame_rate;
  const SceneSample sample = scene_->At(t);
  std::ostringstream out;
  out << std::setprecision(9);
  out << "{\"frame\": " << frame << ", \"timestamp_ns\": "
      << options_.start_time_ns + SecondsToNanos(t);
  // Ball.
  if (sample.ball) {
    std::vector<std::string> seen;
    for (const auto& renderer : renderers_) {
      if (BallSeen(*renderer, sample)) seen.push_back(renderer->camera().model.name);
    }
    out << ", \"ball\": {\"position\": " << Json3(sample.ball->position)
        << ", \"velocity\": " << Json3(sample.ball->velocity)
        << ", \"spin\": " << Json3(sample.ball->spin) << ", \"visible_in\": " << JsonList(seen)
        << "}";
  } else {
    out << ", \"ball\": null";
  }
  // Racket: visible where its red face is towards the camera and nothing is in front.
  if (sample.racket) {
    const RacketState& racket = *sample.racket;
    std::vector<std::string> seen;
    for (const auto& renderer : renderers_) {
      const Eigen::Vector3d centre = renderer->camera().model.CenterInTable();
      const Eigen::Vector3d to_racket = racket.position - centre;
      if (racket.normal().dot(-to_racket) <= 0.0 || !renderer->Sees(racket.position)) continue;
      SceneSample blockers = sample;
      blockers.racket.reset();
      if (NearestDynamicHit(centre, to_racket.normalized(), blockers, true, false) <
          to_racket.norm() - 0.005) {
        continue;
      }
      seen.push_back(renderer->camera().model.name);
    }
    const Eigen::Quaterniond& q = racket.orientation;
    out << ", \"racket\": {\"position\": " << Json3(racket.position)
        << ", \"normal\": " << Json3(racket.normal())
        << ", \"orientation\": [" << q.w() << ", " << q.x() << ", " << q.y() << ", " << q.z()
        << "], \"speed\": " << racket.velocity.norm() << ", \"visible_in\": " << JsonList(seen);
    if (sample.racket_look != nullptr) out << ", \"look\": \"" << sample.racket_look->name << "\"";
    out << "}";
  } else {
    out << ", \"racket\": null";
  }
  // Calibration board: its pose, and the cameras that see its print whole and unoccluded.
  if (options_.scene.type == ScenarioType::kCalibrationBoard) {
    if (sample.board) {
      const BoardPose& board = *sample.board;
      std::vector<std::string> seen;
      for (const auto& renderer : renderers_) {
        if (ViewBoard(renderer->camera().model, board).whole())
          seen.push_back(renderer->camera().model.name);
      }
      const Eigen::Quaterniond& q = board.table_from_board;
      out << ", \"board\": {\"type\": \""
          << (board.type == BoardType::kCharuco ? "charuco" : "checkerboard")
          << "\", \"columns\": " << board.cols << ", \"rows\": " << board.rows
          << ", \"square_m\": " << board.square_m << ", \"position\": " << Json3(board.position)
          << ", \"orientation\": [" << q.w() << ", " << q.x() << ", " << q.y() << ", " << q.z()
          << "], \"visible_in\": " << JsonList(seen) << "}";
    } else {
      out << ", \"board\": null";
    }
  }
  // Stroke under way; `hit` on the frame nearest its contact (or peak speed).
  if (sample.stroke != nullptr) {
    const double half_frame = 0.5 / options_.rig.frame_rate;
    const bool hit = std::abs(sample.stroke->contact_time_s - t) <= half_frame &&
                     sample.stroke->contact_time_s - t < half_frame;
    out << ", \"stroke\": {\"type\": \"" << StrokeTypeName(sample.stroke->type)
        << "\", \"hit\": " << (hit ? "true" : "false") << "}";
  } else {
    out << ", \"stroke\": null";
  }
  out << ", \"events\": [";
  bool first = true;
  for (const SceneEvent& event : scene_->EventsBetween(previous, t)) {
    out << (first ? "" : ", ") << "{\"type\": \"" << event.type
        << "\", \"timestamp_ns\": " << options_.start_time_ns + SecondsToNanos(event.time_s)
        << ", \"position\": " << Json3(event.position);
    if (event.type != "hit") {
      out << ", \"velocity_in\": " << Json3(event.velocity_in) << ", \"velocity_out\": " << Json3(event.velocity_out);
    }
    out << "}";
    first = false;
  }
  out << "]}";
  return out.str();
}

Status WriteCalibrationPlan(const Simulator& simulator, const std::string& path) {
  std::ofstream out(path);
  out << "start_s,end_s,step,camera,placement\n";
  const int64_t epoch_ns = simulator.options().start_time_ns;
  const std::vector<CameraModel>& cameras = simulator.scene().options().cameras;
  char line[160];
  for (const CalibrationPlanRow& row : simulator.scene().calibration_plan()) {
    // Seconds on the frames' clock (timestamp_ns / 1e9), to the nanosecond.
    const int64_t start_ns = epoch_ns + SecondsToNanos(row.start_s);
    const int64_t end_ns = epoch_ns + SecondsToNanos(row.end_s);
    const std::string camera = row.camera >= 0 && static_cast<size_t>(row.camera) < cameras.size()
                                   ? cameras[static_cast<size_t>(row.camera)].name
                                   : "";
    std::snprintf(line, sizeof(line), "%lld.%09lld,%lld.%09lld,%s,%s,%d\n",
                  static_cast<long long>(start_ns / 1'000'000'000),
                  static_cast<long long>(start_ns % 1'000'000'000),
                  static_cast<long long>(end_ns / 1'000'000'000),
                  static_cast<long long>(end_ns % 1'000'000'000), CalibrationStepName(row.step),
                  camera.c_str(), row.placement);
    out << line;
  }
  out.close();
  if (!out) return Status::Internal(StrCat(path, ": cannot write"));
  return Status::Ok();
}

std::string Simulator::Labels2dCsv(uint64_t frame) const {
  std::ostringstream out;
  out << std::setprecision(7);
  for (size_t c = 0; c < renderers_.size(); ++c) {
    const CameraRenderer& renderer = *renderers_[c];
    const CameraModel& model = renderer.camera().model;
    char file[64];
    std::snprintf(file, sizeof(file), "%s/%06llu.png", model.name.c_str(), static_cast<unsigned long long>(frame));
    const std::optional<double> end = ExposureEnd(c, frame);
    if (!end) continue;
    // The ball at mid-exposure: the middle of its streak.
    const SceneSample sample = scene_->At(*end - 0.5 * renderer.camera().exposure_s);
    int visible = 0;
    Eigen::Vector2d pixel(0.0, 0.0);
    double radius_px = 0.0;
    if (sample.ball) {
      const double distance = (sample.ball->position - model.CenterInTable()).norm();
      const std::optional<Eigen::Vector2d> projected = model.Project(sample.ball->position);
      if (projected && model.InImage(*projected)) {
        pixel = *projected;
        radius_px = model.fx * kBallRadius / distance;
        // Hidden by the table, the net, the racket or the player, or not in play (slower than
        // kInPlaySpeed: a dead ball dribbling or rolling): not scored.
        visible = BallSeen(renderer, sample) && sample.ball->velocity.norm() >= kInPlaySpeed ? 1 : -1;
      }
    }
    out << "sim," << file << "," << visible << ",";
    if (visible != 0) out << pixel.x() << "," << pixel.y() << "," << radius_px;
    else out << ",,";
    out << "\n";
  }
  return out.str();
}

Status WriteDataset(const Simulator& simulator, const std::string& out_dir,
                    const std::function<void(uint64_t, uint64_t)>& progress, bool images) {
  const fs::path final_dir(out_dir);
  if (fs::exists(final_dir) && !fs::is_empty(final_dir)) {
    return Status::Invalid(StrCat(out_dir, ": exists and is not empty"));
  }
  const fs::path tmp = final_dir.string() + ".tmp";
  std::error_code error;
  fs::remove_all(tmp, error);
  fs::create_directories(tmp, error);
  if (error) return Status::Internal(StrCat(tmp.string(), ": ", error.message()));
  const Rig& rig = simulator.rig();
  const bool h264 = simulator.options().render.compression == RenderOptions::Compression::kH264;
  std::vector<cv::VideoWriter> videos;
  if (images && h264) {
    for (const RigCamera& camera : rig.cameras) {
      const fs::path file = tmp / camera.source;
      videos.emplace_back(file.string(), cv::CAP_FFMPEG, cv::VideoWriter::fourcc('a', 'v', 'c', '1'),
                          rig.frame_rate, cv::Size(camera.model.image_width, camera.model.image_height),
                          camera.pixel_format == PixelFormat::kBgr8);
      if (!videos.back().isOpened()) {
        fs::remove_all(tmp, error);
        return Status::Internal(StrCat(file.string(), ": cannot open an H.264 writer (OpenCV's FFmpeg "
                                                      "backend with libx264)"));
      }
    }
  } else if (images) {
    for (const RigCamera& camera : rig.cameras) fs::create_directories(tmp / camera.model.name);
  }
  TTV_RETURN_IF_ERROR(WriteRig(rig, (tmp / "rig.yaml").string()));
  std::ofstream frames(tmp / "frames.csv");
  std::ofstream truth(tmp / "truth.jsonl");
  std::ofstream labels(tmp / "labels_2d.csv");
  labels << "clip,frame_file,visible,u,v,radius_px\n";
  frames << "frame";
  for (const RigCamera& camera : rig.cameras) frames << "," << camera.model.name << "_ns";
  frames << "\n";
  const std::vector<int> png = {cv::IMWRITE_PNG_COMPRESSION, 1};
  const uint64_t total = simulator.num_frames();
  FrameSet set;
  for (uint64_t frame = 0; frame < total; ++frame) {
    if (images) {
      simulator.Render(frame, &set);
    } else {
      set.timestamps_ns.assign(rig.cameras.size(), -1);
      for (size_t c = 0; c < rig.cameras.size(); ++c) {
        if (const std::optional<double> t = simulator.ExposureEnd(c, frame)) {
          set.timestamps_ns[c] = simulator.options().start_time_ns + SecondsToNanos(*t);
        }
      }
    }
    frames << frame;
    for (size_t c = 0; c < set.timestamps_ns.size(); ++c) {
      frames << ",";
      if (images && h264) {
        // A video holds every frame; a dropped one is black.
        if (set.images[c].empty()) {
          const RigCamera& camera = rig.cameras[c];
          set.images[c] = cv::Mat::zeros(camera.model.image_height, camera.model.image_width,
                                         camera.pixel_format == PixelFormat::kBgr8 ? CV_8UC3 : CV_8UC1);
        }
        videos[c].write(set.images[c]);
      }
      if (set.timestamps_ns[c] < 0) continue;
      frames << set.timestamps_ns[c];
      if (!images || h264) continue;
      char name[32];
      std::snprintf(name, sizeof(name), "%06llu.png", static_cast<unsigned long long>(frame));
      const fs::path file = tmp / rig.cameras[c].model.name / name;
      if (!cv::imwrite(file.string(), set.images[c], png)) {
        fs::remove_all(tmp, error);
        return Status::Internal(StrCat(file.string(), ": cannot write"));
      }
    }
    frames << "\n";
    truth << simulator.TruthJson(frame) << "\n";
    labels << simulator.Labels2dCsv(frame);
    if (progress) progress(frame + 1, total);
  }
  for (cv::VideoWriter& video : videos) video.release();
  frames.close();
  truth.close();
  labels.close();
  if (!frames || !truth || !labels) {
    fs::remove_all(tmp, error);
    return Status::Internal(StrCat(out_dir, ": cannot write frames.csv, truth.jsonl or labels_2d.csv"));
  }
  if (simulator.scene().options().type == ScenarioType::kCalibrationBoard) {
    const Status plan = WriteCalibrationPlan(simulator, (tmp / "calibration_plan.csv").string());
    if (!plan.ok()) {
      fs::remove_all(tmp, error);
      return plan;
    }
  }
  fs::remove(final_dir, error);  // an empty folder may be in the way
  fs::rename(tmp, final_dir, error);
  if (error) return Status::Internal(StrCat(out_dir, ": ", error.message()));
  return Status::Ok();
}

}  // namespace ttv::sim
