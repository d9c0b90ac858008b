// ttvision rig show | import-stereo-calib | import-kalibr | export-kalibr | camera-info
#include <cstdio>
#include <iostream>

#include "app/cli.h"
#include "app/commands.h"
#include "core/file_util.h"
#include "core/kalibr.h"
#include "core/rig.h"

namespace ttv {
namespace {

int Show(const std::vector<std::string>& args) {
  ArgParser parser("rig show", "Print a rig file's cameras, roles, intrinsics and placement.");
  parser.Positional("RIG", "rig.yaml");
  if (auto exit = parser.Parse(args)) return *exit;
  const Result<Rig> rig = ReadRig(parser.Get("RIG"));
  if (!rig.ok()) return parser.BadInput(rig.status().message());
  std::printf("%s: %zu cameras, %.6g fps\n", parser.Get("RIG").c_str(), rig->cameras.size(),
              rig->frame_rate);
  std::printf("%-10s %-7s %-10s %9s %9s %8s %8s %8s  %s\n", "name", "role", "size", "fx", "fy",
              "cx", "cy", "k1", "centre in table (m)");
  for (const RigCamera& camera : rig->cameras) {
    const CameraModel& m = camera.model;
    const Eigen::Vector3d c = m.CenterInTable();
    const std::string size = std::to_string(m.image_width) + "x" + std::to_string(m.image_height);
    std::printf("%-10s %-7s %-10s %9.2f %9.2f %8.2f %8.2f %8.4f  (%.3f, %.3f, %.3f)\n",
                m.name.c_str(), std::string(CameraRoleName(camera.role)).c_str(), size.c_str(),
                m.fx, m.fy, m.cx, m.cy, m.distortion[0], c.x(), c.y(), c.z());
  }
  return kExitOk;
}

bool ParseSize(const std::string& text, int* width, int* height) {
  char x = 0;
  char rest = 0;
  return std::sscanf(text.c_str(), "%d%c%d%c", width, &x, height, &rest) == 3 &&
         (x == 'x' || x == 'X') && *width > 0 && *height > 0;
}

bool ParsePositive(const std::string& text, double* value) {
  char* end = nullptr;
  *value = std::strtod(text.c_str(), &end);
  return end != text.c_str() && *end == '\0' && *value > 0.0;
}

int ImportStereoCalibCommand(const std::vector<std::string>& args) {
  ArgParser parser("rig import-stereo-calib",
                   "Convert the intrinsics.yml and extrinsics.yml written by OpenCV's "
                   "samples/cpp/stereo_calib.cpp into a ttvision rig.yaml. The table frame is "
                   "put at the first camera until the table is registered.");
  parser.Option("intrinsics", "FILE", "intrinsics.yml (M1, D1, M2, D2)", "intrinsics.yml");
  parser.Option("extrinsics", "FILE", "extrinsics.yml (R, T, ...)", "extrinsics.yml");
  parser.Option("image-size", "WxH", "image size in pixels, e.g. 1280x1024");
  parser.Option("unit-m", "METRES",
                "length of the sample's square-size unit in metres (0.001 if it was in mm)", "1");
  parser.Option("names", "A,B", "names of the two cameras", "cam0,cam1");
  parser.Option("frame-rate", "FPS", "the rig's frame rate", "150");
  parser.Option("out", "FILE", "rig.yaml to write");
  if (auto exit = parser.Parse(args)) return *exit;
  StereoCalibImportOptions options;
  if (!ParseSize(parser.Get("image-size"), &options.image_width, &options.image_height)) {
    return parser.BadInput("--image-size: expected WxH, e.g. 1280x1024, got \"" +
                           parser.Get("image-size") + "\"");
  }
  if (!ParsePositive(parser.Get("unit-m"), &options.metres_per_unit)) {
    return parser.BadInput("--unit-m: expected a positive number, got \"" +
                           parser.Get("unit-m") + "\"");
  }
  if (!ParsePositive(parser.Get("frame-rate"), &options.frame_rate)) {
    return parser.BadInput("--frame-rate: expected a positive number");
  }
  const std::string& names = parser.Get("names");
  const size_t comma = names.find(',');
  if (comma == std::string::npos) return parser.BadInput("--names: expected A,B");
  options.name1 = names.substr(0, comma);
  options.name2 = names.substr(comma + 1);
  if (!parser.Has("out")) return parser.BadInput("--out FILE is required");
  const Result<Rig> rig =
      ImportStereoCalib(parser.Get("intrinsics"), parser.Get("extrinsics"), options);
  if (!rig.ok()) return parser.BadInput(rig.status().message());
  const Status written = WriteRig(*rig, parser.Get("out"));
  if (!written.ok()) return parser.Failure(written.message());
  std::cout << "wrote " << parser.Get("out") << "\n";
  return kExitOk;
}

int ImportKalibrCommand(const std::vector<std::string>& args) {
  ArgParser parser("rig import-kalibr",
                   "Convert a Kalibr camchain.yaml (kalibr_calibrate_cameras with pinhole-radtan "
                   "models; the cameras of a camchain-imucam.yaml too) into a ttvision rig.yaml. The "
                   "table frame is put at cam0 until the table is registered.");
  parser.Positional("CAMCHAIN", "camchain.yaml");
  parser.Option("names", "A,B,...", "the cameras' names in the file's order (default: cam0, cam1, ...)");
  parser.Option("frame-rate", "FPS", "the rig's frame rate", "150");
  parser.Option("out", "FILE", "rig.yaml to write");
  if (auto exit = parser.Parse(args)) return *exit;
  KalibrImportOptions options;
  if (!ParsePositive(parser.Get("frame-rate"), &options.frame_rate)) {
    return parser.BadInput("--frame-rate: expected a positive number");
  }
  if (parser.Has("names")) options.names = SplitCsvLine(parser.Get("names"));
  if (!parser.Has("out")) return parser.BadInput("--out FILE is required");
  const Result<Rig> rig = ReadKalibrCamchain(parser.Get("CAMCHAIN"), options);
  if (!rig.ok()) return parser.BadInput(rig.status().message());
  const Status written = WriteRig(*rig, parser.Get("out"));
  if (!written.ok()) return parser.Failure(written.message());
  std::cout << "wrote " << parser.Get("out") << " (" << rig->cameras.size() << " cameras)\n";
  return kExitOk;
}

int ExportKalibrCommand(const std::vector<std::string>& args) {
  ArgParser parser("rig export-kalibr",
                   "Write a rig's cameras as a Kalibr camchain.yaml (pinhole, radtan; each camera's "
                   "T_cn_cnm1 from the one before it). A camera with k3 gets k1 k2 p1 p2 refitted "
                   "without it, refused when that is off by more than --max-refit-px.");
  parser.Positional("RIG", "rig.yaml");
  parser.Option("rostopic", "FORMAT", "each camera's rostopic, %s standing for its name", "/%s/image_raw");
  parser.Option("max-refit-px", "PX", "largest pixel error allowed when k3 is dropped", "0.1");
  parser.Option("out", "FILE", "file to write (default: standard output)");
  if (auto exit = parser.Parse(args)) return *exit;
  const Result<Rig> rig = ReadRig(parser.Get("RIG"));
  if (!rig.ok()) return parser.BadInput(rig.status().message());
  KalibrExportOptions options;
  options.rostopic = parser.Get("rostopic");
  if (!ParsePositive(parser.Get("max-refit-px"), &options.max_refit_error_px)) {
    return parser.BadInput("--max-refit-px: expected a positive number");
  }
  const Result<std::string> text = FormatKalibrCamchain(*rig, options);
  if (!text.ok()) return parser.BadInput(text.status().message());
  if (!parser.Has("out")) {
    std::cout << *text;
    return kExitOk;
  }
  const Status written = WriteFileAtomically(parser.Get("out"), *text);
  return written.ok() ? kExitOk : parser.Failure(written.message());
}

int CameraInfo(const std::vector<std::string>& args) {
  ArgParser parser("rig camera-info",
                   "Write one camera of a rig as a ROS camera_info YAML (plumb_bob).");
  parser.Positional("RIG", "rig.yaml");
  parser.Option("camera", "NAME", "camera name (default: the first camera)");
  parser.Option("out", "FILE", "file to write (default: standard output)");
  if (auto exit = parser.Parse(args)) return *exit;
  const Result<Rig> rig = ReadRig(parser.Get("RIG"));
  if (!rig.ok()) return parser.BadInput(rig.status().message());
  const RigCamera* camera =
      parser.Has("camera") ? rig->Find(parser.Get("camera")) : &rig->cameras.front();
  if (camera == nullptr) {
    return parser.BadInput("--camera: no camera named \"" + parser.Get("camera") + "\" in " +
                           parser.Get("RIG"));
  }
  const std::string yaml = FormatRosCameraInfo(camera->model);
  if (!parser.Has("out")) {
    std::cout << yaml;
    return kExitOk;
  }
  const Status written = WriteFileAtomically(parser.Get("out"), yaml);
  return written.ok() ? kExitOk : parser.Failure(written.message());
}

}  // namespace

int RunRig(const std::vector<std::string>& args) {
  static constexpr char kUsage[] =
      "usage: ttvision rig <action> [options]\n\n"
      "actions:\n"
      "  show RIG                 print a rig file's cameras\n"
      "  import-stereo-calib      convert OpenCV stereo_calib output into rig.yaml\n"
      "  import-kalibr CAMCHAIN   convert a Kalibr camchain.yaml into rig.yaml\n"
      "  export-kalibr RIG        write a rig as a Kalibr camchain.yaml\n"
      "  camera-info RIG          export a camera as ROS camera_info YAML\n";
  if (args.empty()) {
    std::cerr << kUsage;
    return kExitBadInput;
  }
  const std::vector<std::string> rest(args.begin() + 1, args.end());
  if (args[0] == "--help" || args[0] == "-h") {
    std::cout << kUsage;
    return kExitOk;
  }
  if (args[0] == "show") return Show(rest);
  if (args[0] == "import-stereo-calib") return ImportStereoCalibCommand(rest);
  if (args[0] == "import-kalibr") return ImportKalibrCommand(rest);
  if (args[0] == "export-kalibr") return ExportKalibrCommand(rest);
  if (args[0] == "camera-info") return CameraInfo(rest);
  std::cerr << "ttvision rig: unknown action \"" << args[0] << "\" (see ttvision rig --help)\n";
  return kExitBadInput;
}

}  // namespace ttv
