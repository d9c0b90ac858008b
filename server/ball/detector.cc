#include "ball/detector.h"
#include "ball/motion_detector.h"

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#if defined(__SSE2__)
#include <emmintrin.h>  // every x86-64 has SSE2
#endif

#include "core/image_window.h"
#include "core/logging.h"

namespace ttv::ball {
namespace {

constexpr int kGrowPx = 4;
constexpr double kNoiseFloor = 6.0;  // |D|_1 of sensor noise, 8-bit units

// Colour strength of a background difference (B, G, R in 8-bit units): > 0 where the ball's
// colour is, and how strongly; <= 0 elsewhere. `scale` multiplies the thresholds.
struct ColourGate {
  BallDetectorOptions o;
  double scale = 1.0;

  double Strength(double db, double dg, double dr) const {
    if (o.colour_space == ColourSpace::kYCbCr) {
      if (o.colour == BallColour::kOrange) {
        const double cr = 0.5 * dr - 0.4187 * dg - 0.0813 * db;
        const double cb = -0.1687 * dr - 0.3313 * dg + 0.5 * db;
        if (cr < o.cr_min * scale || -cb < o.chroma_ratio * cr) return 0.0;
        if (cr < o.min_saturation * (0.299 * dr + 0.587 * dg + 0.114 * db)) return 0.0;
        return cr;
      }
      const double y = 0.299 * dr + 0.587 * dg + 0.114 * db;
      const double cr = 0.5 * dr - 0.4187 * dg - 0.0813 * db;
      const double cb = -0.1687 * dr - 0.3313 * dg + 0.5 * db;
      if (y < o.y_min * scale || std::abs(cr) > o.white_chroma_max * y ||
          std::abs(cb) > o.white_chroma_max * y) {
        return 0.0;
      }
      return y;
    }
    // HSV of the difference (negative parts clipped).
    const double b = std::max(0.0, db), g = std::max(0.0, dg), r = std::max(0.0, dr);
    const double v = std::max({b, g, r}), lo = std::min({b, g, r});
    if (v < o.value_min * scale) return 0.0;
    const double s = (v - lo) / v;
    if (o.colour == BallColour::kWhite) return s < 0.25 ? v : 0.0;
    if (s < o.hsv_saturation_min || v != r) return 0.0;
    const double hue = 60.0 * (g - b) / (v - lo);
    return hue >= o.hue_min_deg && hue <= o.hue_max_deg ? v : 0.0;
  }
};

// B, G, R of pixel (x, y) of a BGR image, or of the 2x2 cell at even (x, y) of a BayerRG mosaic
// (R G / G B).
template <bool kBayer>
inline void Sample(const cv::Mat& m, int x, int y, int* bgr) {
  if constexpr (kBayer) {
    const uint8_t* r0 = m.ptr<uint8_t>(y) + x;
    const uint8_t* r1 = m.ptr<uint8_t>(y + 1) + x;
    bgr[0] = r1[1];
    bgr[1] = (r0[1] + r1[0] + 1) >> 1;
    bgr[2] = r0[0];
  } else {
    const uint8_t* p = m.ptr<uint8_t>(y) + 3 * x;
    bgr[0] = p[0];
    bgr[1] = p[1];
    bgr[2] = p[2];
  }
}

// Fills the holes of a binary region (CV_8U, 0 / 255): what the border's background cannot reach.
void FillHoles(cv::Mat* region) {
  cv::Mat padded;
  cv::copyMakeBorder(*region, padded, 1, 1, 1, 1, cv::BORDER_CONSTANT, cv::Scalar(0));
  cv::floodFill(padded, cv::Point(0, 0), cv::Scalar(128));
  const cv::Mat inner = padded(cv::Rect(1, 1, region->cols, region->rows));
  region->setTo(cv::Scalar(255), inner == 0);
}

cv::Rect Clip(const cv::Rect& r, int w, int h) { return r & cv::Rect(0, 0, w, h); }
cv::Rect EvenAligned(cv::Rect r) {
  const int x0 = r.x & ~1, y0 = r.y & ~1;
  const int x1 = (r.x + r.width + 1) & ~1, y1 = (r.y + r.height + 1) & ~1;
  return {x0, y0, x1 - x0, y1 - y0};
}

// A cluster of coarse seed cells, in full-resolution pixels.
struct Seeds {
  int x0, y0, x1, y1;  // inclusive bounds of the cells' top-left pixels
  int count = 0;
};

std::vector<Seeds> Cluster(const std::vector<cv::Point>& cells, int join_px) {
  std::vector<Seeds> clusters;
  for (const cv::Point& p : cells) {
    Seeds* home = nullptr;
    for (Seeds& c : clusters) {
      if (p.x >= c.x0 - join_px && p.x <= c.x1 + join_px && p.y >= c.y0 - join_px &&
          p.y <= c.y1 + join_px) {
        home = &c;
        break;
      }
    }
    if (home == nullptr) {
      clusters.push_back({p.x, p.y, p.x, p.y, 0});
      home = &clusters.back();
    }
    home->x0 = std::min(home->x0, p.x);
    home->x1 = std::max(home->x1, p.x);
    home->y0 = std::min(home->y0, p.y);
    home->y1 = std::max(home->y1, p.y);
    ++home->count;
  }
  // Merge clusters whose grown boxes overlap (a cluster may have started in two places).
  for (bool merged = true; merged;) {
    merged = false;
    for (size_t i = 0; i < clusters.size() && !merged; ++i) {
      for (size_t j = i + 1; j < clusters.size() && !merged; ++j) {
        Seeds& a = clusters[i];
        const Seeds& b = clusters[j];
        if (b.x0 <= a.x1 + join_px && b.x1 >= a.x0 - join_px && b.y0 <= a.y1 + join_px &&
            b.y1 >= a.y0 - join_px) {
          a = {std::min(a.x0, b.x0), std::min(a.y0, b.y0), std::max(a.x1, b.x1),
               std::max(a.y1, b.y1), a.count + b.count};
          clusters.erase(clusters.begin() + static_cast<std::ptrdiff_t>(j));
          merged = true;
        }
      }
    }
  }
  return clusters;
}

std::optional<Ellipse> FromRotatedRect(const cv::RotatedRect& r) {
  if (!(r.size.width > 0) || !(r.size.height > 0)) return std::nullopt;
  Ellipse e;
  e.centre = Eigen::Vector2d(r.center.x, r.center.y);
  double angle = r.angle * M_PI / 180.0;
  double major = r.size.width / 2.0, minor = r.size.height / 2.0;
  if (minor > major) {
    std::swap(major, minor);
    angle += M_PI / 2;
  }
  e.semi_major = major;
  e.semi_minor = minor;
  e.angle_rad = angle;
  return e;
}

class DetectorImpl final : public BallDetector {
 public:
  DetectorImpl(const BallDetectorOptions& options, PixelFormat format, int width, int height)
      : options_(options),
        bayer_(format == PixelFormat::kBayerRg8),
        width_(width),
        height_(height),
        stride_(options.coarse_stride > 0 ? options.coarse_stride : (width >= 960 ? 4 : 2)) {}

  Status SetOptions(const BallDetectorOptions& options) override {
    TTV_RETURN_IF_ERROR(options.Check());
    options_ = options;
    return Status::Ok();
  }

  std::vector<BallCandidate> Detect(const cv::Mat& image,
                                    const std::optional<DetectionHint>& hint) override {
    TTV_CHECK(image.cols == width_ && image.rows == height_ &&
              image.type() == (bayer_ ? CV_8UC1 : CV_8UC3))
        << "image " << image.cols << "x" << image.rows << " type " << image.type()
        << " does not match the detector's";
    if (background_.empty()) {
      background_ = image.clone();
      ++frame_;
      return {};
    }
    EstimateGain(image);
    std::vector<BallCandidate> found;
    last_used_roi_ = false;
    if (hint) {
      const Eigen::Vector2d start = hint->position_px - hint->streak_px;
      const double margin = options_.roi_margin_px + hint->radius_px;
      const cv::Rect box(static_cast<int>(std::floor(std::min(start.x(), hint->position_px.x()) - margin)),
                         static_cast<int>(std::floor(std::min(start.y(), hint->position_px.y()) - margin)),
                         static_cast<int>(std::abs(hint->streak_px.x()) + 2 * margin) + 1,
                         static_cast<int>(std::abs(hint->streak_px.y()) + 2 * margin) + 1);
      const cv::Rect roi = Clip(EvenAligned(box), width_ & ~1, height_ & ~1);
      if (roi.area() > 0) {
        found = Search(image, roi, hint);
        last_used_roi_ = true;
      }
    }
    if (found.empty()) {
      last_used_roi_ = false;
      found = Search(image, cv::Rect(0, 0, width_ & ~1, height_ & ~1), hint);
    }
    previous_.clear();
    for (const BallCandidate& c : found) previous_.push_back(c.midpoint_px);
    UpdateBackground(image);
    ++frame_;
    return found;
  }

  bool last_used_roi() const override { return last_used_roi_; }

 private:
  // Per-channel gain of the frame over the background, from a sparse grid of pixels that look
  // like background.
  void EstimateGain(const cv::Mat& image) {
    std::array<double, 3> sum_i{}, sum_b{};
    const int step = 48;
    for (int y = step / 2; y + 1 < height_; y += step) {
      for (int x = step / 2; x + 1 < width_; x += step) {
        int a[3], b[3];
        if (bayer_) {
          Sample<true>(image, x & ~1, y & ~1, a);
          Sample<true>(background_, x & ~1, y & ~1, b);
        } else {
          Sample<false>(image, x, y, a);
          Sample<false>(background_, x, y, b);
        }
        bool still = true;
        for (int c = 0; c < 3; ++c) {
          still = still && std::abs(a[c] - gain_[static_cast<size_t>(c)] * b[c]) < 2 * options_.foreground_diff;
        }
        if (!still) continue;
        for (int c = 0; c < 3; ++c) {
          sum_i[static_cast<size_t>(c)] += a[c];
          sum_b[static_cast<size_t>(c)] += b[c];
        }
      }
    }
    for (size_t c = 0; c < 3; ++c) {
      if (sum_b[c] > 1000.0) gain_[c] = std::clamp(sum_i[c] / sum_b[c], 0.5, 2.0);
    }
  }

  // The orange YCbCr gate in fixed point (x 1024) on a colour or colour difference.
  static bool OrangeFixed(int db, int dg, int dr, int cr_min, int ratio, int saturation) {
    const int cr = 512 * dr - 429 * dg - 83 * db;
    if (cr < cr_min) return false;
    const int cb = -173 * dr - 339 * dg + 512 * db;
    if (-static_cast<int64_t>(cb) * 1024 < static_cast<int64_t>(ratio) * cr) return false;
    const int luma = 306 * dr + 601 * dg + 117 * db;
    return static_cast<int64_t>(cr) * 1024 >= static_cast<int64_t>(saturation) * luma;
  }

  template <bool kBayer>
  void CoarseScan(const cv::Mat& image, const cv::Rect& roi, std::vector<cv::Point>* cells) const {
    ColourGate gate{options_, options_.seed_factor};
    const int g0 = static_cast<int>(std::lround(gain_[0] * 256)), g1 = static_cast<int>(std::lround(gain_[1] * 256)),
              g2 = static_cast<int>(std::lround(gain_[2] * 256));
    const bool orange_ycbcr =
        options_.colour == BallColour::kOrange && options_.colour_space == ColourSpace::kYCbCr;
    // Fixed-point Cr and Cb (x 1024) for the common case.
    const int cr_min = static_cast<int>(std::lround(options_.cr_min * options_.seed_factor * 1024));
    const int ratio = static_cast<int>(std::lround(options_.chroma_ratio * 1024));
    const int saturation = static_cast<int>(std::lround(options_.min_saturation * 1024));
    const int moved_l1 = static_cast<int>(std::lround(options_.foreground_diff));
    for (int y = roi.y; y + 1 < roi.y + roi.height; y += stride_) {
      for (int x = roi.x; x + 1 < roi.x + roi.width; x += stride_) {
        int a[3], b[3];
        Sample<kBayer>(image, x, y, a);
        Sample<kBayer>(background_, x, y, b);
        const int db = a[0] - ((b[0] * g0) >> 8), dg = a[1] - ((b[1] * g1) >> 8),
                  dr = a[2] - ((b[2] * g2) >> 8);
        const bool moved = std::abs(db) + std::abs(dg) + std::abs(dr) >= moved_l1;
        if (orange_ycbcr) {
          if (!OrangeFixed(db, dg, dr, cr_min, ratio, saturation) &&
              !(moved && OrangeFixed(a[0], a[1], a[2], cr_min, ratio, saturation))) {
            continue;
          }
        } else if (gate.Strength(db, dg, dr) <= 0.0 &&
                   !(moved && gate.Strength(a[0], a[1], a[2]) > 0.0)) {
          continue;
        }
        cells->emplace_back(x, y);
      }
    }
  }

  std::vector<BallCandidate> Search(const cv::Mat& image, const cv::Rect& roi,
                                    const std::optional<DetectionHint>& hint) {
    std::vector<cv::Point> cells;
    if (bayer_) {
      CoarseScan<true>(image, roi, &cells);
    } else {
      CoarseScan<false>(image, roi, &cells);
    }
    std::vector<BallCandidate> out;
    if (cells.empty() || cells.size() > 20000) return out;
    for (const Seeds& s : Cluster(cells, 2 * stride_)) {
      if (s.count < options_.min_seed_cells) continue;
      // The weak region reaches past the strong seeds by about a radius and the streak's ramp.
      const double reach = hint && hint->radius_px > 0.0 ? 1.5 * hint->radius_px : 0.5 * options_.max_radius_px;
      const int grow = static_cast<int>(std::ceil(reach)) + stride_ + kGrowPx + 2;
      cv::Rect window(s.x0 - grow, s.y0 - grow, s.x1 - s.x0 + 2 + 2 * grow, s.y1 - s.y0 + 2 + 2 * grow);
      window = Clip(EvenAligned(window), width_ & ~1, height_ & ~1);
      if (const std::optional<BallCandidate> c = Refine(image, window, s, hint)) out.push_back(*c);
    }
    std::sort(out.begin(), out.end(),
              [](const BallCandidate& a, const BallCandidate& b) { return a.score > b.score; });
    if (out.size() > static_cast<size_t>(options_.max_candidates)) {
      out.resize(static_cast<size_t>(options_.max_candidates));
    }
    return out;
  }

  std::optional<BallCandidate> Refine(const cv::Mat& image, const cv::Rect& window,
                                      const Seeds& seeds,
                                      const std::optional<DetectionHint>& hint) const {
    cv::Mat colour, back;
    WindowBgr(image, bayer_, window, &colour);
    WindowBgr(background_, bayer_, window, &back);
    const ColourGate gate{options_, 1.0};
    const float g0 = static_cast<float>(gain_[0]), g1 = static_cast<float>(gain_[1]),
                g2 = static_cast<float>(gain_[2]);
    // Every gate needs at least this much difference (Cr <= |D|_1 / 2, Y <= |D|_1, V <= |D|_1).
    const float min_l1 = static_cast<float>(std::min({2.0 * options_.cr_min, options_.y_min, options_.value_min}));
    cv::Mat strength(window.size(), CV_32F), raw(window.size(), CV_32F);
    cv::Mat mask(window.size(), CV_8U);
    for (int y = 0; y < window.height; ++y) {
      const uint8_t* a = colour.ptr<uint8_t>(y);
      const uint8_t* b = back.ptr<uint8_t>(y);
      float* s = strength.ptr<float>(y);
      float* w = raw.ptr<float>(y);
      uint8_t* m = mask.ptr<uint8_t>(y);
      for (int x = 0; x < window.width; ++x) {
        const float db = a[3 * x] - g0 * b[3 * x], dg = a[3 * x + 1] - g1 * b[3 * x + 1],
                    dr = a[3 * x + 2] - g2 * b[3 * x + 2];
        const float l1 = std::abs(db) + std::abs(dg) + std::abs(dr);
        // Moment weight: the size of the difference, linear in the ball's coverage whatever the
        // background, less the noise floor.
        w[x] = std::max(0.f, l1 - static_cast<float>(kNoiseFloor));
        if (l1 < min_l1) {  // too faint for any gate
          s[x] = 0.f;
          m[x] = 0;
          continue;
        }
        // The difference has the ball's colour, or the pixel has it and differs (a ball over
        // a red or orange background differs from it in another hue).
        double strength = gate.Strength(db, dg, dr);
        if (strength <= 0.0 && l1 >= options_.foreground_diff) {
          strength = gate.Strength(a[3 * x], a[3 * x + 1], a[3 * x + 2]);
        }
        s[x] = static_cast<float>(strength);
        m[x] = strength > 0.0 ? 255 : 0;
      }
    }
    cv::Mat labels, stats, centroids;
    const int n = cv::connectedComponentsWithStats(mask, labels, stats, centroids, 8, CV_32S);
    // The component with the most pixels inside the seeds' box.
    const cv::Rect seed_box(seeds.x0 - window.x, seeds.y0 - window.y, seeds.x1 - seeds.x0 + 2,
                            seeds.y1 - seeds.y0 + 2);
    std::vector<int> votes(static_cast<size_t>(n), 0);
    for (int y = std::max(0, seed_box.y); y < std::min(window.height, seed_box.y + seed_box.height); ++y) {
      const int* l = labels.ptr<int>(y);
      for (int x = std::max(0, seed_box.x); x < std::min(window.width, seed_box.x + seed_box.width); ++x) {
        ++votes[static_cast<size_t>(l[x])];
      }
    }
    int label = 0;
    for (int i = 1; i < n; ++i) {
      if (votes[static_cast<size_t>(i)] > votes[static_cast<size_t>(label)] || label == 0) {
        if (votes[static_cast<size_t>(i)] > 0) label = i;
      }
    }
    if (label == 0) return std::nullopt;
    const int area = stats.at<int>(label, cv::CC_STAT_AREA);
    const double r_min = options_.min_radius_px;
    if (area < M_PI * r_min * r_min) return std::nullopt;
    // Binary centroid, and moments weighted by the raw (signed, ungated) colour measure over the
    // region grown by a few pixels: the faint ends of a streak, below the gate, carry its length.
    cv::Mat region = labels == label;
    FillHoles(&region);  // a specular highlight fails the saturation gate inside the ball
    cv::Mat grown;
    cv::dilate(region, grown, cv::Mat(), cv::Point(-1, -1), kGrowPx);
    double sx = 0, sy = 0, sw = 0, swx = 0, swy = 0, swxx = 0, swyy = 0, swxy = 0, colour_sum = 0;
    int count = 0;
    for (int y = 0; y < window.height; ++y) {
      const uint8_t* r = region.ptr<uint8_t>(y);
      const uint8_t* g = grown.ptr<uint8_t>(y);
      const float* s = strength.ptr<float>(y);
      const float* raw_row = raw.ptr<float>(y);
      for (int x = 0; x < window.width; ++x) {
        if (r[x]) {
          sx += x;
          sy += y;
          colour_sum += s[x];
          ++count;
        }
        if (g[x]) {
          const double w = raw_row[x];
          sw += w;
          swx += w * x;
          swy += w * y;
          swxx += w * x * x;
          swyy += w * y * y;
          swxy += w * x * y;
        }
      }
    }
    if (count == 0 || sw <= 0.0) return std::nullopt;
    const Eigen::Vector2d offset(window.x, window.y);
    const Eigen::Vector2d centroid = Eigen::Vector2d(sx / count, sy / count) + offset;
    const double mx = swx / sw, my = swy / sw;
    Eigen::Matrix2d cov;
    cov << swxx / sw - mx * mx, swxy / sw - mx * my, swxy / sw - mx * my, swyy / sw - my * my;
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(cov);
    const double along = std::max(0.0, eig.eigenvalues()(1)), across = std::max(0.0, eig.eigenvalues()(0));
    Eigen::Vector2d axis = eig.eigenvectors().col(1);

    BallCandidate c;
    c.area_px = area;
    c.colour = colour_sum / count;
    c.radius_px = 2.0 * std::sqrt(across);
    const double half_length = 0.5 * std::sqrt(std::max(0.0, 12.0 * (along - across)));
    c.semi_major_px = 2.0 * std::sqrt(along);
    c.semi_minor_px = c.radius_px;
    c.midpoint_px = centroid;
    double correction = half_length;
    if (options_.centre_method != CentreMethod::kMoments) {
      std::vector<std::vector<cv::Point>> contours;
      cv::findContours(region, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
      size_t best = 0;
      for (size_t i = 1; i < contours.size(); ++i) {
        if (contours[i].size() > contours[best].size()) best = i;
      }
      if (contours.empty() || contours[best].size() < 6) return std::nullopt;
      std::optional<Ellipse> e;
      switch (options_.centre_method) {
        case CentreMethod::kSeedLsq: {
          std::vector<Eigen::Vector2d> points;
          points.reserve(contours[best].size());
          for (const cv::Point& p : contours[best]) points.emplace_back(p.x, p.y);
          e = FitEllipseSeed(points);
          break;
        }
        case CentreMethod::kFitEllipse: e = FromRotatedRect(cv::fitEllipse(contours[best])); break;
        case CentreMethod::kAms: e = FromRotatedRect(cv::fitEllipseAMS(contours[best])); break;
        case CentreMethod::kDirect: e = FromRotatedRect(cv::fitEllipseDirect(contours[best])); break;
        case CentreMethod::kMoments: break;
      }
      if (!e || !std::isfinite(e->centre.x()) || !std::isfinite(e->centre.y())) return std::nullopt;
      c.midpoint_px = e->centre + offset;
      c.semi_major_px = e->semi_major;
      c.semi_minor_px = e->semi_minor;
      c.radius_px = e->semi_minor;
      axis = Eigen::Vector2d(std::cos(e->angle_rad), std::sin(e->angle_rad));
      correction = e->semi_major - e->semi_minor;  // eq. (3)
    }
    if (c.radius_px < options_.min_radius_px || c.radius_px > options_.max_radius_px) {
      return std::nullopt;
    }
    // Motion direction: the hint, else the nearest candidate of the previous frame.
    std::optional<Eigen::Vector2d> motion;
    if (hint && hint->streak_px.norm() > 0.5) {
      motion = hint->streak_px;
    } else if (!previous_.empty()) {
      const Eigen::Vector2d* nearest = nullptr;
      for (const Eigen::Vector2d& p : previous_) {
        if (nearest == nullptr || (p - c.midpoint_px).norm() < (*nearest - c.midpoint_px).norm()) nearest = &p;
      }
      const Eigen::Vector2d step = c.midpoint_px - *nearest;
      if (step.norm() > 1.0 && step.norm() < 20.0 * (c.radius_px + half_length + 5.0)) motion = step;
    }
    c.direction = motion ? motion->normalized() : axis;
    if (motion) {
      c.direction = axis.dot(*motion) >= 0 ? axis : Eigen::Vector2d(-axis);
    }
    c.centre_px = c.midpoint_px;
    if (options_.shadow_correction && motion) {
      // With moments, the hint's streak (the track's velocity over the exposure) is a better
      // length than the second moments (which the ball's shading biases) when the two agree.
      Eigen::Vector2d half = correction * c.direction;
      if (options_.centre_method == CentreMethod::kMoments && hint && hint->streak_px.norm() > 0.5 &&
          std::abs(2.0 * half_length - hint->streak_px.norm()) < 0.3 * hint->streak_px.norm() + 3.0) {
        half = 0.5 * hint->streak_px;
        c.direction = hint->streak_px.normalized();
      }
      c.half_length_px = half.norm();
      c.centre_px = c.midpoint_px + half;
      c.shadow_corrected = true;
    }
    // Score: colour strength, roundness of the swept disk, agreement with the hint.
    const double swept_area = M_PI * c.radius_px * c.radius_px + 4.0 * c.radius_px * half_length;
    const double fill = std::min(area, static_cast<int>(swept_area)) / std::max(swept_area, static_cast<double>(area));
    double score = std::min(1.0, c.colour / (4.0 * options_.cr_min)) * std::clamp(fill, 0.0, 1.0);
    if (hint) {
      const double sigma = 8.0 + 0.5 * hint->streak_px.norm();
      score *= 0.3 + 0.7 * std::exp(-0.5 * (c.centre_px - hint->position_px).squaredNorm() / (sigma * sigma));
      if (hint->radius_px > 0.0) {
        const double dr = (c.radius_px - hint->radius_px) / (0.35 * hint->radius_px + 1.0);
        score *= 0.3 + 0.7 * std::exp(-0.5 * dr * dr);
      }
    }
    c.score = score;
    if (score < options_.min_score) return std::nullopt;
    return c;
  }

  // Running average over one slice of rows, not learning what differs from it (the ball).
  // Running average over one slice of rows: b += (a - b) / 8 per byte where |a - b| is below
  // foreground_diff (what moves, the ball, is not learnt). The slow exposure drift is learnt;
  // the per-frame gain covers what the background has not caught up with.
  void UpdateBackground(const cv::Mat& image) {
    const int slices = options_.background_slices;
    const int shift = options_.background_rate_shift;
    const int limit = static_cast<int>(std::lround(options_.foreground_diff));
    const int n = width_ * (bayer_ ? 1 : 3);
    for (int y = static_cast<int>(frame_ % static_cast<uint64_t>(slices)); y < height_; y += slices) {
      const uint8_t* a = image.ptr<uint8_t>(y);
      uint8_t* b = background_.ptr<uint8_t>(y);
      int i = 0;
#if defined(__SSE2__)
      const __m128i zero = _mm_setzero_si128();
      const __m128i below = _mm_set1_epi8(static_cast<char>(std::min(limit - 1, 127)));
      const __m128i round = _mm_set1_epi16(static_cast<int16_t>((1 << shift) >> 1));
      for (; i + 16 <= n; i += 16) {
        const __m128i va = _mm_loadu_si128(reinterpret_cast<const __m128i*>(a + i));
        const __m128i vb = _mm_loadu_si128(reinterpret_cast<const __m128i*>(b + i));
        const __m128i diff = _mm_or_si128(_mm_subs_epu8(va, vb), _mm_subs_epu8(vb, va));
        const __m128i still = _mm_cmpeq_epi8(_mm_subs_epu8(diff, below), zero);  // diff < limit
        // b + (a - b) / 2^shift, rounded, in 16 bits.
        auto step = [&](__m128i a16, __m128i b16) {
          const __m128i d = _mm_sub_epi16(a16, b16);
          const __m128i up = _mm_srai_epi16(_mm_add_epi16(d, round), shift);
          return _mm_add_epi16(b16, up);
        };
        const __m128i lo = step(_mm_unpacklo_epi8(va, zero), _mm_unpacklo_epi8(vb, zero));
        const __m128i hi = step(_mm_unpackhi_epi8(va, zero), _mm_unpackhi_epi8(vb, zero));
        const __m128i learnt = _mm_packus_epi16(lo, hi);
        const __m128i out = _mm_or_si128(_mm_and_si128(still, learnt), _mm_andnot_si128(still, vb));
        _mm_storeu_si128(reinterpret_cast<__m128i*>(b + i), out);
      }
#endif
      for (; i < n; ++i) {
        const int d = a[i] - b[i];
        if (std::abs(d) < limit) b[i] = static_cast<uint8_t>(b[i] + ((d + ((1 << shift) >> 1)) >> shift));
      }
    }
  }

  BallDetectorOptions options_;
  bool bayer_;
  int width_, height_;
  int stride_;  // of the coarse search, pixels (even)
  cv::Mat background_;
  std::array<double, 3> gain_{1.0, 1.0, 1.0};
  uint64_t frame_ = 0;
  std::vector<Eigen::Vector2d> previous_;
  bool last_used_roi_ = false;
};

}  // namespace

Result<std::unique_ptr<BallDetector>> BallDetector::Create(const BallDetectorOptions& options,
                                                           PixelFormat format, int width,
                                                           int height, double frame_rate_hz) {
  TTV_RETURN_IF_ERROR(options.Check());
  if (width < 16 || height < 16) {
    return Status::Invalid(StrCat("image size ", width, "x", height, " is too small"));
  }
  if (options.method == DetectionMethod::kMotion) return CreateMotionDetector(options, format, width, height, frame_rate_hz);
  if (format == PixelFormat::kMono8) {
    return Status::Invalid(
        "the background method needs colour: pixel_format mono8 takes ball.detector.method: motion");
  }
  return std::unique_ptr<BallDetector>(new DetectorImpl(options, format, width, height));
}

}  // namespace ttv::ball
