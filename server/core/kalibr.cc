#include "core/kalibr.h"

#include <Eigen/Dense>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <limits>
#include <yaml-cpp/yaml.h>

#include "core/file_util.h"
#include "core/logging.h"

namespace ttv {
namespace {

// A Kalibr camera's key: "cam" followed by its index.
std::string CamKey(size_t i) { return "cam" + std::to_string(i); }

// Reads the numbers of a flow or block sequence of exactly `count` finite values.
Status ReadNumbers(const YAML::Node& node, size_t count, const std::string& where,
                   std::vector<double>* out) {
  if (!node.IsDefined() || node.IsNull()) return Status::Invalid(where + ": missing");
  if (!node.IsSequence()) return Status::Invalid(where + ": expected a list of numbers");
  if (node.size() != count) {
    return Status::Invalid(StrCat(where, ": expected ", count, " numbers, got ", node.size()));
  }
  out->clear();
  for (size_t i = 0; i < node.size(); ++i) {
    double value = 0.0;
    if (!node[i].IsScalar() || !YAML::convert<double>::decode(node[i], value)) {
      return Status::Invalid(StrCat(where, "[", i, "]: expected a number, got \"",
                                    node[i].IsScalar() ? node[i].Scalar() : "a list or map", "\""));
    }
    if (!std::isfinite(value)) return Status::Invalid(StrCat(where, "[", i, "]: not finite"));
    out->push_back(value);
  }
  return Status::Ok();
}

Status ReadString(const YAML::Node& node, const std::string& where, std::string* out) {
  if (!node.IsDefined() || node.IsNull()) return Status::Invalid(where + ": missing");
  if (!node.IsScalar()) return Status::Invalid(where + ": expected a name");
  *out = node.Scalar();
  return Status::Ok();
}

// T_cn_cnm1: four rows of four numbers, the last [0, 0, 0, 1], a rotation in the upper left.
Status ReadTransform(const YAML::Node& node, const std::string& where, Eigen::Matrix3d* rotation,
                     Eigen::Vector3d* translation) {
  if (!node.IsDefined() || node.IsNull()) return Status::Invalid(where + ": missing");
  if (!node.IsSequence() || node.size() != 4) {
    return Status::Invalid(where + ": expected a 4x4 matrix (four rows of four numbers)");
  }
  Eigen::Matrix4d t;
  for (size_t r = 0; r < 4; ++r) {
    std::vector<double> row;
    TTV_RETURN_IF_ERROR(ReadNumbers(node[r], 4, StrCat(where, " row ", r), &row));
    for (size_t c = 0; c < 4; ++c) t(static_cast<Eigen::Index>(r), static_cast<Eigen::Index>(c)) = row[c];
  }
  if ((t.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).norm() > 1e-9) {
    return Status::Invalid(where + ": the last row must be [0, 0, 0, 1]");
  }
  *rotation = t.topLeftCorner<3, 3>();
  *translation = t.topRightCorner<3, 1>();
  const double orthogonality = (rotation->transpose() * *rotation - Eigen::Matrix3d::Identity()).norm();
  if (!(orthogonality < 1e-6) || !(rotation->determinant() > 0.0)) {
    return Status::Invalid(StrCat(where, ": the upper-left 3x3 is not a rotation (|R^T R - I| = ",
                                  orthogonality, ")"));
  }
  return Status::Ok();
}

Status ReadKalibrCamera(const YAML::Node& node, const std::string& where, CameraModel* model) {
  if (!node.IsMap()) return Status::Invalid(where + ": expected a map of the camera's keys");
  std::string camera_model, distortion_model = "none";
  TTV_RETURN_IF_ERROR(ReadString(node["camera_model"], where + ".camera_model", &camera_model));
  if (camera_model != "pinhole") {
    return Status::Invalid(StrCat(where, ".camera_model: \"", camera_model,
                                  "\" is not supported: ttvision's cameras are pinhole with "
                                  "radtan distortion (calibrate with --models pinhole-radtan)"));
  }
  if (node["distortion_model"].IsDefined()) {
    TTV_RETURN_IF_ERROR(ReadString(node["distortion_model"], where + ".distortion_model", &distortion_model));
  }
  std::vector<double> values;
  TTV_RETURN_IF_ERROR(ReadNumbers(node["intrinsics"], 4, where + ".intrinsics", &values));
  model->fx = values[0];
  model->fy = values[1];
  model->cx = values[2];
  model->cy = values[3];
  if (!(model->fx > 0.0) || !(model->fy > 0.0)) {
    return Status::Invalid(where + ".intrinsics: the focal lengths fu, fv must be positive");
  }
  model->distortion = {};
  if (distortion_model == "radtan") {
    TTV_RETURN_IF_ERROR(ReadNumbers(node["distortion_coeffs"], 4, where + ".distortion_coeffs", &values));
    model->distortion = {values[0], values[1], values[2], values[3], 0.0};
  } else if (distortion_model == "none") {
    const YAML::Node coeffs = node["distortion_coeffs"];
    if (coeffs.IsDefined() && !coeffs.IsNull() && (!coeffs.IsSequence() || coeffs.size() != 0)) {
      std::vector<double> any;
      if (coeffs.IsSequence()) TTV_RETURN_IF_ERROR(ReadNumbers(coeffs, coeffs.size(), where + ".distortion_coeffs", &any));
      for (double c : any) {
        if (c != 0.0) return Status::Invalid(where + ".distortion_coeffs: non-zero with distortion_model none");
      }
    }
  } else {
    return Status::Invalid(StrCat(where, ".distortion_model: \"", distortion_model,
                                  "\" is not supported (radtan or none; equidistant and fov are "
                                  "fisheye models ttvision's lens model cannot hold)"));
  }
  TTV_RETURN_IF_ERROR(ReadNumbers(node["resolution"], 2, where + ".resolution", &values));
  for (double v : values) {
    if (!(v >= 1.0 && v <= 65535.0) || v != std::floor(v)) {
      return Status::Invalid(where + ".resolution: expected [width, height] in whole pixels");
    }
  }
  model->image_width = static_cast<int>(values[0]);
  model->image_height = static_cast<int>(values[1]);
  return Status::Ok();
}

Result<Rig> ParseUnguarded(const std::string& yaml_text, const std::string& name,
                           const KalibrImportOptions& options) {
  TTV_RETURN_IF_ERROR(options.Check());
  YAML::Node root;
  try {
    root = YAML::Load(yaml_text);
  } catch (const YAML::Exception& e) {
    return Status::Invalid(StrCat(name, ": YAML parse error at line ", e.mark.line + 1, ": ", e.msg));
  }
  if (!root.IsMap()) return Status::Invalid(name + ": expected a map of cameras (cam0, cam1, ...)");
  size_t count = 0;
  while (root[CamKey(count)].IsDefined()) ++count;
  if (count == 0) return Status::Invalid(name + ": no cam0 (a Kalibr camchain names its cameras cam0, cam1, ...)");
  for (const auto& entry : root) {
    const std::string key = entry.first.IsScalar() ? entry.first.Scalar() : std::string();
    if (key.rfind("cam", 0) == 0 && key.size() > 3 && key.find_first_not_of("0123456789", 3) == std::string::npos &&
        std::stoul(key.substr(3, 9)) >= count) {
      return Status::Invalid(StrCat(name, ": ", key, " follows a gap: the cameras must be cam0 to cam", count - 1,
                                    " without a missing index"));
    }
  }
  if (!options.names.empty() && options.names.size() != count) {
    return Status::Invalid(StrCat(name, ": ", count, " cameras, but ", options.names.size(), " names were given"));
  }
  Rig rig;
  rig.frame_rate = options.frame_rate;
  rig.cameras.resize(count);
  for (size_t i = 0; i < count; ++i) {
    const std::string where = StrCat(name, ": ", CamKey(i));
    const YAML::Node node = root[CamKey(i)];
    CameraModel& model = rig.cameras[i].model;
    model.name = options.names.empty() ? CamKey(i) : options.names[i];
    TTV_RETURN_IF_ERROR(ReadKalibrCamera(node, where, &model));
    if (i == 0) {
      model.rotation_cam_from_table = options.rotation_cam0_from_table;
      model.translation_cam_from_table = options.translation_cam0_from_table;
      continue;
    }
    Eigen::Matrix3d r;
    Eigen::Vector3d t;
    TTV_RETURN_IF_ERROR(ReadTransform(node["T_cn_cnm1"], where + ".T_cn_cnm1", &r, &t));
    const CameraModel& previous = rig.cameras[i - 1].model;
    model.rotation_cam_from_table = r * previous.rotation_cam_from_table;
    model.translation_cam_from_table = r * previous.translation_cam_from_table + t;
  }
  const Status valid = rig.Check();
  if (!valid.ok()) return Status::Invalid(StrCat(name, ": ", valid.message()));
  return rig;
}

// The shortest text that reads back as `value` (Python's repr, which Kalibr's files use).
std::string Number(double value) {
  char buffer[64];
  const std::to_chars_result r = std::to_chars(buffer, buffer + sizeof buffer, value);
  std::string text(buffer, r.ptr);
  if (text.find_first_of(".en") == std::string::npos) text += ".0";
  return text;
}

std::string List(std::initializer_list<double> values) {
  std::string out = "[";
  for (double v : values) out += (out.size() > 1 ? ", " : "") + Number(v);
  return out + "]";
}

// A YAML scalar: plain when it is a plain topic name, double-quoted otherwise.
std::string Scalar(const std::string& text) {
  const bool plain = !text.empty() && text.find_first_not_of(
      "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789_/.-") == std::string::npos;
  if (plain) return text;
  std::string out = "\"";
  for (const char c : text) {
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (static_cast<unsigned char>(c) < 0x20) {
      char escape[8];
      std::snprintf(escape, sizeof escape, "\\x%02x", static_cast<unsigned char>(c));
      out += escape;
    } else {
      out += c;
    }
  }
  return out + "\"";
}

}  // namespace

Status KalibrImportOptions::Check() const {
  TTV_OPTION_GT(frame_rate, 0.0);
  for (const std::string& n : names) {
    if (n.empty()) return Status::BadField("names", "a camera name must not be empty");
  }
  const double orthogonality =
      (rotation_cam0_from_table.transpose() * rotation_cam0_from_table - Eigen::Matrix3d::Identity()).norm();
  if (!(orthogonality < 1e-6)) return Status::BadField("rotation_cam0_from_table", "not a rotation");
  return Status::Ok();
}

Status KalibrExportOptions::Check() const {
  TTV_OPTION_GE(max_refit_error_px, 0.0);
  return Status::Ok();
}

Result<Rig> ParseKalibrCamchain(const std::string& yaml_text, const std::string& name,
                                const KalibrImportOptions& options) {
  try {
    return ParseUnguarded(yaml_text, name, options);
  } catch (const std::exception& e) {
    return Status::Invalid(StrCat(name, ": malformed: ", e.what()));
  }
}

Result<Rig> ReadKalibrCamchain(const std::string& path, const KalibrImportOptions& options) {
  Result<std::string> text = ReadFileToString(path);
  if (!text.ok()) return text.status();
  return ParseKalibrCamchain(*text, path, options);
}

double RefitWithoutK3(const CameraModel& camera, std::array<double, 5>* refitted) {
  constexpr int kGrid = 24;
  std::vector<std::pair<Eigen::Vector2d, Eigen::Vector2d>> kept;  // (ideal, pixel)
  for (int u = 0; u <= kGrid; ++u) {
    for (int v = 0; v <= kGrid; ++v) {
      const Eigen::Vector2d pixel((camera.image_width - 1) * u / double(kGrid),
                                  (camera.image_height - 1) * v / double(kGrid));
      const std::optional<Eigen::Vector2d> ideal = camera.Undistort(pixel);
      if (!ideal || (camera.NormalizedToPixel(camera.Distort(*ideal)) - pixel).norm() > 1e-6) continue;
      kept.emplace_back(*ideal, pixel);
    }
  }
  if (kept.size() < size_t{(kGrid + 1) * (kGrid + 1)} * 95 / 100) return std::numeric_limits<double>::infinity();
  CameraModel fitted = camera;
  const double worst = FitDistortion(kept, 4, &fitted);
  *refitted = fitted.distortion;
  return worst;
}

Result<std::string> FormatKalibrCamchain(const Rig& rig, const KalibrExportOptions& options) {
  TTV_RETURN_IF_ERROR(options.Check());
  TTV_RETURN_IF_ERROR(rig.Check());
  std::string out;
  for (size_t i = 0; i < rig.cameras.size(); ++i) {
    const CameraModel& m = rig.cameras[i].model;
    std::array<double, 5> d = m.distortion;
    if (d[4] != 0.0) {
      const double error_px = RefitWithoutK3(m, &d);
      if (!(error_px <= options.max_refit_error_px)) {
        return Status::Invalid(StrCat(m.name, ": k3 = ", m.distortion[4], " cannot be dropped for Kalibr's radtan "
                                      "(k1 k2 p1 p2 refitted are off by up to ", error_px, " px, limit ",
                                      options.max_refit_error_px, " px)"));
      }
      TTV_LOG(INFO) << m.name << ": k3 dropped for radtan, k1 k2 p1 p2 refitted within " << error_px << " px";
    }
    for (double v : {m.fx, m.fy, m.cx, m.cy, d[0], d[1], d[2], d[3]}) {
      if (!std::isfinite(v)) return Status::Invalid(m.name + ": a non-finite intrinsic or distortion value");
    }
    out += CamKey(i) + ":\n";
    if (i > 0) {
      const CameraModel& p = rig.cameras[i - 1].model;
      const Eigen::Matrix3d r = m.rotation_cam_from_table * p.rotation_cam_from_table.transpose();
      const Eigen::Vector3d t = m.translation_cam_from_table - r * p.translation_cam_from_table;
      out += "  T_cn_cnm1:\n";
      for (int row = 0; row < 3; ++row) {
        out += "  - " + List({r(row, 0), r(row, 1), r(row, 2), t(row)}) + "\n";
      }
      out += "  - [0.0, 0.0, 0.0, 1.0]\n";
    }
    std::string overlaps;
    for (size_t j = 0; j < rig.cameras.size(); ++j) {
      if (j != i) overlaps += (overlaps.empty() ? "" : ", ") + std::to_string(j);
    }
    std::string topic = options.rostopic;
    for (size_t at = topic.find("%s"); at != std::string::npos; at = topic.find("%s", at + m.name.size())) {
      topic.replace(at, 2, m.name);
    }
    out += "  cam_overlaps: [" + overlaps + "]\n";
    out += "  camera_model: pinhole\n";
    out += "  distortion_coeffs: " + List({d[0], d[1], d[2], d[3]}) + "\n";
    out += "  distortion_model: radtan\n";
    out += "  intrinsics: " + List({m.fx, m.fy, m.cx, m.cy}) + "\n";
    out += StrCat("  resolution: [", m.image_width, ", ", m.image_height, "]\n");
    out += "  rostopic: " + Scalar(topic) + "\n";
  }
  return out;
}

Status WriteKalibrCamchain(const Rig& rig, const std::string& path, const KalibrExportOptions& options) {
  Result<std::string> text = FormatKalibrCamchain(rig, options);
  if (!text.ok()) return text.status();
  return WriteFileAtomically(path, *text);
}

}  // namespace ttv
