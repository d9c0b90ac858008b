#include "eval/plots.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "core/file_util.h"

namespace ttv {
namespace {

const cv::Scalar kBlack(0, 0, 0);
const cv::Scalar kWhite(255, 255, 255);
const cv::Scalar kGrey(160, 160, 160);
const cv::Scalar kBar(180, 110, 40);
constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;

std::string Format(const char* format, double value) {
  char text[64];
  std::snprintf(text, sizeof(text), format, value);
  return text;
}

// Draws `text` with its anchor at `x`: align -1 left, 0 centre, 1 right; `y` is the baseline.
void Text(cv::Mat* image,
          const std::string& text,
          int x,
          int y,
          int align,
          double scale,
          const cv::Scalar& color = kBlack) {
  int baseline = 0;
  const cv::Size size = cv::getTextSize(text, kFont, scale, 1, &baseline);
  const int left = align < 0 ? x : align == 0 ? x - size.width / 2 : x - size.width;
  cv::putText(*image, text, {left, y}, kFont, scale, color, 1, cv::LINE_AA);
}

Status WritePng(const cv::Mat& image, const std::string& path) {
  std::vector<uchar> png;
  if (!cv::imencode(".png", image, png))
    return Status::Internal(StrCat(path, ": PNG encoding failed"));
  return WriteFileAtomically(path, std::string(png.begin(), png.end()));
}

cv::Mat ConfusionImage(const StrokeScore& strokes) {
  static const char* const kNames[StrokeScore::kTypes] = {"counter hit", "left spin", "right spin",
                                                          "top spin", "back spin"};
  constexpr int kLeft = 130;
  constexpr int kTop = 110;
  constexpr int kCell = 90;
  constexpr int kSize = StrokeScore::kTypes * kCell;
  cv::Mat image(kTop + kSize + 20, kLeft + kSize + 30, CV_8UC3, kWhite);
  Text(&image, "strokes: rows truth, columns detected", 10, 28, -1, 0.6);
  std::string summary =
      StrCat("truth ", strokes.truth, ", detected ", strokes.detected, ", matched ",
             strokes.matched, ", missed ", strokes.missed, ", extra ", strokes.extra);
  if (strokes.accuracy) summary += ", accuracy " + Format("%.1f%%", 100.0 * *strokes.accuracy);
  Text(&image, summary, 10, 54, -1, 0.45);
  Text(&image, "detected", kLeft + kSize / 2, kTop - 32, 0, 0.5, kGrey);
  Text(&image, "truth", kLeft - 8, kTop - 32, 1, 0.5, kGrey);
  for (int col = 0; col < StrokeScore::kTypes; ++col) {
    Text(&image, kNames[col], kLeft + col * kCell + kCell / 2, kTop - 10, 0, 0.42);
  }
  for (int row = 0; row < StrokeScore::kTypes; ++row) {
    const auto& counts = strokes.confusion[static_cast<size_t>(row)];
    size_t total = 0;
    for (size_t count : counts) total += count;
    const int y = kTop + row * kCell;
    Text(&image, kNames[row], kLeft - 8, y + kCell / 2 + 5, 1, 0.42);
    for (int col = 0; col < StrokeScore::kTypes; ++col) {
      const size_t count = counts[static_cast<size_t>(col)];
      const double fraction =
          total == 0 ? 0.0 : static_cast<double>(count) / static_cast<double>(total);
      const cv::Scalar fill = kWhite * (1.0 - fraction) + kBar * fraction;
      const cv::Rect cell(kLeft + col * kCell, y, kCell, kCell);
      cv::rectangle(image, cell, fill, cv::FILLED);
      cv::rectangle(image, cell, kGrey, 1);
      Text(&image, std::to_string(count), cell.x + kCell / 2, y + kCell / 2 + 8, 0, 0.7,
           fraction > 0.5 ? kWhite : kBlack);
    }
  }
  return image;
}

// 1, 2, 2.5 or 5 times a power of ten, at least `value`.
double NiceCeil(double value) {
  if (!(value > 0.0)) return 1.0;
  const double magnitude = std::pow(10.0, std::floor(std::log10(value)));
  for (double m : {1.0, 2.0, 2.5, 5.0, 10.0}) {
    if (m * magnitude >= value * (1.0 - 1e-12)) return m * magnitude;
  }
  return 10.0 * magnitude;
}

// `samples` are shown multiplied by `scale` (e.g. metres as millimetres).
cv::Mat HistogramImage(const std::vector<double>& samples,
                       const ErrorStats& stats,
                       double scale,
                       const std::string& title,
                       const std::string& unit) {
  constexpr int kWidth = 720;
  constexpr int kHeight = 420;
  constexpr int kLeft = 60;
  constexpr int kRight = 20;
  constexpr int kTop = 60;
  constexpr int kBottom = 50;
  constexpr int kBins = 20;
  cv::Mat image(kHeight, kWidth, CV_8UC3, kWhite);
  // The range covers the 99th percentile; rarer outliers go into the last bin.
  std::vector<double> sorted = samples;
  std::sort(sorted.begin(), sorted.end());
  const double p99 = sorted.empty() ? 0.0 : sorted[std::min(sorted.size() - 1, static_cast<size_t>(0.99 * sorted.size()))];
  const double range = NiceCeil(1.2 * p99 * scale);
  std::vector<int> bins(kBins, 0);
  for (double sample : samples) {
    const int bin = static_cast<int>(std::floor(sample * scale / range * kBins));
    ++bins[static_cast<size_t>(std::clamp(bin, 0, kBins - 1))];
  }
  const int highest = std::max(1, *std::max_element(bins.begin(), bins.end()));
  const int plot_width = kWidth - kLeft - kRight;
  const int plot_height = kHeight - kTop - kBottom;
  const int base = kTop + plot_height;
  for (int b = 0; b < kBins; ++b) {
    const int x0 = kLeft + b * plot_width / kBins;
    const int x1 = kLeft + (b + 1) * plot_width / kBins;
    const int h = bins[static_cast<size_t>(b)] * plot_height / highest;
    if (h > 0) cv::rectangle(image, cv::Rect(x0 + 1, base - h, x1 - x0 - 2, h), kBar, cv::FILLED);
  }
  cv::line(image, {kLeft, base}, {kLeft + plot_width, base}, kBlack);
  cv::line(image, {kLeft, kTop}, {kLeft, base}, kBlack);
  for (int tick = 0; tick <= 5; ++tick) {
    const int x = kLeft + tick * plot_width / 5;
    cv::line(image, {x, base}, {x, base + 5}, kBlack);
    Text(&image, Format("%g", range * tick / 5.0), x, base + 20, 0, 0.42);
  }
  Text(&image, std::to_string(highest), kLeft - 6, kTop + 5, 1, 0.42);
  Text(&image, "0", kLeft - 6, base, 1, 0.42);
  Text(&image, unit, kLeft + plot_width / 2, kHeight - 8, 0, 0.45);
  Text(&image, title, 10, 24, -1, 0.6);
  std::string summary = StrCat("n = ", stats.count);
  if (stats.mean) {
    summary += ", mean " + Format("%.3g", *stats.mean * scale) + ", median " +
               Format("%.3g", *stats.median * scale) + ", p95 " +
               Format("%.3g", *stats.p95 * scale) + ", max " + Format("%.3g", *stats.max * scale);
  }
  Text(&image, summary, 10, 46, -1, 0.45);
  return image;
}

// Mean position (mm) and normal (deg) error per racket speed bin, as paired bars.
cv::Mat SpeedBinsImage(const RacketScore& racket) {
  constexpr int kWidth = 720, kHeight = 420, kLeft = 60, kRight = 60, kTop = 70, kBottom = 60;
  cv::Mat image(kHeight, kWidth, CV_8UC3, kWhite);
  const cv::Scalar kSecond(60, 140, 230);
  double top_mm = 0.0, top_deg = 0.0;
  for (const RacketSpeedBin& bin : racket.by_speed) {
    if (bin.position_error_m.mean) top_mm = std::max(top_mm, *bin.position_error_m.mean * 1e3);
    if (bin.normal_error_deg.mean) top_deg = std::max(top_deg, *bin.normal_error_deg.mean);
  }
  top_mm = NiceCeil(top_mm);
  top_deg = NiceCeil(top_deg);
  const int plot_width = kWidth - kLeft - kRight, plot_height = kHeight - kTop - kBottom;
  const int base = kTop + plot_height;
  const int n = static_cast<int>(racket.by_speed.size());
  for (int i = 0; i < n; ++i) {
    const RacketSpeedBin& bin = racket.by_speed[static_cast<size_t>(i)];
    const int x0 = kLeft + i * plot_width / n, x1 = kLeft + (i + 1) * plot_width / n;
    const int w = (x1 - x0) / 3;
    if (bin.position_error_m.mean) {
      const int h = static_cast<int>(*bin.position_error_m.mean * 1e3 / top_mm * plot_height);
      cv::rectangle(image, cv::Rect(x0 + w / 2, base - h, w, h), kBar, cv::FILLED);
    }
    if (bin.normal_error_deg.mean) {
      const int h = static_cast<int>(*bin.normal_error_deg.mean / top_deg * plot_height);
      cv::rectangle(image, cv::Rect(x0 + w / 2 + w, base - h, w, h), kSecond, cv::FILLED);
    }
    const std::string label = std::isfinite(bin.max_mps) ? Format("%g", bin.min_mps) + "-" + Format("%g", bin.max_mps)
                                                         : ">= " + Format("%g", bin.min_mps);
    Text(&image, label + " m/s", (x0 + x1) / 2, base + 20, 0, 0.42);
    Text(&image, StrCat("n = ", bin.frames_visible), (x0 + x1) / 2, base + 38, 0, 0.38);
  }
  cv::line(image, {kLeft, base}, {kLeft + plot_width, base}, kBlack);
  cv::line(image, {kLeft, kTop}, {kLeft, base}, kBar);
  cv::line(image, {kLeft + plot_width, kTop}, {kLeft + plot_width, base}, kSecond);
  Text(&image, Format("%g mm", top_mm), kLeft - 6, kTop + 5, 1, 0.42);
  Text(&image, Format("%g deg", top_deg), kLeft + plot_width + 6, kTop + 5, -1, 0.42);
  Text(&image, "0", kLeft - 6, base, 1, 0.42);
  Text(&image, "racket error by true speed: position (mm, left), normal (deg, right), means", 10, 24, -1, 0.55);
  std::string slow = "below 3 m/s: ";
  if (racket.below_3_mps.position_error_m.mean) {
    slow += Format("%.2f mm", *racket.below_3_mps.position_error_m.mean * 1e3) + ", " +
            Format("%.2f deg", *racket.below_3_mps.normal_error_deg.mean);
  } else {
    slow += "no frames";
  }
  Text(&image, slow, 10, 48, -1, 0.45);
  return image;
}

}  // namespace

Status WriteConfusionPlot(const StrokeScore& strokes, const std::string& path) {
  return WritePng(ConfusionImage(strokes), path);
}

Result<std::vector<std::string>> WritePlots(const EvalReport& report, const std::string& dir) {
  std::error_code error;
  std::filesystem::create_directories(dir, error);
  if (error) return Status::Internal(StrCat(dir, ": cannot create: ", error.message()));
  std::vector<std::string> written;
  const auto write = [&](const cv::Mat& image, const std::string& name) {
    const std::string path = (std::filesystem::path(dir) / name).string();
    TTV_RETURN_IF_ERROR(WritePng(image, path));
    written.push_back(path);
    return Status::Ok();
  };
  TTV_RETURN_IF_ERROR(write(ConfusionImage(report.strokes), "stroke_confusion.png"));
  if (!report.ball.position_errors_m.empty()) {
    TTV_RETURN_IF_ERROR(
        write(HistogramImage(report.ball.position_errors_m, report.ball.position_error_m, 1e3,
                             "ball 3D error", "error (mm)"),
              "ball_error.png"));
  }
  if (!report.racket.position_errors_m.empty()) {
    TTV_RETURN_IF_ERROR(
        write(HistogramImage(report.racket.position_errors_m, report.racket.position_error_m, 1e3,
                             "racket 3D position error", "error (mm)"),
              "racket_position_error.png"));
  }
  if (!report.racket.normal_errors_deg.empty()) {
    TTV_RETURN_IF_ERROR(
        write(HistogramImage(report.racket.normal_errors_deg, report.racket.normal_error_deg, 1.0,
                             "racket normal error", "angle (deg)"),
              "racket_normal_error.png"));
  }
  const bool speeds = std::any_of(report.racket.by_speed.begin(), report.racket.by_speed.end(),
                                  [](const RacketSpeedBin& bin) { return bin.position_error_m.count > 0; });
  if (speeds) TTV_RETURN_IF_ERROR(write(SpeedBinsImage(report.racket), "racket_error_by_speed.png"));
  return written;
}

Result<std::vector<std::string>> WriteMarkSheets(const std::vector<Label2d>& labels,
                                                 const std::map<std::string, std::map<uint64_t, Mark2d>>& marks,
                                                 const std::string& dataset_dir, double fp_gate_px,
                                                 const std::string& dir) {
  namespace fs = std::filesystem;
  std::error_code error;
  fs::create_directories(dir, error);
  if (error) return Status::Internal(StrCat(dir, ": ", error.message()));
  constexpr int kCropW = 64, kCropH = 44, kZoom = 3, kColumns = 6, kMaxTiles = 48, kCaption = 18;
  std::map<std::string, std::vector<const Label2d*>> by_camera;
  for (const Label2d& l : labels) {
    if (l.visible < 0) continue;
    const auto cam = marks.find(l.camera);
    const bool marked = cam != marks.end() && cam->second.count(l.frame) > 0;
    if (l.visible == 1 || marked) by_camera[l.camera].push_back(&l);
  }
  std::vector<std::string> written;
  for (auto& [camera, list] : by_camera) {
    std::sort(list.begin(), list.end(), [](const Label2d* a, const Label2d* b) { return a->frame < b->frame; });
    std::vector<const Label2d*> tiles;
    const size_t n = std::min<size_t>(list.size(), kMaxTiles);
    for (size_t k = 0; k < n; ++k) tiles.push_back(list[k * list.size() / n]);
    const int rows = static_cast<int>((tiles.size() + kColumns - 1) / kColumns);
    cv::Mat sheet(rows * (kCropH * kZoom + kCaption), kColumns * kCropW * kZoom, CV_8UC3, kWhite);
    cv::VideoCapture video;
    int64_t video_next = 0;
    cv::Mat image;
    for (size_t k = 0; k < tiles.size(); ++k) {
      const Label2d& l = *tiles[k];
      image = fs::exists(l.image) ? cv::imread(l.image, cv::IMREAD_COLOR) : cv::Mat();
      if (image.empty()) {  // an H.264 dataset: the camera's video, read forwards
        if (!video.isOpened()) {
          video.open((fs::path(dataset_dir) / (camera + ".mkv")).string());
          video_next = 0;
        }
        while (video.isOpened() && video_next <= static_cast<int64_t>(l.frame) && video.read(image)) ++video_next;
        if (video_next != static_cast<int64_t>(l.frame) + 1) image.release();
        if (!image.empty() && image.channels() == 1) cv::cvtColor(image, image, cv::COLOR_GRAY2BGR);
      }
      if (image.empty()) return Status::NotFound(StrCat(l.image, ": missing, and no frame ", l.frame, " in ", camera, ".mkv"));
      const auto cam = marks.find(camera);
      const Mark2d* mark = nullptr;
      if (cam != marks.end()) {
        const auto m = cam->second.find(l.frame);
        if (m != cam->second.end()) mark = &m->second;
      }
      const cv::Point2d centre = l.visible == 1 ? cv::Point2d(l.u, l.v) : cv::Point2d(mark->u, mark->v);
      const cv::Rect crop(static_cast<int>(std::lround(centre.x)) - kCropW / 2,
                          static_cast<int>(std::lround(centre.y)) - kCropH / 2, kCropW, kCropH);
      cv::Mat tile(kCropH, kCropW, CV_8UC3, kGrey);
      const cv::Rect inside = crop & cv::Rect(0, 0, image.cols, image.rows);
      if (inside.area() > 0) image(inside).copyTo(tile(inside - crop.tl()));
      cv::Mat zoomed;
      cv::resize(tile, zoomed, {}, kZoom, kZoom, cv::INTER_NEAREST);
      auto to_tile = [&](double u, double v) {
        return cv::Point(static_cast<int>(std::lround((u - crop.x + 0.5) * kZoom)),
                         static_cast<int>(std::lround((v - crop.y + 0.5) * kZoom)));
      };
      std::string caption = StrCat("#", l.frame);
      if (l.visible == 1) cv::circle(zoomed, to_tile(l.u, l.v), 6 * kZoom, cv::Scalar(60, 200, 60), 1, cv::LINE_AA);
      if (mark != nullptr) {
        const double err = l.visible == 1 ? std::hypot(mark->u - l.u, mark->v - l.v) : 1e9;
        const bool fp = err > fp_gate_px;
        const cv::Scalar colour = fp ? cv::Scalar(0, 140, 255) : cv::Scalar(40, 40, 230);
        const cv::Point p = to_tile(mark->u, mark->v);
        cv::line(zoomed, p - cv::Point(5, 0), p + cv::Point(5, 0), colour, 1, cv::LINE_AA);
        cv::line(zoomed, p - cv::Point(0, 5), p + cv::Point(0, 5), colour, 1, cv::LINE_AA);
        caption += fp ? " false positive" : " " + Format("%.1f px", err);
      } else {
        caption += " missed";
      }
      const int x = static_cast<int>(k % kColumns) * kCropW * kZoom;
      const int y = static_cast<int>(k / kColumns) * (kCropH * kZoom + kCaption);
      zoomed.copyTo(sheet(cv::Rect(x, y, zoomed.cols, zoomed.rows)));
      Text(&sheet, caption, x + 4, y + kCropH * kZoom + 13, -1, 0.4);
    }
    const std::string path = (fs::path(dir) / ("marks_" + camera + ".png")).string();
    TTV_RETURN_IF_ERROR(WritePng(sheet, path));
    written.push_back(path);
  }
  return written;
}

}  // namespace ttv
