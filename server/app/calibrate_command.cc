// ttvision calibrate: the offline calibration of a rig from image sets, with the solvers of a
// REST session (calib/session.h), writing rig.yaml and a quality report.
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <glob.h>
#include <map>
#include <sstream>
#include <thread>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "app/cli.h"
#include "app/commands.h"
#include "calib/calibration.h"
#include "calib/session.h"
#include "capture/dataset.h"
#include "core/file_util.h"
#include "core/time.h"

namespace ttv {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;

// One held-still interval of a simulated calibration (calibration_plan.csv).
struct PlanRow {
  double start_s = 0.0, end_s = 0.0;
  std::string step, camera;
  int placement = -1;
};

Result<std::vector<PlanRow>> ReadPlan(const std::string& path) {
  std::ifstream in(path);
  if (!in) return Status::NotFound(path + ": cannot open");
  std::string line;
  std::getline(in, line);
  if (line.rfind("start_s,end_s,step,camera,placement", 0) != 0) {
    return Status::Invalid(path + ":1: expected the header start_s,end_s,step,camera,placement");
  }
  std::vector<PlanRow> rows;
  for (int n = 2; std::getline(in, line); ++n) {
    if (line.empty()) continue;
    std::vector<std::string> f;
    std::stringstream ss(line);
    for (std::string item; std::getline(ss, item, ',');) f.push_back(item);
    if (line.back() == ',') f.push_back("");
    if (f.size() != 5) return Status::Invalid(StrCat(path, ":", n, ": expected 5 fields"));
    PlanRow r;
    try {
      r.start_s = std::stod(f[0]);
      r.end_s = std::stod(f[1]);
      r.placement = std::stoi(f[4]);
    } catch (const std::exception&) {
      return Status::Invalid(StrCat(path, ":", n, ": bad number"));
    }
    r.step = f[2];
    r.camera = f[3];
    if (r.step != "intrinsics" && r.step != "extrinsics" && r.step != "table") {
      return Status::Invalid(StrCat(path, ":", n, ": unknown step \"", r.step, "\""));
    }
    rows.push_back(r);
  }
  return rows;
}

struct FrameSetRef {
  size_t index = 0;       // dataset frame index, or file index for image lists
  int pose_id = 0;
  int placement = -1;
};

bool ParseBoardArgs(const ArgParser& parser, calib::BoardSpec* board, std::string* error) {
  const std::string& type = parser.Get("board");
  if (type == "charuco") {
    *board = calib::SimCharuco();
  } else if (type == "checkerboard") {
    *board = calib::SimCheckerboard();
  } else {
    *error = "--board: checkerboard | charuco, got \"" + type + "\"";
    return false;
  }
  try {
    if (parser.Has("columns")) board->columns = std::stoi(parser.Get("columns"));
    if (parser.Has("rows")) board->rows = std::stoi(parser.Get("rows"));
    if (parser.Has("square-m")) board->square_m = std::stod(parser.Get("square-m"));
    if (parser.Has("marker-m")) board->marker_m = std::stod(parser.Get("marker-m"));
  } catch (const std::exception&) {
    *error = "--columns, --rows, --square-m, --marker-m: expected numbers";
    return false;
  }
  if (parser.Has("dictionary")) board->dictionary = parser.Get("dictionary");
  const Status checked = board->Check();
  if (!checked.ok()) {
    *error = "board: " + checked.ToString();
    return false;
  }
  return true;
}

std::vector<std::string> Glob(const std::string& pattern) {
  glob_t g{};
  std::vector<std::string> out;
  if (::glob(pattern.c_str(), 0, nullptr, &g) == 0) {
    for (size_t i = 0; i < g.gl_pathc; ++i) out.emplace_back(g.gl_pathv[i]);
  }
  globfree(&g);
  std::sort(out.begin(), out.end());
  return out;
}

void PrintTable(const json& report, const Rig& rig) {
  const json* cams = report.contains("bundle") ? &report["bundle"]["cameras"] : &report["intrinsics"];
  std::printf("%-8s %6s %8s %8s %10s %10s %9s %9s\n", "camera", "views", "rejected", "rms px", "fx", "fy", "cx", "cy");
  for (const json& c : *cams) {
    std::printf("%-8s %6d %8d %8.3f %10.2f %10.2f %9.2f %9.2f\n", c["camera"].get<std::string>().c_str(),
                c["views"].get<int>(), c["views_rejected"].get<int>(), c["rms_px"].get<double>(),
                c["fx"].get<double>(), c["fy"].get<double>(), c["cx"].get<double>(), c["cy"].get<double>());
  }
  if (report.contains("bundle")) {
    for (const json& p : report["bundle"]["pairs"]) {
      std::printf("pair %s-%s: %d poses, stereo RMS %.3f px, epipolar error %.3f px\n",
                  p["cameras"][0].get<std::string>().c_str(), p["cameras"][1].get<std::string>().c_str(),
                  p["views"].get<int>(), p["stereo_rms_px"].get<double>(), p["epipolar_px"].get<double>());
    }
    const json& b = report["bundle"];
    std::printf("bundle: RMS %.3f px, %d iterations (%s) in %.2f s, table %s\n", b["rms_px"].get<double>(),
                b["iterations"].get<int>(), b.value("termination", "").c_str(), b.value("solve_s", 0.0),
                b["table_registered"].get<bool>() ? "registered" : "kept from the rig");
    for (const json& c : b["cameras"]) {
      if (!c.contains("std_dev")) continue;
      const json& s = c["std_dev"];
      std::printf("  %-8s 1-sigma: fx %.3f fy %.3f cx %.3f cy %.3f px, rotation %.4f deg\n",
                  c["camera"].get<std::string>().c_str(), s["intrinsics"][0].get<double>(),
                  s["intrinsics"][1].get<double>(), s["intrinsics"][2].get<double>(),
                  s["intrinsics"][3].get<double>(), s["rotation_deg"].get<double>());
    }
  }
  (void)rig;
}

}  // namespace

int RunCalibrate(const std::vector<std::string>& args) {
  ArgParser parser("calibrate",
                   "Calibrate a rig from image sets: per-camera intrinsics, the extrinsics of every camera "
                   "jointly (bundle adjustment) and the table registration from a board laid at known "
                   "places (calibration_plan.csv of a simulated calibration dataset). Writes rig.yaml and a "
                   "JSON quality report.");
  parser.Option("dataset", "DIR", "a dataset folder (rig.yaml, frames.csv; calibration_plan.csv if simulated)");
  parser.Option("camera", "NAME=GLOB[;NAME=GLOB...]",
                "image files per camera instead of a dataset; the i-th files of every camera form a frame set");
  parser.Option("rig", "RIG.yaml", "starting rig (names, sizes, roles; intrinsics as a first guess)");
  parser.Option("mode", "MODE", "intrinsics | extrinsics | table | full", "full");
  parser.Option("board", "TYPE", "checkerboard | charuco", "checkerboard");
  parser.Option("columns", "N", "squares along the board's x (default: the simulator's board)");
  parser.Option("rows", "N", "squares along y");
  parser.Option("square-m", "M", "square side, metres");
  parser.Option("marker-m", "M", "ChArUco marker side, metres");
  parser.Option("dictionary", "NAME", "ChArUco dictionary (DICT_4X4_50, ...)");
  parser.Option("cameras", "A,B", "only these cameras (default: all)");
  parser.Option("every", "N", "without a plan: every N-th frame set", "1");
  parser.Option("max-rms-px", "PX", "refuse a solution with a larger RMS", "1.0");
  parser.Option("search-width", "PX",
                "checkerboard search on a copy halved while wider than this; the default searches at full size "
                "(slower, finds the small, oblique boards of the table step); 800 for speed", "100000");
  parser.Option("out", "RIG.yaml", "the calibrated rig to write");
  parser.Option("report", "FILE.json", "the quality report to write");
  parser.Option("truth", "RIG.yaml", "compare with this rig (a simulated dataset's truth) and print the errors");
  if (auto exit = parser.Parse(args)) return *exit;

  calib::SessionOptions options;
  std::string error;
  if (!ParseBoardArgs(parser, &options.board, &error)) return parser.BadInput(error);
  if (!calib::ParseSessionMode(parser.Get("mode"), &options.mode)) {
    return parser.BadInput("--mode: intrinsics | extrinsics | table | full, got \"" + parser.Get("mode") + "\"");
  }
  try {
    options.max_rms_px = std::stod(parser.Get("max-rms-px"));
  } catch (const std::exception&) {
    return parser.BadInput("--max-rms-px: expected a number");
  }
  try {
    options.detector.downscale_above_width = std::stoi(parser.Get("search-width"));
    options.detector.thorough = true;  // offline: time matters less than every view
  } catch (const std::exception&) {
    return parser.BadInput("--search-width: expected an integer");
  }
  int every = 1;
  try {
    every = std::stoi(parser.Get("every"));
  } catch (const std::exception&) {
    every = 0;
  }
  if (every < 1) return parser.BadInput("--every: expected an integer >= 1");
  if (parser.Has("dataset") == parser.Has("camera")) return parser.BadInput("give --dataset DIR or --camera NAME=GLOB");
  if (!parser.Has("out") && !parser.Has("report")) return parser.BadInput("--out RIG.yaml or --report FILE is required");

  // Frame sets: a dataset (with its plan, if any) or image lists.
  Rig rig;
  std::optional<Dataset> dataset;
  std::vector<std::vector<std::string>> files;  // per camera, image lists
  std::vector<FrameSetRef> sets;
  if (parser.Has("dataset")) {
    Result<Dataset> opened = Dataset::Open(parser.Get("dataset"), false);
    if (!opened.ok()) return parser.BadInput(opened.status().ToString());
    dataset = std::move(opened).value();
    rig = dataset->rig();
    const std::string plan_path = (fs::path(parser.Get("dataset")) / "calibration_plan.csv").string();
    if (fs::exists(plan_path)) {
      Result<std::vector<PlanRow>> plan = ReadPlan(plan_path);
      if (!plan.ok()) return parser.BadInput(plan.status().ToString());
      const std::vector<DatasetFrame>& frames = dataset->frames();
      // The plan's times are on the frames' clock (timestamp_ns / 1e9).
      const int64_t epoch_ns = 0;
      for (size_t r = 0; r < plan->size(); ++r) {
        const PlanRow& row = (*plan)[r];
        // Frame sets whose every exposure lies inside the still interval.
        std::vector<size_t> inside;
        for (size_t i = 0; i < frames.size(); ++i) {
          bool all_in = !frames[i].timestamps_ns.empty();
          for (int64_t ts : frames[i].timestamps_ns) {
            const double t = NanosToSeconds(ts - epoch_ns);
            all_in &= ts >= 0 && t >= row.start_s + 0.01 && t <= row.end_s;
          }
          if (all_in) inside.push_back(i);
        }
        if (inside.empty()) continue;
        std::vector<size_t> picks;
        if (row.step == "table") {
          for (size_t k = 0; k < std::min<size_t>(3, inside.size()); ++k) picks.push_back(inside[k * inside.size() / 3]);
        } else {
          picks.push_back(inside[inside.size() / 2]);
        }
        for (size_t pick : picks) {
          FrameSetRef ref;
          ref.index = pick;
          ref.placement = row.step == "table" ? row.placement : -1;
          ref.pose_id = ref.placement >= 0 ? 1000000 + ref.placement : static_cast<int>(r);
          sets.push_back(ref);
        }
      }
    } else {
      if (options.mode == calib::SessionMode::kTable) {
        return parser.BadInput("--mode table needs a dataset with calibration_plan.csv (which frames show the placements)");
      }
      for (size_t i = 0; i < dataset->frames().size(); i += static_cast<size_t>(every)) {
        sets.push_back({i, static_cast<int>(i), -1});
      }
    }
  } else {
    std::stringstream ss(parser.Get("camera"));
    for (std::string item; std::getline(ss, item, ';');) {
      const size_t eq = item.find('=');
      if (eq == std::string::npos || eq == 0) return parser.BadInput("--camera: expected NAME=GLOB, got \"" + item + "\"");
      const std::string name = item.substr(0, eq);
      files.push_back(Glob(item.substr(eq + 1)));
      if (files.back().empty()) return parser.BadInput("--camera " + name + ": no file matches \"" + item.substr(eq + 1) + "\"");
      const cv::Mat first = cv::imread(files.back().front(), cv::IMREAD_GRAYSCALE);
      if (first.empty()) return parser.BadInput(files.back().front() + ": not an image");
      RigCamera c;
      c.model.name = name;
      c.model.image_width = first.cols;
      c.model.image_height = first.rows;
      c.model.fx = c.model.fy = 0.0;  // no guess
      c.model.cx = first.cols / 2.0;
      c.model.cy = first.rows / 2.0;
      c.pixel_format = PixelFormat::kMono8;
      rig.cameras.push_back(c);
    }
    size_t n = files.front().size();
    for (const auto& f : files) n = std::min(n, f.size());
    for (size_t i = 0; i < n; i += static_cast<size_t>(every)) sets.push_back({i, static_cast<int>(i), -1});
  }
  if (parser.Has("rig")) {
    Result<Rig> given = ReadRig(parser.Get("rig"));
    if (!given.ok()) return parser.BadInput(given.status().ToString());
    for (RigCamera& c : rig.cameras) {
      if (const RigCamera* g = given->Find(c.model.name)) {
        const std::string source = c.source;
        c = *g;
        c.source = source;
      }
    }
  }
  if (parser.Has("cameras")) {
    std::stringstream ss(parser.Get("cameras"));
    for (std::string name; std::getline(ss, name, ',');) options.cameras.push_back(name);
  }
  for (const std::string& name : options.cameras) {
    if (!rig.Find(name)) return parser.BadInput("--cameras: no camera \"" + name + "\" in the rig");
  }
  if (sets.empty()) return parser.BadInput("no frame sets to calibrate from");

  // Detection, cameras in parallel.
  const bool tty = ::isatty(STDERR_FILENO) != 0;
  std::vector<calib::View> views;
  const int64_t start = NowMonotonicNs();
  for (size_t s = 0; s < sets.size(); ++s) {
    std::vector<cv::Mat> images(rig.cameras.size());
    if (dataset) {
      const Status loaded = dataset->Load(sets[s].index, &images);
      if (!loaded.ok()) return parser.Failure(loaded.ToString());
    } else {
      for (size_t c = 0; c < rig.cameras.size(); ++c) images[c] = cv::imread(files[c][sets[s].index], cv::IMREAD_GRAYSCALE);
    }
    std::vector<calib::BoardDetection> found(rig.cameras.size());
    std::vector<std::thread> threads;
    for (size_t c = 0; c < rig.cameras.size(); ++c) {
      if (images[c].empty()) continue;
      if (!options.cameras.empty() &&
          std::find(options.cameras.begin(), options.cameras.end(), rig.cameras[c].model.name) == options.cameras.end()) {
        continue;
      }
      threads.emplace_back([&, c] {
        found[c] = calib::DetectBoard(options.board, options.detector, images[c],
                                      rig.cameras[c].pixel_format == PixelFormat::kBayerRg8);
      });
      if (threads.size() == 2) {
        for (std::thread& t : threads) t.join();
        threads.clear();
      }
    }
    for (std::thread& t : threads) t.join();
    for (size_t c = 0; c < rig.cameras.size(); ++c) {
      if (!found[c].found()) continue;
      calib::View v;
      v.camera = static_cast<int>(c);
      v.pose_id = sets[s].pose_id;
      v.detection = found[c];
      if (sets[s].placement >= 0) {
        if (static_cast<size_t>(sets[s].placement) >= options.placements.size()) {
          return parser.BadInput(StrCat("calibration_plan.csv names placement ", sets[s].placement, " but only ",
                                        options.placements.size(), " are known"));
        }
        v.placement = sets[s].placement;
        v.table_from_board = options.placements[static_cast<size_t>(v.placement)].TableFromBoard(options.board);
      }
      views.push_back(v);
    }
    if (tty) {
      const double elapsed = NanosToSeconds(NowMonotonicNs() - start);
      std::fprintf(stderr, "\rcalibrate: frame set %zu/%zu, %zu views, %.0f s left   ", s + 1, sets.size(), views.size(),
                   elapsed / (s + 1) * (sets.size() - s - 1));
      if (s + 1 == sets.size()) std::fprintf(stderr, "\n");
    }
  }
  std::printf("%zu frame sets, %zu views found\n", sets.size(), views.size());

  Result<calib::SessionSolution> solution = calib::SolveViews(options, rig, views);
  if (!solution.ok()) return parser.Failure(solution.status().ToString());
  json report = json::parse(solution->report_json);
  PrintTable(report, solution->rig);
  std::printf("RMS %.3f px\n", solution->rms_px);

  if (parser.Has("truth")) {
    Result<Rig> truth = ReadRig(parser.Get("truth"));
    if (!truth.ok()) return parser.BadInput(truth.status().ToString());
    json errors = json::array();
    std::printf("%-8s %12s %10s %12s %11s %14s\n", "camera", "focal err %", "pp err px", "rotation deg", "centre mm",
                "truth pts px");
    for (const calib::CameraTruthError& e : calib::CompareToTruth(solution->rig, *truth)) {
      std::printf("%-8s %12.4f %10.3f %12.4f %11.2f %14.3f\n", e.name.c_str(), 100 * e.focal_error,
                  e.principal_point_px, e.rotation_deg, 1000 * e.centre_m, e.reprojection_px);
      errors.push_back({{"camera", e.name}, {"focal_error", e.focal_error}, {"principal_point_px", e.principal_point_px},
                        {"rotation_deg", e.rotation_deg}, {"centre_m", e.centre_m},
                        {"reprojection_px", e.reprojection_px}, {"points", e.points}});
    }
    report["truth"] = errors;
  }
  if (parser.Has("out")) {
    const Status written = WriteRig(solution->rig, parser.Get("out"));
    if (!written.ok()) return parser.Failure(written.ToString());
  }
  if (parser.Has("report")) {
    const Status written = WriteFileAtomically(parser.Get("report"), report.dump(2) + "\n");
    if (!written.ok()) return parser.Failure(written.ToString());
  }
  return kExitOk;
}

}  // namespace ttv
