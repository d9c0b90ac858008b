#include "core/rig.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <limits>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/core/eigen.hpp>
#include <set>
#include <yaml-cpp/yaml.h>

#include "core/enum_names.h"
#include "core/file_util.h"

namespace ttv {
namespace {

constexpr auto kCameraRoles = MakeEnumNames<CameraRole>(
    {{CameraRole::kBall, "ball"}, {CameraRole::kRacket, "racket"}, {CameraRole::kBoth, "both"}});
constexpr auto kPixelFormats = MakeEnumNames<PixelFormat>(
    {{PixelFormat::kBgr8, "bgr8"}, {PixelFormat::kMono8, "mono8"}, {PixelFormat::kBayerRg8, "bayer_rg8"}});

// A YAML node with the queries the reader needs, in the terms of OpenCV's FileStorage (rig.yaml
// and OpenCV's stereo_calib output are FileStorage YAML). yaml-cpp parses them: OpenCV 4.6's own
// parser loops forever on some malformed files, and throws or allocates without bound on others
// (tests/fuzz: rig_yaml, dataset, stereo_calib).
class Node {
 public:
  Node() = default;
  explicit Node(const YAML::Node& node) : node_(node), valid_(node.IsDefined()) {}

  bool empty() const { return !valid_; }
  bool isNone() const { return valid_ && node_.IsNull(); }
  bool isMap() const { return valid_ && node_.IsMap(); }
  bool isSeq() const { return valid_ && node_.IsSequence(); }
  bool isInt() const {
    long long value = 0;
    return Plain() && ParseInteger(node_.Scalar(), &value);
  }
  bool isReal() const {
    double value = 0.0;
    return Plain() && ParseReal(node_.Scalar(), &value);
  }
  bool isString() const { return valid_ && node_.IsScalar() && !isInt() && !isReal(); }
  size_t size() const { return isSeq() ? node_.size() : 0; }

  // The child `key` of a map, or an empty node.
  Node operator[](const char* key) const {
    if (!isMap()) return Node();
    const YAML::Node& map = node_;
    return Node(map[key]);
  }
  Node at(size_t i) const {
    if (!isSeq() || i >= node_.size()) return Node();
    const YAML::Node& seq = node_;
    return Node(seq[i]);
  }
  double real() const {
    double value = 0.0;
    return isScalar() && ParseReal(node_.Scalar(), &value) ? value : 0.0;
  }
  int integer() const {
    long long value = 0;
    if (!isScalar() || !ParseInteger(node_.Scalar(), &value)) return 0;
    return static_cast<int>(std::clamp<long long>(value, std::numeric_limits<int>::min(),
                                                  std::numeric_limits<int>::max()));
  }
  std::string string() const { return isScalar() ? node_.Scalar() : std::string(); }

 private:
  bool isScalar() const { return valid_ && node_.IsScalar(); }
  // A plain (unquoted) scalar: quoted ones are strings even when they look like numbers.
  bool Plain() const { return isScalar() && node_.Tag() != "!"; }
  static bool ParseInteger(const std::string& text, long long* value) {
    if (text.empty()) return false;
    errno = 0;
    char* end = nullptr;
    *value = std::strtoll(text.c_str(), &end, 10);
    return errno == 0 && end != text.c_str() && *end == '\0';
  }
  static bool ParseReal(const std::string& text, double* value) {
    std::string lower;
    for (char c : text) lower += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    if (lower == ".nan") return *value = std::numeric_limits<double>::quiet_NaN(), true;
    if (lower == ".inf" || lower == "+.inf") return *value = std::numeric_limits<double>::infinity(), true;
    if (lower == "-.inf") return *value = -std::numeric_limits<double>::infinity(), true;
    if (text.empty() || std::isspace(static_cast<unsigned char>(text[0]))) return false;
    char* end = nullptr;
    *value = std::strtod(text.c_str(), &end);
    return end != text.c_str() && *end == '\0';
  }

  YAML::Node node_;
  bool valid_ = false;
};

// The root of a FileStorage YAML text (its "%YAML:1.0" header line is not a YAML 1.2 directive).
Result<Node> ParseFileStorageYaml(const std::string& text, const std::string& name) {
  std::string body = text;
  if (body.rfind("%YAML:", 0) == 0) {
    const size_t eol = body.find('\n');
    body.erase(0, eol == std::string::npos ? body.size() : eol);
  }
  try {
    return Node(YAML::Load(body));
  } catch (const YAML::Exception& e) {
    return Status::Invalid(StrCat(name, ": YAML parse error at line ", e.mark.line + 1, ": ", e.msg));
  }
}

// Reads an !!opencv-matrix node ({rows, cols, dt, data}) into `mat` (CV_64F): at most
// `max_elements` elements, and data of exactly rows x cols numbers.
bool ReadMatNode(const Node& node, size_t max_elements, cv::Mat* mat) {
  if (!node.isMap()) return false;
  const Node rows = node["rows"], cols = node["cols"], data = node["data"];
  if (!rows.isInt() || !cols.isInt() || !data.isSeq()) return false;
  const int r = rows.integer(), c = cols.integer();
  if (r < 1 || c < 1 || static_cast<size_t>(r) * static_cast<size_t>(c) > max_elements) return false;
  if (data.size() != static_cast<size_t>(r) * static_cast<size_t>(c)) return false;
  cv::Mat out(r, c, CV_64F);
  for (size_t i = 0; i < data.size(); ++i) {
    const Node value = data.at(i);
    if (!value.isInt() && !value.isReal()) return false;
    out.at<double>(static_cast<int>(i) / c, static_cast<int>(i) % c) = value.real();
  }
  *mat = out;
  return true;
}

class Reader {
 public:
  explicit Reader(std::string context) : context_(std::move(context)) {}

  Status Error(std::string_view key, std::string_view reason) const {
    return Status::Invalid(StrCat(context_, ": ", key, ": ", reason));
  }

  Status Number(const Node& parent, const char* key, double* value,
                bool required = true) const {
    const Node node = parent[key];
    if (node.empty() || node.isNone()) {
      return required ? Error(key, "missing") : Status::Ok();
    }
    if (!node.isInt() && !node.isReal()) return Error(key, "expected a number");
    *value = node.real();
    if (!std::isfinite(*value)) return Error(key, "not a finite number");
    return Status::Ok();
  }

  Status Integer(const Node& parent, const char* key, int* value) const {
    const Node node = parent[key];
    if (node.empty() || node.isNone()) return Error(key, "missing");
    if (!node.isInt()) return Error(key, "expected an integer");
    *value = node.integer();
    return Status::Ok();
  }

  Status String(const Node& parent, const char* key, std::string* value,
                bool required = true) const {
    const Node node = parent[key];
    if (node.empty() || node.isNone()) {
      return required ? Error(key, "missing") : Status::Ok();
    }
    if (!node.isString()) return Error(key, "expected a string");
    *value = node.string();
    return Status::Ok();
  }

  // Reads an !!opencv-matrix with rows x cols elements (any of the layouts listed).
  Status Matrix(const Node& parent, const char* key, int rows, int cols, cv::Mat* out,
                bool allow_transposed = false) const {
    const Node node = parent[key];
    if (node.empty() || node.isNone()) return Error(key, "missing");
    cv::Mat mat;
    if (!ReadMatNode(node, 64, &mat)) {
      return Error(key, "expected an !!opencv-matrix (rows, cols and as many data values)");
    }
    const bool matches = (mat.rows == rows && mat.cols == cols) ||
                         (allow_transposed && mat.rows == cols && mat.cols == rows);
    if (!matches) {
      return Error(key, StrCat("expected a ", rows, "x", cols, " matrix, got ", mat.rows, "x",
                               mat.cols));
    }
    mat.convertTo(*out, CV_64F);
    if (!cv::checkRange(*out)) return Error(key, "contains a non-finite value");
    return Status::Ok();
  }

  const std::string& context() const { return context_; }

 private:
  std::string context_;
};

cv::Mat ToMat(const Eigen::MatrixXd& m) {
  cv::Mat mat;
  cv::eigen2cv(m, mat);
  return mat;
}

// Reads OpenCV distortion coefficients (4, 5, 8, 12 or 14 of them) into `all`.
Status ReadDistortionVector(const Reader& reader, const Node& parent, const char* key,
                            std::vector<double>* all) {
  const Node node = parent[key];
  if (node.empty() || node.isNone()) return reader.Error(key, "missing");
  cv::Mat mat;
  if (!ReadMatNode(node, 64, &mat)) {
    return reader.Error(key, "expected an !!opencv-matrix (rows, cols and as many data values)");
  }
  if (mat.rows != 1 && mat.cols != 1) {
    return reader.Error(key, "expected a 1xN matrix of distortion coefficients");
  }
  mat = mat.reshape(1, 1);
  mat.convertTo(mat, CV_64F);
  const int n = mat.cols;
  if (n != 4 && n != 5 && n != 8 && n != 12 && n != 14) {
    return reader.Error(key, StrCat("expected 4, 5, 8, 12 or 14 coefficients, got ", n));
  }
  all->assign(mat.begin<double>(), mat.end<double>());
  for (double c : *all) {
    if (!std::isfinite(c)) return reader.Error(key, "contains a non-finite value");
  }
  all->resize(std::max<size_t>(all->size(), 5), 0.0);
  return Status::Ok();
}

// Strict form for rig.yaml: coefficients past k3 must be zero.
Status ReadDistortion(const Reader& reader, const Node& parent, const char* key,
                      std::array<double, 5>* distortion) {
  std::vector<double> all;
  TTV_RETURN_IF_ERROR(ReadDistortionVector(reader, parent, key, &all));
  for (size_t i = 5; i < all.size(); ++i) {
    if (all[i] != 0.0) {
      return reader.Error(key, StrCat("coefficient ", i, " is ", all[i],
                                      ": only k1 k2 p1 p2 k3 are supported (no rational or "
                                      "thin-prism model)"));
    }
  }
  std::copy_n(all.begin(), 5, distortion->begin());
  return Status::Ok();
}

// Fits k1 k2 p1 p2 k3 to OpenCV's full distortion model `all` over a grid spanning the image
// (the model is linear in them for fixed ideal points) and returns the largest pixel error of the
// fit; `camera` must hold the intrinsics and image size and receives the five coefficients.
double RefitFiveCoefficients(const std::vector<double>& all, CameraModel* camera) {
  const cv::Mat k = ToMat(camera->CameraMatrix());
  const cv::Mat d = cv::Mat(all, true).reshape(1, 1);
  std::vector<cv::Point2d> pixels;
  constexpr int kGrid = 24;
  for (int u = 0; u <= kGrid; ++u) {
    for (int v = 0; v <= kGrid; ++v) {
      pixels.emplace_back((camera->image_width - 1) * u / double(kGrid),
                          (camera->image_height - 1) * v / double(kGrid));
    }
  }
  std::vector<cv::Point2d> ideal;
  cv::undistortPoints(pixels, ideal, k, d, cv::noArray(), cv::noArray(),
                      cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 200, 1e-14));
  // Keep the points whose inversion converged (the full model maps them back).
  std::vector<cv::Point3d> rays;
  for (const cv::Point2d& p : ideal) rays.emplace_back(p.x, p.y, 1.0);
  std::vector<cv::Point2d> reprojected;
  cv::projectPoints(rays, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), k, d, reprojected);
  std::vector<std::pair<Eigen::Vector2d, Eigen::Vector2d>> kept;  // (ideal, pixel)
  for (size_t i = 0; i < pixels.size(); ++i) {
    const double inversion_px =
        std::hypot(reprojected[i].x - pixels[i].x, reprojected[i].y - pixels[i].y);
    if (!(inversion_px <= 1e-6)) continue;  // also skips NaN
    kept.emplace_back(Eigen::Vector2d(ideal[i].x, ideal[i].y), Eigen::Vector2d(pixels[i].x, pixels[i].y));
  }
  // A model that cannot be inverted over most of the image is not a lens model to keep.
  if (kept.size() < pixels.size() * 95 / 100) return std::numeric_limits<double>::infinity();
  return FitDistortion(kept, 5, camera);
}

Status ReadIntrinsics(const Reader& reader, const cv::Mat& k, CameraModel* camera,
                      const char* key) {
  if (k.at<double>(0, 1) != 0.0 || k.at<double>(1, 0) != 0.0 || k.at<double>(2, 0) != 0.0 ||
      k.at<double>(2, 1) != 0.0 || k.at<double>(2, 2) != 1.0) {
    return reader.Error(key, "expected [fx 0 cx; 0 fy cy; 0 0 1] (no skew)");
  }
  camera->fx = k.at<double>(0, 0);
  camera->fy = k.at<double>(1, 1);
  camera->cx = k.at<double>(0, 2);
  camera->cy = k.at<double>(1, 2);
  if (!(camera->fx > 0.0) || !(camera->fy > 0.0)) {
    return reader.Error(key, "focal lengths must be positive");
  }
  return Status::Ok();
}

Status CheckRotation(const Eigen::Matrix3d& r, std::string_view what) {
  const double orthogonality = (r.transpose() * r - Eigen::Matrix3d::Identity()).norm();
  if (!(orthogonality < 1e-6) || !(r.determinant() > 0.0)) {
    return Status::Invalid(StrCat(what, ": not a rotation matrix (|R^T R - I| = ", orthogonality,
                                  ", det = ", r.determinant(), ")"));
  }
  return Status::Ok();
}

Status ReadCamera(const Reader& reader, const Node& node, RigCamera* camera) {
  CameraModel& model = camera->model;
  TTV_RETURN_IF_ERROR(reader.Integer(node, "image_width", &model.image_width));
  TTV_RETURN_IF_ERROR(reader.Integer(node, "image_height", &model.image_height));
  std::string text = "both";
  TTV_RETURN_IF_ERROR(reader.String(node, "role", &text, /*required=*/false));
  if (!ParseCameraRole(text, &camera->role)) {
    return reader.Error("role", StrCat("unknown role \"", text, "\" (", kCameraRoles.List(), ")"));
  }
  TTV_RETURN_IF_ERROR(reader.String(node, "source", &camera->source, /*required=*/false));
  TTV_RETURN_IF_ERROR(reader.Number(node, "exposure_s", &camera->exposure_s, false));
  text = "bgr8";
  TTV_RETURN_IF_ERROR(reader.String(node, "pixel_format", &text, /*required=*/false));
  if (!ParsePixelFormat(text, &camera->pixel_format)) {
    return reader.Error("pixel_format",
                        StrCat("unknown pixel format \"", text, "\" (", kPixelFormats.List(), ")"));
  }
  cv::Mat k, r, t;
  TTV_RETURN_IF_ERROR(reader.Matrix(node, "camera_matrix", 3, 3, &k));
  TTV_RETURN_IF_ERROR(ReadIntrinsics(reader, k, &model, "camera_matrix"));
  TTV_RETURN_IF_ERROR(ReadDistortion(reader, node, "distortion_coefficients", &model.distortion));
  TTV_RETURN_IF_ERROR(reader.Matrix(node, "rotation", 3, 3, &r));
  TTV_RETURN_IF_ERROR(reader.Matrix(node, "translation", 3, 1, &t, /*allow_transposed=*/true));
  cv::cv2eigen(r, model.rotation_cam_from_table);
  cv::cv2eigen(t.reshape(1, 3), model.translation_cam_from_table);
  return Status::Ok();
}

void WriteCamera(cv::FileStorage& fs, const RigCamera& camera) {
  const CameraModel& model = camera.model;
  fs << "{";
  fs << "name" << model.name;
  fs << "role" << std::string(CameraRoleName(camera.role));
  fs << "source" << camera.source;
  fs << "image_width" << model.image_width;
  fs << "image_height" << model.image_height;
  fs << "exposure_s" << camera.exposure_s;
  fs << "pixel_format" << std::string(PixelFormatName(camera.pixel_format));
  fs << "camera_matrix" << ToMat(model.CameraMatrix());
  cv::Mat distortion(1, 5, CV_64F);
  for (int i = 0; i < 5; ++i) distortion.at<double>(0, i) = model.distortion[static_cast<size_t>(i)];
  fs << "distortion_coefficients" << distortion;
  fs << "rotation" << ToMat(model.rotation_cam_from_table);
  fs << "translation" << ToMat(model.translation_cam_from_table);
  fs << "}";
}

}  // namespace

std::string_view CameraRoleName(CameraRole role) { return kCameraRoles.Name(role, "both"); }

std::string_view PixelFormatName(PixelFormat format) { return kPixelFormats.Name(format, "bgr8"); }

bool ParseCameraRole(std::string_view text, CameraRole* role) { return kCameraRoles.Parse(text, role); }

bool ParsePixelFormat(std::string_view text, PixelFormat* format) { return kPixelFormats.Parse(text, format); }

const RigCamera* Rig::Find(std::string_view name) const {
  for (const RigCamera& camera : cameras) {
    if (camera.model.name == name) return &camera;
  }
  return nullptr;
}

Status Rig::Check() const {
  if (!(frame_rate > 0.0)) return Status::BadField("frame_rate", "must be > 0");
  if (cameras.empty()) return Status::BadField("cameras", "the rig has no camera");
  std::set<std::string, std::less<>> names;
  for (size_t i = 0; i < cameras.size(); ++i) {
    const CameraModel& m = cameras[i].model;
    const std::string where = StrCat("cameras[", i, "]");
    if (m.name.empty()) return Status::BadField(where + ".name", "missing or empty");
    if (!names.insert(m.name).second) {
      return Status::BadField(where + ".name", StrCat("duplicate camera name \"", m.name, "\""));
    }
    if (m.image_width <= 0 || m.image_height <= 0) {
      return Status::BadField(where + ".image_width",
                              StrCat("image size must be positive, got ", m.image_width, "x",
                                     m.image_height));
    }
    if (!(cameras[i].exposure_s > 0.0) || !(cameras[i].exposure_s < 1.0)) {
      return Status::BadField(where + ".exposure_s",
                              StrCat("must be in (0, 1) s, got ", cameras[i].exposure_s));
    }
    if (!(m.fx > 0.0) || !(m.fy > 0.0)) {
      return Status::BadField(where + ".camera_matrix", "focal lengths must be positive");
    }
    if (!m.translation_cam_from_table.allFinite()) {
      return Status::BadField(where + ".translation", "not finite");
    }
    TTV_RETURN_IF_ERROR(CheckRotation(m.rotation_cam_from_table, where + ".rotation"));
  }
  return Status::Ok();
}

static Result<Rig> ParseRigUnguarded(const std::string& yaml_text, const std::string& name) {
  Result<Node> parsed = ParseFileStorageYaml(yaml_text, name);
  if (!parsed.ok()) return parsed.status();
  const Node& root = *parsed;
  if (!root.isMap()) return Status::Invalid(StrCat(name, ": expected a map at the top level"));
  Rig rig;
  const Reader top(name);
  TTV_RETURN_IF_ERROR(top.Number(root, "frame_rate", &rig.frame_rate));
  const Node cameras = root["cameras"];
  if (cameras.empty() || !cameras.isSeq()) {
    return top.Error("cameras", "missing or not a list");
  }
  for (int i = 0; i < static_cast<int>(cameras.size()); ++i) {
    const Node node = cameras.at(static_cast<size_t>(i));
    RigCamera camera;
    const Reader named(StrCat(name, ": cameras[", i, "]"));
    if (!node.isMap()) return named.Error("camera", "expected a map");
    TTV_RETURN_IF_ERROR(named.String(node, "name", &camera.model.name));
    const Reader reader(StrCat(name, ": cameras[", i, "] (", camera.model.name, ")"));
    TTV_RETURN_IF_ERROR(ReadCamera(reader, node, &camera));
    rig.cameras.push_back(std::move(camera));
  }
  const Status check = rig.Check();
  if (!check.ok()) return check.WithPrefix(name);
  return rig;
}

Result<Rig> ParseRig(const std::string& yaml_text, const std::string& name) {
  // A backstop: whatever the parser or a conversion throws is an error of the file.
  try {
    return ParseRigUnguarded(yaml_text, name);
  } catch (const std::exception& e) {
    return Status::Invalid(StrCat(name, ": malformed: ", e.what()));
  }
}

Result<Rig> ReadRig(const std::string& path) {
  Result<std::string> text = ReadFileToString(path);
  if (!text.ok()) return text.status();
  return ParseRig(*text, path);
}

std::string FormatRig(const Rig& rig) {
  cv::FileStorage fs(".yml", cv::FileStorage::WRITE | cv::FileStorage::MEMORY |
                                 cv::FileStorage::FORMAT_YAML);
  fs << "frame_rate" << rig.frame_rate;
  fs << "cameras" << "[";
  for (const RigCamera& camera : rig.cameras) WriteCamera(fs, camera);
  fs << "]";
  return fs.releaseAndGetString();
}

Status WriteRig(const Rig& rig, const std::string& path) {
  TTV_RETURN_IF_ERROR(rig.Check());
  return WriteFileAtomically(path, FormatRig(rig));
}

Status StereoCalibImportOptions::Check() const {
  TTV_OPTION_GT(image_width, 0);
  TTV_OPTION_GT(image_height, 0);
  TTV_OPTION_GT(metres_per_unit, 0.0);
  TTV_OPTION_GT(frame_rate, 0.0);
  TTV_OPTION_GE(max_refit_error_px, 0.0);
  if (name1.empty() || name2.empty() || name1 == name2) {
    return Status::BadField("name1", "camera names must be non-empty and different");
  }
  return CheckRotation(rotation_cam1_from_table, "rotation_cam1_from_table");
}

static Result<Rig> ImportStereoCalibUnguarded(const std::string& intrinsics_path,
                                              const std::string& extrinsics_path,
                                              const StereoCalibImportOptions& options);

Result<Rig> ImportStereoCalib(const std::string& intrinsics_path,
                              const std::string& extrinsics_path,
                              const StereoCalibImportOptions& options) {
  try {
    return ImportStereoCalibUnguarded(intrinsics_path, extrinsics_path, options);
  } catch (const std::exception& e) {
    return Status::Invalid(StrCat(intrinsics_path, ", ", extrinsics_path, ": malformed: ", e.what()));
  }
}

static Result<Rig> ImportStereoCalibUnguarded(const std::string& intrinsics_path,
                                              const std::string& extrinsics_path,
                                              const StereoCalibImportOptions& options) {
  TTV_RETURN_IF_ERROR(options.Check());
  auto open = [](const std::string& path) -> Result<Node> {
    Result<std::string> text = ReadFileToString(path);
    if (!text.ok()) return text.status();
    if (text->rfind("<?xml", 0) == 0) {
      return Status::Invalid(StrCat(path, ": an XML FileStorage file: save it as YAML (.yml)"));
    }
    Result<Node> root = ParseFileStorageYaml(*text, path);
    if (root.ok() && !root->isMap()) return Status::Invalid(StrCat(path, ": expected a map at the top level"));
    return root;
  };
  Result<Node> intrinsics = open(intrinsics_path);
  if (!intrinsics.ok()) return intrinsics.status();
  Result<Node> extrinsics = open(extrinsics_path);
  if (!extrinsics.ok()) return extrinsics.status();
  const Reader in(intrinsics_path);
  const Reader ex(extrinsics_path);

  Rig rig;
  rig.frame_rate = options.frame_rate;
  rig.cameras.resize(2);
  const char* k_keys[2] = {"M1", "M2"};
  const char* d_keys[2] = {"D1", "D2"};
  for (int i = 0; i < 2; ++i) {
    CameraModel& model = rig.cameras[static_cast<size_t>(i)].model;
    model.name = i == 0 ? options.name1 : options.name2;
    model.image_width = options.image_width;
    model.image_height = options.image_height;
    cv::Mat k;
    TTV_RETURN_IF_ERROR(in.Matrix(*intrinsics, k_keys[i], 3, 3, &k));
    TTV_RETURN_IF_ERROR(ReadIntrinsics(in, k, &model, k_keys[i]));
    std::vector<double> all;
    TTV_RETURN_IF_ERROR(ReadDistortionVector(in, *intrinsics, d_keys[i], &all));
    std::copy_n(all.begin(), 5, model.distortion.begin());
    // The sample calibrates with CALIB_RATIONAL_MODEL: approximate it by the five-coefficient
    // model over the image, and refuse when the approximation is not good enough.
    if (std::any_of(all.begin() + 5, all.end(), [](double c) { return c != 0.0; })) {
      const double refit_px = RefitFiveCoefficients(all, &model);
      if (!(refit_px <= options.max_refit_error_px)) {
        return in.Error(d_keys[i], StrCat("the rational/thin-prism distortion cannot be "
                                          "approximated by k1 k2 p1 p2 k3 (error up to ",
                                          refit_px, " px over the image, limit ",
                                          options.max_refit_error_px, " px)"));
      }
      TTV_LOG(INFO) << intrinsics_path << ": " << d_keys[i]
                    << ": rational model approximated by k1 k2 p1 p2 k3 within " << refit_px
                    << " px";
    }
  }
  cv::Mat r_mat, t_mat;
  TTV_RETURN_IF_ERROR(ex.Matrix(*extrinsics, "R", 3, 3, &r_mat));
  TTV_RETURN_IF_ERROR(ex.Matrix(*extrinsics, "T", 3, 1, &t_mat, /*allow_transposed=*/true));
  Eigen::Matrix3d cam2_from_cam1;
  Eigen::Vector3d t_cam2_from_cam1;
  cv::cv2eigen(r_mat, cam2_from_cam1);
  cv::cv2eigen(t_mat.reshape(1, 3), t_cam2_from_cam1);
  t_cam2_from_cam1 *= options.metres_per_unit;
  TTV_RETURN_IF_ERROR(CheckRotation(cam2_from_cam1, extrinsics_path + ": R"));

  CameraModel& cam1 = rig.cameras[0].model;
  CameraModel& cam2 = rig.cameras[1].model;
  cam1.rotation_cam_from_table = options.rotation_cam1_from_table;
  cam1.translation_cam_from_table = options.translation_cam1_from_table;
  cam2.rotation_cam_from_table = cam2_from_cam1 * cam1.rotation_cam_from_table;
  cam2.translation_cam_from_table =
      cam2_from_cam1 * cam1.translation_cam_from_table + t_cam2_from_cam1;
  TTV_RETURN_IF_ERROR(rig.Check());
  return rig;
}

double FitDistortion(const std::vector<std::pair<Eigen::Vector2d, Eigen::Vector2d>>& ideal_and_pixel,
                     int coefficients, CameraModel* camera) {
  Eigen::MatrixXd a(2 * static_cast<Eigen::Index>(ideal_and_pixel.size()), coefficients);
  Eigen::VectorXd b(a.rows());
  Eigen::Index rows = 0;
  for (const auto& [ideal, pixel] : ideal_and_pixel) {
    const double x = ideal.x(), y = ideal.y(), r2 = x * x + y * y;
    const double xd = (pixel.x() - camera->cx) / camera->fx;
    const double yd = (pixel.y() - camera->cy) / camera->fy;
    // xd - x = x (k1 r2 + k2 r4 + k3 r6) + 2 p1 x y + p2 (r2 + 2 x^2), and likewise for y.
    const double row_x[5] = {x * r2, x * r2 * r2, 2 * x * y, r2 + 2 * x * x, x * r2 * r2 * r2};
    const double row_y[5] = {y * r2, y * r2 * r2, r2 + 2 * y * y, 2 * x * y, y * r2 * r2 * r2};
    for (int c = 0; c < coefficients; ++c) {
      a(rows, c) = row_x[c];
      a(rows + 1, c) = row_y[c];
    }
    b(rows++) = xd - x;
    b(rows++) = yd - y;
  }
  // Scale columns for conditioning, solve, unscale.
  const Eigen::VectorXd scale = a.colwise().norm().cwiseMax(1e-300).cwiseInverse().transpose();
  const Eigen::VectorXd solution = scale.asDiagonal() * (a * scale.asDiagonal()).colPivHouseholderQr().solve(b);
  camera->distortion = {};
  for (int c = 0; c < coefficients; ++c) camera->distortion[static_cast<size_t>(c)] = solution(c);
  double worst = 0.0;
  for (const auto& [ideal, pixel] : ideal_and_pixel) {
    const double error = (camera->NormalizedToPixel(camera->Distort(ideal)) - pixel).norm();
    if (!(error <= worst)) worst = error;  // NaN propagates
  }
  return worst;
}

std::string FormatRosCameraInfo(const CameraModel& camera) {
  auto list = [](std::initializer_list<double> values) {
    std::string out = "[";
    bool first = true;
    for (double v : values) {
      char buffer[32];
      std::snprintf(buffer, sizeof(buffer), "%.17g", v);
      out += (first ? "" : ", ") + std::string(buffer);
      first = false;
    }
    return out + "]";
  };
  const double fx = camera.fx, fy = camera.fy, cx = camera.cx, cy = camera.cy;
  const auto& d = camera.distortion;
  // P keeps the camera's own intrinsics for the rectified (undistorted) image.
  return StrCat("image_width: ", camera.image_width, "\n",                                //
                "image_height: ", camera.image_height, "\n",                              //
                "camera_name: ", camera.name, "\n",                                       //
                "camera_matrix:\n  rows: 3\n  cols: 3\n  data: ",                          //
                list({fx, 0, cx, 0, fy, cy, 0, 0, 1}), "\n",                              //
                "distortion_model: plumb_bob\n",                                          //
                "distortion_coefficients:\n  rows: 1\n  cols: 5\n  data: ",               //
                list({d[0], d[1], d[2], d[3], d[4]}), "\n",                               //
                "rectification_matrix:\n  rows: 3\n  cols: 3\n  data: ",                  //
                list({1, 0, 0, 0, 1, 0, 0, 0, 1}), "\n",                                  //
                "projection_matrix:\n  rows: 3\n  cols: 4\n  data: ",                     //
                list({fx, 0, cx, 0, 0, fy, cy, 0, 0, 0, 1, 0}), "\n");
}

}  // namespace ttv
