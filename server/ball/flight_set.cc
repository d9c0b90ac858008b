#include "ball/flight_set.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>

#include <nlohmann/json.hpp>

#include "core/file_util.h"

namespace ttv::ball {

Result<RecordedFlight> ReadFlightCsv(const std::string& path) {
  const Result<std::string> text = ReadFileToString(path);
  if (!text.ok()) return text.status();
  RecordedFlight flight;
  flight.name = std::filesystem::path(path).stem().string();
  bool header = false;
  const Status status = ForEachLine(*text, [&](int line, std::string_view content) -> Status {
    const std::string where = StrCat(path, ":", line, ": ");
    const std::vector<std::string> cells = SplitCsvLine(content);
    if (!header) {
      if (cells != std::vector<std::string>{"t", "x", "y", "z"}) {
        return Status::Invalid(
            StrCat(where, "expected the header t,x,y,z, got \"", TrimSpace(content), "\""));
      }
      header = true;
      return Status::Ok();
    }
    if (cells.size() != 4) {
      return Status::Invalid(StrCat(where, "expected 4 values (t,x,y,z), got ", cells.size()));
    }
    double v[4];
    for (size_t i = 0; i < 4; ++i) {
      char* end = nullptr;
      v[i] = std::strtod(cells[i].c_str(), &end);
      if (cells[i].empty() || *end != '\0' || !std::isfinite(v[i])) {
        return Status::Invalid(StrCat(where, "not a finite number: \"", cells[i], "\""));
      }
    }
    if (!flight.t.empty() && v[0] < flight.t.back()) {
      return Status::Invalid(StrCat(where, "t = ", v[0], " s is before the previous row's"));
    }
    flight.t.push_back(v[0]);
    flight.position.emplace_back(v[1], v[2], v[3]);
    return Status::Ok();
  });
  if (!status.ok()) return status;
  if (!header) return Status::Invalid(StrCat(path, ": empty: expected the header t,x,y,z"));
  return flight;
}

Result<std::vector<RecordedFlight>> ReadFlightSet(const std::string& dir) {
  const std::string index_path = (std::filesystem::path(dir) / "index.json").string();
  const Result<std::string> text = ReadFileToString(index_path);
  if (!text.ok()) return text.status();
  // Other labs' indexes carry other informative keys: only these are read.
  const nlohmann::json index = nlohmann::json::parse(*text, nullptr, /*allow_exceptions=*/false);
  if (index.is_discarded()) return Status::Invalid(StrCat(index_path, ": not valid JSON"));
  if (!index.is_object() || !index.contains("trajectories") || !index["trajectories"].is_array()) {
    return Status::Invalid(StrCat(index_path, ": trajectories: missing (the list of flights)"));
  }
  const auto vector3 = [](const nlohmann::json& value, Eigen::Vector3d* out) {
    if (!value.is_array() || value.size() != 3) return false;
    for (size_t i = 0; i < 3; ++i) {
      if (!value[i].is_number()) return false;
      (*out)[static_cast<Eigen::Index>(i)] = value[i].get<double>();
    }
    return out->allFinite();
  };
  std::vector<RecordedFlight> flights;
  const nlohmann::json& list = index["trajectories"];
  for (size_t i = 0; i < list.size(); ++i) {
    const nlohmann::json& item = list[i];
    const std::string where = StrCat(index_path, ": trajectories[", i, "]");
    if (!item.is_object() || !item.contains("name") || !item["name"].is_string()) {
      return Status::Invalid(StrCat(where, ".name: missing or not a string"));
    }
    const std::string name = item["name"].get<std::string>();
    if (name.empty() || name.find('/') != std::string::npos || name.find("..") != std::string::npos) {
      return Status::Invalid(StrCat(where, ".name: not a file name: \"", name, "\""));
    }
    Result<RecordedFlight> flight =
        ReadFlightCsv((std::filesystem::path(dir) / (name + ".csv")).string());
    if (!flight.ok()) return flight.status();
    flight->name = name;
    if (item.contains("spin") && !item["spin"].is_null()) {
      Eigen::Vector3d spin;
      if (!vector3(item["spin"], &spin)) {
        return Status::Invalid(StrCat(where, ".spin: expected [wx, wy, wz] in rad/s"));
      }
      flight->spin = spin;
    }
    if (item.contains("bounces")) {
      const nlohmann::json& bounces = item["bounces"];
      if (!bounces.is_array()) return Status::Invalid(StrCat(where, ".bounces: not a list"));
      for (size_t k = 0; k < bounces.size(); ++k) {
        const nlohmann::json& b = bounces[k];
        RecordedBounce bounce;
        if (!b.is_object() || !b.contains("t") || !b["t"].is_number() ||
            !std::isfinite(b["t"].get<double>())) {
          return Status::Invalid(StrCat(where, ".bounces[", k, "].t: missing or not a number"));
        }
        bounce.t = b["t"].get<double>();
        if (!b.contains("position") || !vector3(b["position"], &bounce.position)) {
          return Status::Invalid(StrCat(where, ".bounces[", k, "].position: expected [x, y, z]"));
        }
        flight->bounces.push_back(bounce);
      }
      std::sort(flight->bounces.begin(), flight->bounces.end(),
                [](const RecordedBounce& a, const RecordedBounce& b) { return a.t < b.t; });
    }
    flights.push_back(std::move(*flight));
  }
  return flights;
}

}  // namespace ttv::ball
