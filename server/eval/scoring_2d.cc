#include "eval/scoring_2d.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <sstream>

#include "core/file_util.h"
#include "eval/scoring.h"
#include "msg/json.h"
#include "ttvision/v1/envelope.pb.h"

namespace ttv {
namespace {

namespace fs = std::filesystem;

using Json = nlohmann::ordered_json;

// score_2d.py's fields and rounding.
Json ToJson(const Score2d& s) {
  auto ratio = [](int a, int b) -> Json {
    return b == 0 ? Json(nullptr) : Json(std::round(1e4 * a / b) / 1e4);
  };
  std::vector<double> sorted = s.errors_px;
  std::sort(sorted.begin(), sorted.end());
  auto quantile = [&](double q) { return sorted.empty() ? Json(nullptr) : Json(Quantile(sorted, q)); };
  Json j;
  j["scored_frames"] = s.scored_frames;
  j["visible_frames"] = s.visible_frames;
  j["absent_frames"] = s.absent_frames;
  j["recall_3px"] = ratio(s.hit3, s.visible_frames);
  j["recall_6px"] = ratio(s.hit6, s.visible_frames);
  j["matched"] = s.errors_px.size();
  j["median_err_px"] = quantile(0.5);
  j["p90_err_px"] = quantile(0.9);
  j["false_positives"] = s.false_positives;
  j["fp_per_frame"] = ratio(s.false_positives, s.scored_frames);
  return j;
}

}  // namespace

Result<std::vector<Label2d>> ReadLabels2d(const std::string& labels_path, const std::string& scored_dir) {
  Result<std::string> text = ReadFileToString(labels_path);
  if (!text.ok()) return text.status();
  const fs::path base = fs::absolute(labels_path).parent_path();
  std::error_code error;
  const fs::path scored = fs::weakly_canonical(fs::absolute(scored_dir), error);
  std::vector<Label2d> labels;
  std::vector<std::string> header;
  const Status status = ForEachLine(*text, [&](int line, std::string_view content) -> Status {
    const std::vector<std::string> cells = SplitCsvLine(content);
    const std::string where = StrCat(labels_path, ":", line, ": ");
    if (header.empty()) {
      header = cells;
      const std::vector<std::string> want = {"clip", "frame_file", "visible", "u", "v"};
      for (size_t k = 0; k < want.size(); ++k) {
        if (k >= header.size() || header[k] != want[k]) {
          return Status::Invalid(where + "the header must begin clip,frame_file,visible,u,v");
        }
      }
      return Status::Ok();
    }
    if (cells.size() < 5) return Status::Invalid(StrCat(where, cells.size(), " cells, expected at least 5"));
    Label2d l;
    l.clip = cells[0];
    l.frame_file = cells[1];
    if (cells[2] != "1" && cells[2] != "0" && cells[2] != "-1") {
      return Status::Invalid(StrCat(where, "visible must be 1, 0 or -1, got '", cells[2], "'"));
    }
    l.visible = std::atoi(cells[2].c_str());
    if (l.visible == 1 && (!ParseDouble(cells[3], &l.u) || !ParseDouble(cells[4], &l.v))) {
      return Status::Invalid(where + "a visible ball needs numbers u and v");
    }
    const fs::path image = fs::weakly_canonical(base / l.frame_file, error);
    l.image = image.string();
    l.camera = image.parent_path() == scored ? "cam0" : image.parent_path().filename().string();
    const std::string stem = image.stem().string();
    size_t digits = stem.size();
    while (digits > 0 && std::isdigit(static_cast<unsigned char>(stem[digits - 1]))) --digits;
    if (digits == stem.size()) {
      return Status::Invalid(StrCat(where, "frame_file '", l.frame_file, "' does not end with a frame number"));
    }
    l.frame = std::strtoull(stem.c_str() + digits, nullptr, 10);
    labels.push_back(std::move(l));
    return Status::Ok();
  });
  if (!status.ok()) return status;
  if (header.empty()) return Status::Invalid(labels_path + ": empty");
  return labels;
}

Result<std::map<std::string, std::map<uint64_t, Mark2d>>> ReadMarks2d(const std::string& results_path,
                                                                      bool causal) {
  Result<std::string> text = ReadFileToString(results_path);
  if (!text.ok()) return text.status();
  std::map<std::string, std::map<uint64_t, Mark2d>> marks;
  const Status status = ForEachLine(*text, [&](int line, std::string_view content) -> Status {
    ttvision::v1::Envelope envelope;
    const Status parsed = EnvelopeFromJson(content, &envelope);
    if (!parsed.ok()) return Status::Invalid(StrCat(results_path, ":", line, ": ", parsed.message()));
    if (!envelope.has_observations()) return Status::Ok();
    const auto& o = envelope.observations();
    std::map<uint64_t, Mark2d>& camera = marks[o.camera()];
    for (const auto& b : o.balls()) {
      if (b.is_ball()) camera[o.frame()] = {b.center().u(), b.center().v(), b.score()};
    }
    if (causal) return Status::Ok();
    for (const auto& r : o.revisions()) {
      camera[r.frame()] = {r.ball().center().u(), r.ball().center().v(), r.ball().score()};
    }
    return Status::Ok();
  });
  if (!status.ok()) return status;
  return marks;
}

Report2d Score2dMarks(const std::vector<Label2d>& labels,
                      const std::map<std::string, std::map<uint64_t, Mark2d>>& marks, double fp_gate_px,
                      bool causal) {
  Report2d report;
  report.fp_gate_px = fp_gate_px;
  report.causal = causal;
  for (const Label2d& l : labels) {
    if (l.visible < 0) continue;
    std::optional<Mark2d> mark;
    if (auto c = marks.find(l.camera); c != marks.end()) {
      if (auto m = c->second.find(l.frame); m != c->second.end()) mark = m->second;
    }
    for (Score2d* s : {&report.clips[l.clip], &report.cameras[l.camera], &report.overall}) {
      ++s->scored_frames;
      if (l.visible == 0) {
        ++s->absent_frames;
        if (mark) ++s->false_positives;
        continue;
      }
      ++s->visible_frames;
      if (!mark) continue;
      const double error = std::hypot(mark->u - l.u, mark->v - l.v);
      if (error <= 3.0) ++s->hit3;
      if (error <= 6.0) ++s->hit6;
      if (error <= fp_gate_px) {
        s->errors_px.push_back(error);
      } else {
        ++s->false_positives;
      }
    }
  }
  return report;
}

std::string FormatReport2dJson(const Report2d& report) {
  Json json;
  json["overall"] = ToJson(report.overall);
  for (const auto& [group, scores] : {std::pair{"clips", &report.clips}, std::pair{"cameras", &report.cameras}}) {
    Json& out = json[group] = Json::object();
    for (const auto& [name, s] : *scores) out[name] = ToJson(s);
  }
  json["settings"] = {{"fp_gate_px", report.fp_gate_px}, {"marks", report.causal ? "causal" : "revised"}};
  return json.dump(2) + "\n";
}

std::string FormatDetectionsCsv(const std::vector<Label2d>& labels,
                                const std::map<std::string, std::map<uint64_t, Mark2d>>& marks) {
  std::ostringstream out;
  out << "clip,frame_file,u,v,score\n";
  out.precision(7);
  for (const Label2d& l : labels) {
    auto c = marks.find(l.camera);
    if (c == marks.end()) continue;
    auto m = c->second.find(l.frame);
    if (m == c->second.end()) continue;
    out << l.clip << "," << l.frame_file << "," << m->second.u << "," << m->second.v << ","
        << m->second.score << "\n";
  }
  return out.str();
}

}  // namespace ttv
