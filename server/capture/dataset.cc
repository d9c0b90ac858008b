#include "capture/dataset.h"

#include <charconv>
#include <cctype>
#include <filesystem>
#include <optional>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "core/file_util.h"
#include "core/time.h"

namespace ttv {
namespace {

template <typename T>
bool ParseInt(std::string_view text, T* value) {
  const auto [end, error] = std::from_chars(text.data(), text.data() + text.size(), *value);
  return error == std::errc() && end == text.data() + text.size();
}

// "cam0/%06d.png" with frame 12 -> "cam0/000012.png". A source comes from rig.yaml, outside
// input, so it is never a printf format: its one conversion may be %d with an optional zero
// flag and a width up to 20 (%d, %6d, %06d), and %% stands for a percent sign. nullopt for
// anything else (found by tests/fuzz: dataset; snprintf read past its buffer).
std::optional<std::string> FormatSource(const std::string& pattern, uint64_t frame) {
  std::string out;
  bool converted = false;
  for (size_t i = 0; i < pattern.size(); ++i) {
    if (pattern[i] != '%') {
      out += pattern[i];
      continue;
    }
    if (i + 1 < pattern.size() && pattern[i + 1] == '%') {
      out += '%';
      ++i;
      continue;
    }
    size_t j = i + 1;
    const bool zero = j < pattern.size() && pattern[j] == '0';
    if (zero) ++j;
    size_t width = 0;
    while (j < pattern.size() && std::isdigit(static_cast<unsigned char>(pattern[j])) && width <= 20) {
      width = width * 10 + static_cast<size_t>(pattern[j] - '0');
      ++j;
    }
    if (converted || width > 20 || j >= pattern.size() || pattern[j] != 'd') return std::nullopt;
    const std::string digits = std::to_string(frame);
    if (digits.size() < width) out.append(width - digits.size(), zero ? '0' : ' ');
    out += digits;
    converted = true;
    i = j;
  }
  return out;
}

bool IsVideo(const std::string& source) {
  const std::string ext = std::filesystem::path(source).extension().string();
  return ext == ".mkv" || ext == ".avi" || ext == ".mp4";
}

}  // namespace

struct Dataset::Videos {
  std::map<size_t, cv::VideoCapture> captures;  // per camera with a video source
  std::map<size_t, int64_t> next_frame;
};

Dataset::~Dataset() = default;
Dataset::Dataset(Dataset&&) noexcept = default;
Dataset& Dataset::operator=(Dataset&&) noexcept = default;

Result<Dataset> Dataset::Open(const std::string& dir, bool require_frames_csv) {
  if (!std::filesystem::is_directory(dir)) return Status::NotFound(StrCat(dir, ": not a dataset folder"));
  Result<Rig> rig = ReadRig((std::filesystem::path(dir) / "rig.yaml").string());
  if (!rig.ok()) return rig.status();
  return FromRig(dir, std::move(*rig), require_frames_csv);
}

Result<Dataset> Dataset::FromRig(const std::string& dir, Rig rig, bool require_frames_csv) {
  Dataset d;
  d.dir_ = dir;
  d.rig_ = std::move(rig);
  for (size_t i = 0; i < d.rig_.cameras.size(); ++i) {
    RigCamera& c = d.rig_.cameras[i];
    if (c.source.empty()) c.source = c.model.name + "/%06d.png";
    if (!IsVideo(c.source) && !FormatSource(c.source, 0)) {
      return Status::Invalid(StrCat(dir, "/rig.yaml: camera ", c.model.name, ": source \"", c.source,
                                    "\" is not an image pattern (one %d, %6d or %06d; %% for a percent sign)"));
    }
  }
  const std::string csv_path = (std::filesystem::path(dir) / "frames.csv").string();
  if (!require_frames_csv && !std::filesystem::exists(csv_path)) {
    int64_t count = -1;
    for (const RigCamera& c : d.rig_.cameras) {
      int64_t n = 0;
      if (IsVideo(c.source)) {
        cv::VideoCapture capture((std::filesystem::path(dir) / c.source).string());
        if (!capture.isOpened()) return Status::NotFound(StrCat(dir, "/", c.source, ": cannot open the video"));
        n = static_cast<int64_t>(capture.get(cv::CAP_PROP_FRAME_COUNT));
      } else {
        for (;;) {
          const std::optional<std::string> file = FormatSource(c.source, static_cast<uint64_t>(n));
          if (!file || !std::filesystem::exists(std::filesystem::path(dir) / *file)) break;
          ++n;
        }
      }
      if (n == 0) return Status::NotFound(StrCat(dir, ": camera ", c.model.name, " has no frames at ", c.source));
      count = count < 0 ? n : std::min(count, n);
    }
    const double fps = d.rig_.frame_rate > 0 ? d.rig_.frame_rate : 150.0;
    for (int64_t k = 0; k < count; ++k) {
      DatasetFrame f;
      f.frame = static_cast<uint64_t>(k);
      for (const RigCamera& c : d.rig_.cameras) {
        f.timestamps_ns.push_back(SecondsToNanos(static_cast<double>(k) / fps + c.exposure_s));
      }
      d.frames_.push_back(std::move(f));
    }
    d.videos_ = std::make_unique<Videos>();
    return d;
  }
  Result<std::string> csv = ReadFileToString(csv_path);
  if (!csv.ok()) return csv.status();
  std::vector<int> column_of_camera(d.rig_.cameras.size(), -1);
  bool header = true;
  size_t columns = 0;
  const Status parsed = ForEachLine(*csv, [&](int line_number, std::string_view line) -> Status {
    const std::vector<std::string> cells = SplitCsvLine(line);
    const std::string where = StrCat(csv_path, ":", line_number, ": ");
    if (header) {
      header = false;
      columns = cells.size();
      if (cells.empty() || cells[0] != "frame") return Status::Invalid(where + "the header must start with 'frame'");
      for (size_t k = 1; k < cells.size(); ++k) {
        std::string_view name = cells[k];
        if (name.size() < 4 || name.substr(name.size() - 3) != "_ns") {
          return Status::Invalid(StrCat(where, "column '", name, "' is not <camera>_ns"));
        }
        name.remove_suffix(3);
        bool known = false;
        for (size_t i = 0; i < d.rig_.cameras.size(); ++i) {
          if (d.rig_.cameras[i].model.name == name) {
            column_of_camera[i] = static_cast<int>(k);
            known = true;
          }
        }
        if (!known) return Status::Invalid(StrCat(where, "column '", cells[k], "' names no camera of rig.yaml"));
      }
      for (size_t i = 0; i < column_of_camera.size(); ++i) {
        if (column_of_camera[i] < 0) {
          return Status::Invalid(StrCat(where, "no column for camera ", d.rig_.cameras[i].model.name));
        }
      }
      return Status::Ok();
    }
    if (cells.size() != columns) {
      return Status::Invalid(StrCat(where, cells.size(), " cells, the header has ", columns));
    }
    DatasetFrame f;
    if (!ParseInt(cells[0], &f.frame)) return Status::Invalid(StrCat(where, "frame '", cells[0], "' is not a number"));
    if (!d.frames_.empty() && f.frame <= d.frames_.back().frame) {
      return Status::Invalid(StrCat(where, "frame ", f.frame, " does not follow frame ", d.frames_.back().frame));
    }
    for (size_t i = 0; i < column_of_camera.size(); ++i) {
      const std::string_view cell = cells[static_cast<size_t>(column_of_camera[i])];
      int64_t t = -1;
      if (!cell.empty() && (!ParseInt(cell, &t) || t < 0)) {
        return Status::Invalid(StrCat(where, "timestamp '", cell, "' of ", d.rig_.cameras[i].model.name,
                                      " is not a non-negative integer"));
      }
      f.timestamps_ns.push_back(t);
    }
    d.frames_.push_back(std::move(f));
    return Status::Ok();
  });
  if (!parsed.ok()) return parsed;
  if (header) return Status::Invalid(csv_path + ": empty");
  d.videos_ = std::make_unique<Videos>();
  return d;
}

Status Dataset::Load(size_t index, std::vector<cv::Mat>* images) {
  if (index >= frames_.size()) return Status::Invalid(StrCat("frame index ", index, " out of range"));
  const DatasetFrame& f = frames_[index];
  images->resize(rig_.cameras.size());
  for (size_t i = 0; i < rig_.cameras.size(); ++i) {
    const RigCamera& c = rig_.cameras[i];
    cv::Mat& image = (*images)[i];
    if (IsVideo(c.source)) {
      // Videos hold every frame of frames.csv in order (dropped frames included as any image).
      auto& capture = videos_->captures[i];
      if (!capture.isOpened()) {
        const std::string path = (std::filesystem::path(dir_) / c.source).string();
        if (!capture.open(path)) return Status::NotFound(StrCat(path, ": cannot open the video"));
        videos_->next_frame[i] = 0;
      }
      while (videos_->next_frame[i] <= static_cast<int64_t>(index)) {
        if (!capture.read(image)) {
          return Status::Invalid(StrCat(c.source, ": ends before frame ", f.frame));
        }
        ++videos_->next_frame[i];
      }
      if (c.pixel_format != PixelFormat::kBgr8 && image.channels() == 3) {
        cv::cvtColor(image, image, cv::COLOR_BGR2GRAY);
      }
    } else {
      if (f.timestamps_ns[i] < 0) {
        image = cv::Mat();
        continue;
      }
      const std::optional<std::string> file = FormatSource(c.source, f.frame);
      if (!file) return Status::Invalid(StrCat(c.source, ": not an image pattern (one %d, %6d or %06d; %% for a percent sign)"));
      const std::string path = (std::filesystem::path(dir_) / *file).string();
      image = cv::imread(path, c.pixel_format == PixelFormat::kBgr8 ? cv::IMREAD_COLOR : cv::IMREAD_GRAYSCALE);
      if (image.empty()) return Status::NotFound(StrCat(path, ": missing or not an image"));
    }
    if (f.timestamps_ns[i] < 0) {
      image = cv::Mat();
      continue;
    }
    if (image.cols != c.model.image_width || image.rows != c.model.image_height) {
      return Status::Invalid(StrCat(c.source, " frame ", f.frame, ": ", image.cols, "x", image.rows,
                                    ", rig.yaml says ", c.model.image_width, "x", c.model.image_height));
    }
  }
  return Status::Ok();
}

}  // namespace ttv
