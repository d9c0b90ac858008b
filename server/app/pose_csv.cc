#include "app/pose_csv.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "core/file_util.h"

namespace ttv {
namespace {

constexpr const char* kColumns[] = {"t", "x", "y", "z", "nx", "ny", "nz"};
constexpr size_t kNumColumns = 7;

// Seconds to nanoseconds without losing the digits of epoch times: the integer and fractional
// parts separately.
bool ParseSeconds(const std::string& text, int64_t* ns) {
  if (text.find_first_not_of("0123456789.eE+-") != std::string::npos) return false;  // no hex, inf, nan
  char* end = nullptr;
  const double value = std::strtod(text.c_str(), &end);
  if (text.empty() || *end != '\0' || !std::isfinite(value) || value < 0.0 || value > 9.2e9) return false;
  if (text[0] == '-') {
    *ns = 0;  // "-0"
    return true;
  }
  const size_t dot = text.find('.');
  if (dot == std::string::npos || text.find_first_of("eE") != std::string::npos) {
    *ns = std::llround(value * 1e9);
    return true;
  }
  const long long whole = std::strtoll(text.substr(0, dot).c_str(), nullptr, 10);
  std::string fraction = text.substr(dot + 1, 9);
  fraction.resize(9, '0');
  *ns = whole * 1000000000LL + std::strtoll(fraction.c_str(), nullptr, 10);
  return true;
}

}  // namespace

Result<std::vector<stroke::PoseSample>> ParsePoseCsv(std::string_view text, const std::string& name) {
  std::vector<stroke::PoseSample> poses;
  bool header = false;
  const Status status = ForEachLine(text, [&](int line, std::string_view content) -> Status {
    const std::string where = StrCat(name, ":", line, ": ");
    const std::vector<std::string> cells = SplitCsvLine(content);
    if (!header) {
      if (cells != std::vector<std::string>(kColumns, kColumns + kNumColumns)) {
        return Status::Invalid(StrCat(where, "expected the header t,x,y,z,nx,ny,nz, got \"", TrimSpace(content), "\""));
      }
      header = true;
      return Status::Ok();
    }
    if (cells.size() != kNumColumns) {
      return Status::Invalid(StrCat(where, "expected 7 values (t,x,y,z,nx,ny,nz), got ", cells.size()));
    }
    stroke::PoseSample pose;
    if (!ParseSeconds(cells[0], &pose.timestamp_ns)) {
      char* end = nullptr;
      const double value = std::strtod(cells[0].c_str(), &end);
      if (!cells[0].empty() && *end == '\0' && value > 9.2e9) {
        return Status::Invalid(StrCat(where, "t: ", cells[0], " is too large (t is in seconds)"));
      }
      return Status::Invalid(StrCat(where, "t: not a time in seconds >= 0: \"", cells[0], "\""));
    }
    double v[6];
    for (size_t i = 1; i < kNumColumns; ++i) {
      char* end = nullptr;
      v[i - 1] = std::strtod(cells[i].c_str(), &end);
      if (cells[i].empty()) return Status::Invalid(StrCat(where, kColumns[i], ": missing value"));
      if (*end != '\0' || !std::isfinite(v[i - 1])) {
        return Status::Invalid(StrCat(where, kColumns[i], ": not a number: \"", cells[i], "\""));
      }
    }
    pose.position = Eigen::Vector3d(v[0], v[1], v[2]);
    const Eigen::Vector3d normal(v[3], v[4], v[5]);
    if (normal.norm() < 0.5 || normal.norm() > 1.5) {
      return Status::Invalid(StrCat(where, "the normal (nx,ny,nz) has length ", normal.norm(), ", expected a unit vector"));
    }
    pose.normal = normal.normalized();
    if (!poses.empty() && pose.timestamp_ns <= poses.back().timestamp_ns) {
      return Status::Invalid(StrCat(where, "t = ", cells[0], " is not after the previous row's"));
    }
    poses.push_back(pose);
    return Status::Ok();
  });
  if (!status.ok()) return status;
  if (!header) return Status::Invalid(StrCat(name, ": empty: expected the header t,x,y,z,nx,ny,nz"));
  return poses;
}

Result<std::vector<stroke::PoseSample>> ReadPoseCsv(const std::string& path) {
  Result<std::string> text = ReadFileToString(path);
  if (!text.ok()) return text.status();
  return ParsePoseCsv(*text, path);
}

std::string FormatPoseCsv(const std::vector<stroke::PoseSample>& poses) {
  std::string csv = "t,x,y,z,nx,ny,nz\n";
  char row[192];
  for (const stroke::PoseSample& p : poses) {
    std::snprintf(row, sizeof(row), "%lld.%09lld,%.6f,%.6f,%.6f,%.6f,%.6f,%.6f\n",
                  static_cast<long long>(p.timestamp_ns / 1000000000), static_cast<long long>(p.timestamp_ns % 1000000000),
                  p.position.x(), p.position.y(), p.position.z(), p.normal.x(), p.normal.y(), p.normal.z());
    csv += row;
  }
  return csv;
}

}  // namespace ttv
