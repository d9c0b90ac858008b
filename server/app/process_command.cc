// ttvision process DATASET --out FILE.jsonl [--config FILE] [detector overrides]
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <opencv2/core.hpp>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include "app/app_config.h"
#include "app/cli.h"
#include "app/commands.h"
#include "app/scenario_args.h"
#include "calib/table_corners.h"
#include "capture/dataset.h"
#include "capture/frame_source.h"
#include "core/file_util.h"
#include "core/time.h"
#include "msg/json.h"
#include "pipeline/messages.h"
#include "pipeline/live_pipeline.h"
#include "pipeline/pipeline.h"
#include "sim/simulator.h"
#include "ttvision/v1/envelope.pb.h"

namespace ttv {
namespace {

// A plain video, or a folder of images numbered from 0 (any fixed number of digits), as a rig of
// one ball camera `cam0` with nominal intrinsics (f = the image width): enough for 2D.
Result<Dataset> OpenOneCamera(const std::string& path, double fps) {
  namespace fs = std::filesystem;
  RigCamera camera;
  camera.model.name = "cam0";
  camera.role = CameraRole::kBall;
  std::string dir;
  cv::Mat first;
  if (fs::is_directory(path)) {
    std::vector<std::string> names;
    for (const fs::directory_entry& e : fs::directory_iterator(path)) {
      const std::string ext = e.path().extension().string();
      if (e.is_regular_file() && (ext == ".png" || ext == ".jpg" || ext == ".jpeg" || ext == ".bmp")) {
        names.push_back(e.path().filename().string());
      }
    }
    std::sort(names.begin(), names.end());
    if (names.empty()) return Status::NotFound(StrCat(path, ": no images (.png, .jpg, .bmp)"));
    const std::string& name = names.front();
    const size_t dot = name.rfind('.');
    size_t digits = dot;
    while (digits > 0 && std::isdigit(static_cast<unsigned char>(name[digits - 1]))) --digits;
    if (digits == dot || std::stoll(name.substr(digits, dot - digits)) != 0) {
      return Status::Invalid(StrCat(path, ": the first image, ", name, ", is not numbered 0 (e.g. 0000.png)"));
    }
    camera.source = StrCat(name.substr(0, digits), "%0", dot - digits, "d", name.substr(dot));
    first = cv::imread((fs::path(path) / name).string(), cv::IMREAD_UNCHANGED);
    dir = path;
    if (fps <= 0.0) fps = 25.0;
  } else {
    cv::VideoCapture capture(path);
    if (!capture.isOpened() || !capture.read(first)) return Status::NotFound(StrCat(path, ": not a video or image folder"));
    if (fps <= 0.0) fps = capture.get(cv::CAP_PROP_FPS) > 0.0 ? capture.get(cv::CAP_PROP_FPS) : 25.0;
    dir = fs::absolute(path).parent_path().string();
    camera.source = fs::absolute(path).filename().string();
  }
  if (first.empty()) return Status::Invalid(StrCat(path, ": cannot read the first image"));
  camera.pixel_format = first.channels() == 1 ? PixelFormat::kMono8 : PixelFormat::kBgr8;
  camera.model.image_width = first.cols;
  camera.model.image_height = first.rows;
  camera.model.fx = camera.model.fy = first.cols;
  camera.model.cx = 0.5 * (first.cols - 1);
  camera.model.cy = 0.5 * (first.rows - 1);
  camera.model.translation_cam_from_table = Eigen::Vector3d(0.0, 0.0, 3.0);
  camera.exposure_s = 0.5 / fps;  // unknown: the motion method learns the streak per step itself
  Rig rig;
  rig.frame_rate = fps;
  rig.cameras.push_back(camera);
  return Dataset::FromRig(dir, std::move(rig), /*require_frames_csv=*/false);
}

}  // namespace

int RunProcess(const std::vector<std::string>& args) {
  ArgParser parser("process",
                   "Run the pipeline (the same code as `serve`) over a dataset folder and write "
                   "one ttvision.v1.Envelope per line as JSON: each camera's observations, then "
                   "the ball state and its prediction, then the racket pose, per frame, and each stroke when it is classified. "
                   "Deterministic.");
  parser.Positional("DATASET", "dataset folder (rig.yaml, frames.csv, images), or a recording (.mcap) made with lossless images", /*optional=*/true);
  parser.Option("scenario", "NAME|FILE",
                "instead of a dataset: render this scenario in memory, frame by frame (the images "
                "`ttvision simulate` would write; score with `simulate --truth-only`)");
  AddScenarioOverrides(&parser);
  AddPlayerOverride(&parser);
  parser.Option("out", "FILE.jsonl", "results to write (replaced atomically)");
  parser.Option("config", "FILE", "server config whose `ball` section sets the pipeline (default: built-in defaults)");
  parser.Option("centre-method", "METHOD",
                "override ball.detector.centre_method: moments | seed_lsq | fit_ellipse | ams | direct");
  parser.Flag("no-shadow-correction", "report the streak's centre, not its leading end");
  parser.Option("table-corners", "U1,V1,...,U4,V4",
                "register the one ball camera to the table from the image of its playing surface's corners (pixels, "
                "one long side left to right, then the other right to left): with the motion method it then publishes "
                "monocular bounces (/bounce); a plain video's focal length comes from the corners too");
  parser.Option("focal-px", "F", "with --table-corners: the camera's focal length in pixels, if known");
  parser.Flag("no-roi", "search every full frame (no window around the prediction), ball and racket");
  parser.Flag("no-racket", "leave out the racket and the strokes (racket.enabled: false)");
  parser.Flag("no-strokes", "leave out the stroke classification (stroke.enabled: false)");
  parser.Option("racket-fit", "FIT", "override racket.detector.fit: ls | ams | direct");
  parser.Flag("no-racket-refine", "the racket seed paper's matching alone (no model fit)");
  parser.Flag("compare-ellipse-fits",
              "print the mean overlap degree D (racket seed paper, eq. 7 and Table 1) of LS, AMS and Direct");
  parser.Flag("no-observations", "leave out the per-camera observations");
  parser.Flag("timings", "fill in observations' processing_s (then the output is not deterministic)");
  parser.Option("frames", "N", "process only the first N frames");
  parser.Flag("camera-only",
              "one camera is enough: DATASET may be a plain video file or a folder of numbered images (from 0) "
              "without rig.yaml, read as one ball camera `cam0` (--fps sets its frame rate, default the video's or 25); "
              "the ball is found by motion (ball.detector.method: motion) and its 2D track published; no racket");
  parser.Option("colour", "COLOUR", "override ball.detector.colour: orange | white");
  parser.Option("calibration", "RIG.yaml",
                "process with this calibration (e.g. from `ttvision calibrate`) instead of the dataset's own; "
                "the images are the same");
  if (auto exit = parser.Parse(args)) return *exit;
  if (!parser.Has("out")) return parser.BadInput("--out FILE.jsonl is required");

  PipelineOptions options;
  if (parser.Has("config")) {
    Result<AppConfig> config = LoadAppConfig(parser.Get("config"));
    if (!config.ok()) return parser.BadInput(config.status().ToString());
    options = config->pipeline;
  }
  if (parser.Has("centre-method") &&
      !ball::ParseCentreMethod(parser.Get("centre-method"), &options.detector.centre_method)) {
    return parser.BadInput("--centre-method: expected moments | seed_lsq | fit_ellipse | ams | direct, got '" +
                           parser.Get("centre-method") + "'");
  }
  if (parser.Has("colour") && parser.Get("colour") != "orange" && parser.Get("colour") != "white") {
    return parser.BadInput("--colour: expected orange | white, got '" + parser.Get("colour") + "'");
  }
  if (parser.Has("colour")) {
    options.detector.colour = parser.Get("colour") == "white" ? ball::BallColour::kWhite : ball::BallColour::kOrange;
  }
  const bool camera_only = parser.IsSet("camera-only");
  if (camera_only) {
    options.detector.method = ball::DetectionMethod::kMotion;
    options.racket.enabled = false;
    options.stroke.enabled = false;
  }
  if (parser.IsSet("no-shadow-correction")) options.detector.shadow_correction = false;
  if (parser.IsSet("no-roi")) {
    options.ball_roi = false;
    options.racket.roi = false;
  }
  if (parser.IsSet("no-racket")) options.racket.enabled = false;
  if (parser.IsSet("no-strokes")) options.stroke.enabled = false;
  if (parser.Has("racket-fit") && !racket::ParseEllipseFit(parser.Get("racket-fit"), &options.racket.detector.fit)) {
    return parser.BadInput("--racket-fit: expected ls | ams | direct, got '" + parser.Get("racket-fit") + "'");
  }
  if (parser.IsSet("no-racket-refine")) options.racket.pose.refine = false;
  if (parser.IsSet("compare-ellipse-fits")) options.racket.detector.compare_fits = true;
  size_t limit = SIZE_MAX;
  if (parser.Has("frames")) {
    char* end = nullptr;
    const long long n = std::strtoll(parser.Get("frames").c_str(), &end, 10);
    if (*end != '\0' || n <= 0) return parser.BadInput("--frames: expected a positive integer");
    limit = static_cast<size_t>(n);
  }

  // Frames from a dataset folder, or rendered by the simulator.
  std::optional<Dataset> dataset;
  std::unique_ptr<sim::Simulator> simulator;
  std::unique_ptr<FrameSource> replay;
  Rig replay_rig;
  if (parser.Has("scenario") == parser.Has("DATASET")) {
    return parser.BadInput("give a DATASET folder or --scenario NAME|FILE (one of them)");
  }
  if (parser.Has("scenario")) {
    Result<sim::SimulatorOptions> scenario = sim::LoadScenario(parser.Get("scenario"));
    if (!scenario.ok()) return parser.BadInput(scenario.status().message());
    if (auto exit = ApplyScenarioOverrides(parser, &*scenario)) return *exit;
    if (auto exit = ApplyPlayerOverride(parser, &*scenario)) return *exit;
    if (const Status in_memory = sim::CheckRenderableInMemory(*scenario); !in_memory.ok()) {
      return parser.BadInput(in_memory.message());
    }
    Result<std::unique_ptr<sim::Simulator>> created = sim::Simulator::Create(*scenario);
    if (!created.ok()) return parser.BadInput(created.status().ToString());
    simulator = std::move(*created);
  } else {
    if (parser.Has("duration") || parser.Has("size") || parser.Has("seed") || (parser.Has("fps") && !camera_only)) {
      return parser.BadInput("--duration, --size, --seed and --fps apply to --scenario only (--fps also to --camera-only)");
    }
    if (parser.Get("DATASET").ends_with(".mcap")) {
      // A recording made with lossless images: the frame sets the live pipeline processed.
      SourceOptions source;
      source.type = SourceType::kReplay;
      source.path = parser.Get("DATASET");
      source.realtime = false;
      source.loop = false;
      Result<std::unique_ptr<FrameSource>> opened = FrameSource::Create(source);
      if (!opened.ok()) return parser.BadInput(opened.status().ToString());
      replay = std::move(*opened);
      replay_rig = replay->rig();
    } else if (camera_only && !std::filesystem::exists(std::filesystem::path(parser.Get("DATASET")) / "rig.yaml")) {
      double fps = 0.0;
      if (parser.Has("fps") && (!ParseDouble(parser.Get("fps"), &fps) || fps <= 0.0)) {
        return parser.BadInput("--fps: expected a positive number, got '" + parser.Get("fps") + "'");
      }
      Result<Dataset> opened = OpenOneCamera(parser.Get("DATASET"), fps);
      if (!opened.ok()) return parser.BadInput(opened.status().ToString());
      dataset = std::move(*opened);
    } else {
      Result<Dataset> opened = Dataset::Open(parser.Get("DATASET"), /*require_frames_csv=*/!camera_only);
      if (!opened.ok()) return parser.BadInput(opened.status().ToString());
      dataset = std::move(*opened);
    }
  }
  Rig rig = simulator ? simulator->rig() : replay ? replay_rig : dataset->rig();
  if (parser.Has("calibration")) {
    Result<Rig> calibration = ReadRig(parser.Get("calibration"));
    if (!calibration.ok()) return parser.BadInput(calibration.status().ToString());
    Result<Rig> merged = MergeCalibration(rig, *calibration);
    if (!merged.ok()) return parser.BadInput("--calibration: " + merged.status().ToString());
    rig = std::move(merged).value();
  }
  if (parser.Has("table-corners")) {
    // One ball camera registered to the table from its corners (monocular bounces).
    std::vector<double> v;
    for (const std::string& cell : SplitCsvLine(parser.Get("table-corners"))) {
      double x = 0.0;
      if (!ParseDouble(cell, &x)) return parser.BadInput("--table-corners: '" + cell + "' is not a number");
      v.push_back(x);
    }
    if (v.size() != 8) return parser.BadInput(StrCat("--table-corners: expected 8 numbers (u,v of 4 corners), got ", v.size()));
    RigCamera* camera = nullptr;
    for (RigCamera& c : rig.cameras) {
      if (c.SeesBall() && camera == nullptr) camera = &c;
      else if (c.SeesBall()) return parser.BadInput("--table-corners: the rig has more than one ball camera");
    }
    if (camera == nullptr) return parser.BadInput("--table-corners: the rig has no ball camera");
    calib::TableCornerPixels corners;
    for (size_t i = 0; i < 4; ++i) corners[i] = Eigen::Vector2d(v[2 * i], v[2 * i + 1]);
    double focal = 0.0;
    if (parser.Has("focal-px")) {
      if (!ParseDouble(parser.Get("focal-px"), &focal) || focal <= 0.0) {
        return parser.BadInput("--focal-px: expected a positive number, got '" + parser.Get("focal-px") + "'");
      }
      camera->model.fx = camera->model.fy = focal;
    }
    // A plain video's camera has no calibration: its focal length comes from the corners.
    const bool estimate = focal <= 0.0 && camera_only && !std::filesystem::exists(std::filesystem::path(parser.Get("DATASET")) / "rig.yaml");
    double rms = 0.0;
    Result<CameraModel> registered = calib::RegisterTableFromCorners(camera->model, corners, estimate, &rms);
    if (!registered.ok()) return parser.BadInput("--table-corners: " + registered.status().message());
    camera->model = *registered;
    TTV_LOG(INFO) << "registered " << camera->model.name << " to the table from its corners: f " << camera->model.fx
                  << " px, centre " << camera->model.CenterInTable().transpose() << " m, corner RMS " << rms << " px";
  } else if (parser.Has("focal-px")) {
    return parser.BadInput("--focal-px goes with --table-corners");
  }
  Result<std::unique_ptr<Pipeline>> pipeline = Pipeline::Create(options, rig);
  if (!pipeline.ok()) return parser.BadInput(pipeline.status().ToString());

  const bool tty = ::isatty(STDERR_FILENO) != 0;
  size_t total = std::min<size_t>(limit, simulator ? simulator->num_frames() : replay ? SIZE_MAX : dataset->frames().size());
  const int64_t start = NowMonotonicNs();
  std::string out;
  uint64_t seq = 0;
  size_t measured = 0, racket_measured = 0, strokes = 0;
  std::array<double, 3> overlap_sum{};
  size_t overlap_count = 0;
  double detection_s = 0.0;
  std::vector<cv::Mat> images;
  sim::FrameSet rendered;
  SourceFrameSet replayed;
  std::vector<ttvision::v1::Envelope> envelopes;
  for (size_t k = 0; k < total; ++k) {
    PipelineInput input;
    if (replay) {
      if (replay->Read(kNanosPerSecond, &replayed) != FrameSource::Next::kFrameSet) {
        total = k;
        break;
      }
      input.frame = replayed.frame;
      input.timestamps_ns = replayed.timestamps_ns;
      for (const cv::Mat& image : replayed.images) input.images.push_back(&image);
    } else if (simulator) {
      simulator->Render(k, &rendered);
      input.frame = rendered.frame;
      input.timestamps_ns = rendered.timestamps_ns;
      for (const cv::Mat& image : rendered.images) input.images.push_back(&image);
    } else {
      const Status loaded = dataset->Load(k, &images);
      if (!loaded.ok()) return parser.Failure(loaded.ToString());
      input.frame = dataset->frames()[k].frame;
      input.timestamps_ns = dataset->frames()[k].timestamps_ns;
      for (const cv::Mat& image : images) input.images.push_back(&image);
    }
    Result<PipelineResult> result = (*pipeline)->Process(input);
    if (!result.ok()) return parser.Failure(result.status().ToString());
    for (CameraResult& c : result->cameras) {
      detection_s += c.processing_s;
      if (c.racket && c.racket->overlaps[0] >= 0.0) {
        for (size_t f = 0; f < 3; ++f) overlap_sum[f] += c.racket->overlaps[f];
        ++overlap_count;
      }
      if (!parser.IsSet("timings")) c.processing_s = 0.0;
    }
    if (parser.IsSet("no-observations")) result->cameras.clear();
    if (result->ball && result->ball->measured) ++measured;
    if (result->racket && result->racket->measured) ++racket_measured;
    if (result->stroke) ++strokes;
    envelopes.clear();
    AppendEnvelopes(*result, rig, &envelopes);
    for (ttvision::v1::Envelope& e : envelopes) {
      e.set_seq(seq++);
      out += EnvelopeToJson(e);
      out += '\n';
    }
    if (tty && replay && k % 10 == 9) {
      std::fprintf(stderr, "\rprocess: frame set %zu of the recording   ", k + 1);
    } else if (tty && !replay && (k % 10 == 9 || k + 1 == total)) {
      const double elapsed = NanosToSeconds(NowMonotonicNs() - start);
      std::fprintf(stderr, "\rprocess: frame %zu/%zu (%3.0f %%), %.1f s left   ", k + 1, total,
                   100.0 * (k + 1) / total, elapsed / (k + 1) * (total - k - 1));
      if (k + 1 == total) std::fprintf(stderr, "\n");
    }
  }
  const Status written = WriteFileAtomically(parser.Get("out"), out);
  if (!written.ok()) return parser.Failure(written.ToString());
  const double elapsed = NanosToSeconds(NowMonotonicNs() - start);
  std::printf("processed %zu frames: ball measured in %zu, racket in %zu, %zu strokes; %.2f ms per frame set (detection %.2f ms per image), wrote %s\n",
              total, measured, racket_measured, strokes, total > 0 ? 1e3 * elapsed / total : 0.0,
              total > 0 ? 1e3 * detection_s / std::max<size_t>(1, total * rig.cameras.size()) : 0.0,
              parser.Get("out").c_str());
  if (overlap_count > 0) {
    std::printf("racket outline ellipse fits, mean overlap degree D (eq. 7) over %zu outlines: LS %.2f %%, AMS %.2f %%, Direct %.2f %%\n",
                overlap_count, 100.0 * overlap_sum[0] / overlap_count, 100.0 * overlap_sum[1] / overlap_count,
                100.0 * overlap_sum[2] / overlap_count);
  }
  return kExitOk;
}

}  // namespace ttv
