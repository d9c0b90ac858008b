#include "racket/detector.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <tuple>
#include <numbers>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "core/image_window.h"

namespace ttv::racket {
namespace {

constexpr double kPi = std::numbers::pi;

// The red test on raw B, G, R (the HSV threshold without the conversion): V = max, S =
// (max - min) / max, and red's hue, 60 (G - B) / (max - min) degrees when R is the maximum.
struct RedTest {
  int half_width_x60 = 0;  // hue half width in degrees (R must be the maximum: <= 60)
  int saturation_min = 0;
  int value_min = 0;
  bool operator()(int b, int g, int r) const {
    if (r < value_min || r < g || r < b) return false;
    const int lo = std::min(g, b);
    const int range = r - lo;
    if (range * 255 < saturation_min * r) return false;
    return std::abs(g - b) * 60 <= half_width_x60 * range;
  }
};

cv::Rect Clip(const cv::Rect& r, int w, int h) { return r & cv::Rect(0, 0, w, h); }

// The largest difference over the three channels of two B, G, R pixels (uint8_t pointers or
// std::array<int, 3>).
template <typename P, typename Q>
int MaxChannelDiff(const P& p, const Q& q) {
  return std::max({std::abs(int{p[0]} - int{q[0]}), std::abs(int{p[1]} - int{q[1]}), std::abs(int{p[2]} - int{q[2]})});
}

// The hue rotation by `deg` degrees about the grey axis, for B, G, R vectors (a rotation of
// RGB space that keeps grey grey and the chroma's length).
cv::Matx33f HueRotation(double deg) {
  const double t = deg * kPi / 180.0, c = std::cos(t), s = std::sin(t) / std::sqrt(3.0), k = (1.0 - c) / 3.0;
  // In R, G, B order; hue runs R -> G -> B.
  const cv::Matx33d rgb(c + k, k - s, k + s,
                        k + s, c + k, k - s,
                        k - s, k + s, c + k);
  cv::Matx33d bgr;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) bgr(i, j) = rgb(2 - i, 2 - j);
  }
  return cv::Matx33f(bgr);
}

// The mean colour's hue of a window's masked pixels, degrees: its angle about the grey axis
// (the angle HueRotation turns), R at 0, G at 120, B at 240.
double MeanHue(const cv::Mat& bgr, const cv::Mat& mask) {
  const cv::Scalar m = cv::mean(bgr, mask);
  const double x = m[2] - 0.5 * (m[0] + m[1]), y = std::sqrt(3.0) / 2.0 * (m[1] - m[0]);
  return std::atan2(y, x) * 180.0 / kPi;
}

// Even origin and size, for a Bayer mosaic's 2x2 cells.
cv::Rect EvenAligned(cv::Rect r, int w, int h) {
  const int x0 = r.x & ~1, y0 = r.y & ~1;
  int x1 = std::min(w, (r.x + r.width + 1) & ~1), y1 = std::min(h, (r.y + r.height + 1) & ~1);
  x1 &= ~1;
  y1 &= ~1;
  return {x0, y0, std::max(0, x1 - x0), std::max(0, y1 - y0)};
}

// The median of small integer keys (0 .. kBins - 1) by counting: the key at sorted index n / 2,
// what std::nth_element gives, without storing the values.
template <int kBins>
class CountingMedian {
 public:
  void Add(int key) {
    ++counts_[static_cast<size_t>(key)];
    ++n_;
  }
  bool empty() const { return n_ == 0; }
  int Key() const {
    int seen = 0;
    for (int k = 0; k < kBins; ++k) {
      seen += counts_[static_cast<size_t>(k)];
      if (seen > n_ / 2) return k;
    }
    return 0;
  }

 private:
  std::array<int, kBins> counts_{};
  int n_ = 0;
};

float Bilinear(const cv::Mat& m, double x, double y) {
  const int x0 = static_cast<int>(std::floor(x)), y0 = static_cast<int>(std::floor(y));
  const float fx = static_cast<float>(x - x0), fy = static_cast<float>(y - y0);
  const float* r0 = m.ptr<float>(y0) + x0;
  const float* r1 = m.ptr<float>(y0 + 1) + x0;
  return (1.f - fy) * ((1.f - fx) * r0[0] + fx * r0[1]) + fy * ((1.f - fx) * r1[0] + fx * r1[1]);
}

struct Ellipse {
  Eigen::Vector2d centre = Eigen::Vector2d::Zero();
  double a = 0.0, b = 0.0, angle = 0.0;  // semi-axis along `angle`, the other, radians
};

std::optional<Ellipse> FitOutline(const std::vector<cv::Point2f>& points, EllipseFit fit) {
  if (points.size() < 6) return std::nullopt;
  cv::RotatedRect r;
  switch (fit) {
    case EllipseFit::kLs:
      r = cv::fitEllipse(points);
      break;
    case EllipseFit::kAms:
      r = cv::fitEllipseAMS(points);
      break;
    case EllipseFit::kDirect:
      r = cv::fitEllipseDirect(points);
      break;
  }
  if (!(r.size.width > 1.0f && r.size.height > 1.0f) || !std::isfinite(r.center.x))
    return std::nullopt;
  Ellipse e;
  e.centre = {r.center.x, r.center.y};
  e.a = 0.5 * r.size.width;
  e.b = 0.5 * r.size.height;
  e.angle = r.angle * kPi / 180.0;
  return e;
}

class RacketDetectorImpl final : public RacketDetector {
 public:
  RacketDetectorImpl(
      const RacketDetectorOptions& o, PixelFormat format, int w, int h, double focal_px)
      : o_(o),
        bayer_(format == PixelFormat::kBayerRg8),
        width_(w),
        height_(h),
        focal_px_(focal_px) {
    SetThresholds(o);
    SetPrior(o.rubber_hue_deg);
  }

  Status SetOptions(const RacketDetectorOptions& o) override {
    TTV_RETURN_IF_ERROR(o.Check());
    o_ = o;
    SetThresholds(o);
    // A changed prior starts the learning again; otherwise what was learnt is kept.
    if (std::abs(std::remainder(o.rubber_hue_deg - prior_hue_deg_, 360.0)) > 1e-9) SetPrior(o.rubber_hue_deg);
    return Status::Ok();
  }

  void Confirm(const RacketImageDetection& d) override {
    if (d.dark || d.colour < 0 || d.colour >= kRubberColours) return;
    ++learnt_.confirmed;
    if (!o_.learn_colour) return;
    if (d.colour != learnt_.colour) {
      // Another colour held a pose: it is the rubber now, at its measured hue.
      learnt_.colour = d.colour;
      learnt_.hue_deg = ClampHue(d.colour, d.hue_deg);
      learnt_.confirmed_colour = 0;
      learnt_.saturation = 0.0;
      saturation_sum_ = 0.0;
    } else {
      learnt_.hue_deg =
          ClampHue(d.colour, learnt_.hue_deg + o_.colour_learn_rate * std::remainder(d.hue_deg - learnt_.hue_deg, 360.0));
    }
    // The saturation: the mean of the first confirmations, then followed like the hue.
    ++learnt_.confirmed_colour;
    if (learnt_.confirmed_colour <= o_.colour_saturation_after) {
      saturation_sum_ += d.saturation;
      if (learnt_.confirmed_colour == o_.colour_saturation_after) learnt_.saturation = saturation_sum_ / o_.colour_saturation_after;
    } else {
      learnt_.saturation += o_.colour_learn_rate * (d.saturation - learnt_.saturation);
    }
  }

  LearntRubberColour learnt_colour() const override { return learnt_; }

  std::optional<RacketImageDetection> Detect(const cv::Mat& image,
                                             const std::optional<RacketHint>& hint) override {
    std::optional<RacketImageDetection> found = DetectOnce(image, hint);
    // What was learnt can shut the rubber out (a learnt saturation above what the rubber now
    // shows, a colour confirmed in error): with nothing found for colour_forget_frames frames in
    // a row, the learning starts again from the prior.
    learnt_seen_ago_ = found && !found->dark && found->colour == learnt_.colour ? 0 : learnt_seen_ago_ + 1;
    if (found) {
      misses_ = 0;
    } else if (++misses_ >= o_.colour_forget_frames && o_.colour_forget_frames > 0 && learnt_.confirmed > 0) {
      SetPrior(prior_hue_deg_);
      misses_ = 0;
    }
    return found;
  }

  std::optional<RacketImageDetection> DetectOnce(const cv::Mat& image, const std::optional<RacketHint>& hint) {
    if (background_.empty()) {
      background_ = image.clone();
      known_ = cv::Mat(height_, width_, CV_8U, cv::Scalar(0));
    }
    const Candidate learnt = MakeCandidate(learnt_.colour, learnt_.hue_deg);
    std::optional<RacketImageDetection> found;
    cv::Rect window;
    double area_min = 0.0, area_max = 0.0;
    if (hint) {
      const double reach = o_.roi_margin * hint->radius_px + hint->motion_px.norm() + 6.0;
      window = Clip(cv::Rect(static_cast<int>(hint->centre_px.x() - reach),
                             static_cast<int>(hint->centre_px.y() - reach),
                             static_cast<int>(2 * reach) + 1, static_cast<int>(2 * reach) + 1),
                    width_, height_);
      const double z_ratio = hint->radius_px / std::max(1.0, o_.rubber_semi_along_m * focal_px_);
      const double face = kPi * o_.rubber_semi_along_m * o_.rubber_semi_across_m * focal_px_ *
                          focal_px_ * z_ratio * z_ratio;
      const double blur = 2.0 * hint->radius_px * hint->motion_px.norm();
      area_min = 0.7 * o_.area_min_fraction * face;
      area_max = o_.area_max_fraction * (face + blur);
      found = SearchWindow(image, window, area_min, area_max, hint->motion_px, /*border_ok=*/false, learnt);
      if (found) found->roi = true;
    }
    // The learnt colour anywhere comes before the black side in the window: a racket that
    // jumped (a new pose, a lost track) would else be taken for its dark surroundings. The
    // other colours come last, while tracked: a player's blue shirt is no racket's black side.
    if (!found) found = SearchFullFrame(image, learnt, /*others=*/!hint);
    if (!found && hint && o_.dark_side) {
      found = SearchWindow(image, window, area_min, area_max, hint->motion_px, /*border_ok=*/false, learnt,
                           /*dark=*/true);
      if (found) found->roi = true;
    }
    // While tracked, another colour only once an established learnt one (confirmed
    // kEstablishedConfirmations times) has been away for colour_other_after_frames: a red rubber
    // turned away for a moment is no reason to take a blue shirt for the racket.
    const bool established = learnt_.confirmed_colour >= kEstablishedConfirmations;
    if (!found && hint && o_.learn_colour &&
        (!established || learnt_seen_ago_ >= o_.colour_other_after_frames)) {
      found = SearchFullFrame(image, learnt, /*others=*/true, /*learnt_too=*/false);
    }
    UpdateBackground(image, found, hint.has_value());
    return found;
  }

  bool Foreground(const cv::Mat& image, int x, int y) const override {
    if (background_.empty() || x < 0 || y < 0 || x >= width_ || y >= height_) return false;
    if (known_.at<uint8_t>(y, x) == 0) return true;
    const std::array<int, 3> p = At(image, x, y);
    const std::array<int, 3> q = At(background_, x, y);
    return MaxChannelDiff(p, q) > o_.foreground_diff;
  }

 private:
  // One colour the coarse pass and a window search look for: its hue turned to red.
  struct Candidate {
    int colour = 0;
    bool rotate = false;
    cv::Matx33f rotation = cv::Matx33f::eye();
    int hue = 0;  // degrees, 0..359
    // The coarse pass's test: a hexagonal (HSV) hue within `half` of this colour's.
    bool Coarse(int pixel_hue, int half) const { return Distance(pixel_hue) <= half; }
    int Distance(int pixel_hue) const {
      int d = pixel_hue - hue;
      d += d < -180 ? 360 : d > 180 ? -360 : 0;
      return std::abs(d);
    }
    bool operator()(const RedTest& red, std::array<int, 3> p) const {
      if (rotate) {
        const cv::Vec3f v = rotation * cv::Vec3f(static_cast<float>(p[0]), static_cast<float>(p[1]), static_cast<float>(p[2]));
        for (int k = 0; k < 3; ++k) p[static_cast<size_t>(k)] = static_cast<int>(std::clamp(v[k], 0.f, 255.f) + 0.5f);
      }
      return red(p[0], p[1], p[2]);
    }
  };

  // The threshold, and a looser one for the background: a rubber-coloured pixel is foreground
  // where the background is far from the rubber's colour, else where it differs by more than
  // foreground_diff (a static red thing of the scene). The first rule keeps a dark rubber over a
  // dark background whose exposure changed.
  void SetThresholds(const RacketDetectorOptions& o) {
    red_.half_width_x60 = static_cast<int>(std::lround(std::min(60.0, o.hue_half_width_deg)));
    red_.saturation_min = o.saturation_min;
    red_.value_min = o.value_min;
    reddish_.half_width_x60 = static_cast<int>(std::lround(std::min(60.0, 1.5 * o.hue_half_width_deg)));
    reddish_.saturation_min = o.saturation_min / 2;
    reddish_.value_min = o.value_min / 2;
    // The coarse pass's hue test on the raw pixel: HSV's hue and the angle a window is turned by
    // differ by up to about 8 degrees between the primaries.
    coarse_half_deg_ = static_cast<int>(std::lround(std::min(60.0, o.hue_half_width_deg))) + 10;
  }

  static Candidate MakeCandidate(int colour, double hue_deg) {
    Candidate c;
    c.colour = colour;
    c.rotate = std::abs(std::remainder(hue_deg, 360.0)) > 1.0;
    if (c.rotate) c.rotation = HueRotation(-hue_deg);
    c.hue = static_cast<int>(std::lround(std::fmod(std::fmod(hue_deg, 360.0) + 360.0, 360.0))) % 360;
    return c;
  }

  int misses_ = 0;  // frames in a row without a detection
  int learnt_seen_ago_ = 1 << 20;  // frames since a detection of the learnt colour
  static constexpr int kEstablishedConfirmations = 50;

  void SetPrior(double hue_deg) {
    prior_hue_deg_ = hue_deg;
    learnt_ = LearntRubberColour{};
    saturation_sum_ = 0.0;
    learnt_.colour = NearestRubberColour(hue_deg);
    learnt_.hue_deg = hue_deg;
  }

  double ClampHue(int colour, double hue_deg) const {
    const double nominal = RubberColourHue(colour);
    const double off = std::clamp(std::remainder(hue_deg - nominal, 360.0), -o_.colour_learn_max_deg, o_.colour_learn_max_deg);
    return std::remainder(nominal + off, 360.0);
  }

  double FaceArea(double z) const {
    return kPi * o_.rubber_semi_along_m * o_.rubber_semi_across_m * focal_px_ * focal_px_ / (z * z);
  }

  static std::array<int, 3> Bgr(const cv::Mat& m, int x, int y) {
    const uint8_t* p = m.ptr<uint8_t>(y) + 3 * x;
    return {p[0], p[1], p[2]};
  }

  // Saturated and bright enough to be a rubber of some colour (the coarse pass: 80 % of the
  // thresholds; the hue turn of a window changes S and V a little).
  bool Coloured(const std::array<int, 3>& p) const {
    const int hi = std::max({p[0], p[1], p[2]}), lo = std::min({p[0], p[1], p[2]});
    return 5 * hi >= 4 * red_.value_min && 5 * (hi - lo) * 255 >= 4 * red_.saturation_min * hi;
  }

  // HSV's hue of B, G, R in whole degrees, 0..359 (of a saturated pixel).
  static int HexHue(const std::array<int, 3>& p) {
    const int b = p[0], g = p[1], r = p[2];
    const int hi = std::max({b, g, r}), range = hi - std::min({b, g, r});
    if (range == 0) return 0;
    int h = hi == r ? 60 * (g - b) / range : hi == g ? 120 + 60 * (b - r) / range : 240 + 60 * (r - g) / range;
    return h < 0 ? h + 360 : h;
  }

  std::array<int, 3> At(const cv::Mat& m, int x, int y) const {
    return SampleBgr(m, bayer_ ? PixelFormat::kBayerRg8 : PixelFormat::kBgr8, x, y);
  }

  std::optional<RacketImageDetection> SearchFullFrame(const cv::Mat& image, const Candidate& learnt, bool others,
                                                      bool learnt_too = true) {
    // The learnt colour first, then (learning) the other allowed ones at their nominal hues.
    std::vector<Candidate> candidates;
    if (learnt_too) candidates.push_back(learnt);
    if (o_.learn_colour && others) {
      for (int c = 0; c < kRubberColours; ++c) {
        if (c != learnt.colour) candidates.push_back(MakeCandidate(c, RubberColourHue(c)));
      }
    }
    const int stride = bayer_ ? std::max(2, o_.coarse_stride & ~1) : std::max(1, o_.coarse_stride);
    const int gw = width_ / stride, gh = height_ / stride;
    std::vector<cv::Mat> grids(candidates.size());
    for (int gy = 0; gy < gh; ++gy) {
      const int y = gy * stride;
      const uint8_t* known = known_.ptr<uint8_t>(y);
      for (int gx = 0; gx < gw; ++gx) {
        const int x = gx * stride;
        const std::array<int, 3> p = bayer_ ? At(image, x, y) : Bgr(image, x, y);
        // Saturated and bright enough for any hue (the hue turn keeps the chroma's length
        // about), then foreground, then each colour in turn (unless the background there is of
        // that colour too and within foreground_diff: a static thing of the scene).
        if (!Coloured(p)) continue;
        const int hue = HexHue(p);
        // The colour nearest in hue (pink and red are 30 degrees apart).
        size_t c = candidates.size();
        int nearest = coarse_half_deg_ + 1;
        for (size_t k = 0; k < candidates.size(); ++k) {
          const int d = candidates[k].Distance(hue);
          if (d < nearest) {
            nearest = d;
            c = k;
          }
        }
        if (c == candidates.size()) continue;
        if (known[x] != 0) {
          const std::array<int, 3> q = bayer_ ? At(background_, x, y) : Bgr(background_, x, y);
          const bool moved = MaxChannelDiff(p, q) > o_.foreground_diff;
          if (!moved && Coloured(q) && candidates[c].Coarse(HexHue(q), coarse_half_deg_)) continue;
        }
        if (grids[c].empty()) grids[c] = cv::Mat(gh, gw, CV_8U, cv::Scalar(0));
        grids[c].at<uint8_t>(gy, gx) = 255;
      }
    }
    // The learnt colour when it is there; else the other colour's largest outline (a small blob
    // of one colour, the table's say, does not hide the racket of another).
    std::optional<RacketImageDetection> best;
    for (size_t c = 0; c < candidates.size(); ++c) {
      if (grids[c].empty()) continue;
      std::optional<RacketImageDetection> d = SearchGrid(image, grids[c], stride, candidates[c]);
      if (d && learnt_too && c == 0) return d;
      if (d && (!best || d->area_px > best->area_px)) best = std::move(d);
    }
    return best;
  }

  // The coarse grid's largest blobs, each searched in its window at full resolution.
  std::optional<RacketImageDetection> SearchGrid(const cv::Mat& image, cv::Mat& grid, int stride, const Candidate& candidate) {
    cv::dilate(grid, grid, cv::Mat());
    cv::Mat labels, stats, centroids;
    const int n = cv::connectedComponentsWithStats(grid, labels, stats, centroids, 8, CV_32S);
    const double area_min = o_.area_min_fraction * FaceArea(o_.far_m);
    const double area_max = o_.area_max_fraction * FaceArea(o_.near_m);
    // The largest few blobs, those of a plausible size first, strips left out: the blue table
    // (a blue rubber, after an exposure change or in the rows whose background is not known
    // yet) would else crowd the racket out. A far larger blob is still searched after them: the
    // racket may have merged with a reddened floor (warm white balance), the window's full
    // resolution separates them.
    std::vector<std::tuple<bool, int, int>> components;  // (oversize, -cells, label)
    for (int k = 1; k < n; ++k) {
      const int cells = stats.at<int>(k, cv::CC_STAT_AREA);
      const int w = stats.at<int>(k, cv::CC_STAT_WIDTH), h = stats.at<int>(k, cv::CC_STAT_HEIGHT);
      if (std::max(w, h) >= 8 * std::min(w, h)) continue;  // a strip of rows
      components.emplace_back(cells * stride * stride > 3.0 * area_max, -cells, k);
    }
    std::sort(components.begin(), components.end());
    // Four of a plausible size, and the largest far larger one.
    const auto first_oversize = std::find_if(components.begin(), components.end(), [](const auto& c) { return std::get<0>(c); });
    if (first_oversize != components.end() && first_oversize - components.begin() >= 4) {
      std::iter_swap(components.begin() + 4, first_oversize);
    }
    if (components.size() > 5) components.resize(5);
    std::optional<RacketImageDetection> best;
    for (const auto& [oversize, minus_cells, k] : components) {
      const int cells = -minus_cells;
      if (cells * stride * stride < 0.25 * area_min) continue;
      const int margin = 2 * stride + 6;
      const cv::Rect window =
          Clip(cv::Rect(stats.at<int>(k, cv::CC_STAT_LEFT) * stride - margin,
                        stats.at<int>(k, cv::CC_STAT_TOP) * stride - margin,
                        stats.at<int>(k, cv::CC_STAT_WIDTH) * stride + 2 * margin,
                        stats.at<int>(k, cv::CC_STAT_HEIGHT) * stride + 2 * margin),
               width_, height_);
      std::optional<RacketImageDetection> d = SearchWindow(
          image, window, area_min, area_max, Eigen::Vector2d::Zero(), /*border_ok=*/true, candidate);
      if (d && (!best || d->area_px > best->area_px)) best = std::move(d);
    }
    return best;
  }

  // Threshold, contour conditions, bucket fill, ellipse and edge points in one window.
  std::optional<RacketImageDetection> SearchWindow(const cv::Mat& image,
                                                   cv::Rect window,
                                                   double area_min,
                                                   double area_max,
                                                   const Eigen::Vector2d& motion_px,
                                                   bool border_ok,
                                                   const Candidate& candidate,
                                                   bool dark = false) {
    if (bayer_) window = EvenAligned(window, width_, height_);
    if (window.width < 8 || window.height < 8) return std::nullopt;
    // `raw` against the background; `colour`, the window with the rubber's hue turned to red.
    cv::Mat raw, back, colour;
    WindowBgr(image, bayer_, window, &raw);
    WindowBgr(background_, bayer_, window, &back);
    cv::Mat back_colour;  // the background, turned likewise
    if (candidate.rotate && !dark) {
      cv::transform(raw, colour, candidate.rotation);
      cv::transform(back, back_colour, candidate.rotation);
    } else {
      colour = raw;
      back_colour = back;
    }
    cv::Mat hsv;
    cv::cvtColor(colour, hsv, cv::COLOR_BGR2HSV);
    const int hh = static_cast<int>(std::lround(o_.hue_half_width_deg / 2.0));
    // The learnt colour, once its saturation is learnt: at least that less the margin.
    int sat_min = o_.saturation_min;
    if (!dark && candidate.colour == learnt_.colour && learnt_.saturation > 0.0 && o_.colour_saturation_margin > 0.0) {
      sat_min = std::max(sat_min, static_cast<int>(learnt_.saturation - o_.colour_saturation_margin));
    }
    cv::Mat mask(window.size(), CV_8U);
    for (int y = 0; y < window.height; ++y) {
      const uint8_t* h = hsv.ptr<uint8_t>(y);
      const uint8_t* c = raw.ptr<uint8_t>(y);
      const uint8_t* b = back.ptr<uint8_t>(y);
      const uint8_t* bc = back_colour.ptr<uint8_t>(y);
      const uint8_t* known = known_.ptr<uint8_t>(y + window.y) + window.x;
      uint8_t* m = mask.ptr<uint8_t>(y);
      for (int x = 0; x < window.width; ++x) {
        const int hue = h[3 * x], sat = h[3 * x + 1], val = h[3 * x + 2];
        bool on = dark ? val <= o_.dark_value_max && known[x] != 0
                       : (hue <= hh || hue >= 180 - hh) && sat >= sat_min && val >= o_.value_min;
        if (on && known[x] != 0 && (dark || reddish_(bc[3 * x], bc[3 * x + 1], bc[3 * x + 2]))) {
          on = MaxChannelDiff(c + 3 * x, b + 3 * x) > o_.foreground_diff;
        }
        m[x] = on ? 255 : 0;
      }
    }
    if (o_.morphology_px > 1) {
      const cv::Mat kernel =
          cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(o_.morphology_px, o_.morphology_px));
      cv::morphologyEx(mask, mask, cv::MORPH_OPEN, kernel);
      // The dark silhouette has no bucket fill: close the rows a background refresh took.
      if (dark) cv::morphologyEx(mask, mask, cv::MORPH_CLOSE, kernel);
    }
    std::vector<std::vector<cv::Point>> contours;
    cv::findContours(mask, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
    int chosen = -1;
    double chosen_area = 0.0;
    for (size_t k = 0; k < contours.size(); ++k) {
      const double area = cv::contourArea(contours[k]);
      if (area < area_min || area > area_max) continue;  // eq. (1)
      const cv::Rect box = cv::boundingRect(contours[k]);
      const double aspect = static_cast<double>(box.width) / box.height;
      if (aspect < o_.aspect_min || aspect > o_.aspect_max) continue;  // eq. (2)
      if (area / (static_cast<double>(box.width) * box.height) < o_.extent_min)
        continue;  // eq. (3)
      if (area > chosen_area) {
        chosen_area = area;
        chosen = static_cast<int>(k);
      }
    }
    if (chosen < 0) return std::nullopt;
    std::vector<cv::Point> outline = std::move(contours[static_cast<size_t>(chosen)]);
    cv::Rect box = cv::boundingRect(outline);
    const bool at_border = box.x == 0 || box.y == 0 || box.x + box.width == window.width ||
                           box.y + box.height == window.height;
    const bool image_border = window.x == 0 || window.y == 0 || window.x + window.width == width_ ||
                              window.y + window.height == height_;
    if (at_border && !border_ok && !image_border) return std::nullopt;  // the window cut it

    // The blob's own pixels.
    cv::Mat blob(window.size(), CV_8U, cv::Scalar(0));
    cv::drawContours(blob, std::vector<std::vector<cv::Point>>{outline}, 0, cv::Scalar(255),
                     cv::FILLED);
    blob &= mask;

    if (o_.bucket_fill && !dark) BucketFill(hsv, blob, chosen_area, &outline);
    box = cv::boundingRect(outline);
    const double area = cv::contourArea(outline);

    std::vector<cv::Point2f> points(outline.begin(), outline.end());
    const std::optional<Ellipse> ellipse = FitOutline(points, o_.fit);
    if (!ellipse) return std::nullopt;

    RacketImageDetection d;
    const Eigen::Vector2d offset(window.x, window.y);
    d.centre_px = ellipse->centre + offset;
    d.semi_major_px = std::max(ellipse->a, ellipse->b);
    d.semi_minor_px = std::min(ellipse->a, ellipse->b);
    d.angle_rad = ellipse->a >= ellipse->b ? ellipse->angle : ellipse->angle + kPi / 2.0;
    d.angle_rad = std::remainder(d.angle_rad, kPi);
    d.area_px = area;
    d.box = {box.x + window.x, box.y + window.y, box.width, box.height};
    d.contour.reserve(outline.size());
    for (const cv::Point& p : outline) d.contour.emplace_back(p.x + window.x, p.y + window.y);
    d.overlap = OverlapDegree(d.contour, d.centre_px, ellipse->a, ellipse->b, ellipse->angle,
                              &d.feature_points);
    if (o_.compare_fits) {
      for (const EllipseFit fit : {EllipseFit::kLs, EllipseFit::kAms, EllipseFit::kDirect}) {
        const std::optional<Ellipse> e = fit == o_.fit ? ellipse : FitOutline(points, fit);
        d.overlaps[static_cast<size_t>(fit)] =
            e ? OverlapDegree(d.contour, e->centre + offset, e->a, e->b, e->angle) : 0.0;
      }
    }
    d.dark = dark;
    d.colour = candidate.colour;
    d.hue_deg = MeanHue(raw, blob);
    if (!dark) {
      CountingMedian<256> saturation;
      for (int y = 0; y < hsv.rows; ++y) {
        const uint8_t* h = hsv.ptr<uint8_t>(y);
        const uint8_t* b = blob.ptr<uint8_t>(y);
        for (int x = 0; x < hsv.cols; x += 2) {
          if (b[x] != 0) saturation.Add(h[3 * x + 1]);
        }
      }
      d.saturation = saturation.Key();
    }
    EdgePoints(colour, blob, outline, *ellipse, motion_px, offset, dark, &d.edge_points);
    // A blob without an edge to fit is no racket (a fragment of the blue table after an exposure
    // change, for a blue rubber): the search goes on.
    if (static_cast<int>(d.edge_points.size()) < o_.min_edge_points) return std::nullopt;
    return d;
  }

  // Eqs. (4)-(6): flood fill from the blob's median colour (hue rotated by 90 so red is
  // contiguous); replaces the outline unless the fill leaked.
  void BucketFill(const cv::Mat& hsv,
                  const cv::Mat& blob,
                  double blob_area,
                  std::vector<cv::Point>* outline) {
    cv::Mat rotated = hsv.clone();
    CountingMedian<256> hue, sat, val;
    cv::Point seed(-1, -1);
    double seed_d2 = 1e18;
    const cv::Moments m = cv::moments(blob, true);
    if (m.m00 <= 0) return;
    const double cx = m.m10 / m.m00, cy = m.m01 / m.m00;
    for (int y = 0; y < rotated.rows; ++y) {
      uint8_t* p = rotated.ptr<uint8_t>(y);
      const uint8_t* b = blob.ptr<uint8_t>(y);
      for (int x = 0; x < rotated.cols; ++x) {
        p[3 * x] = static_cast<uint8_t>((p[3 * x] + 90) % 180);
        if (b[x] == 0) continue;
        hue.Add(p[3 * x]);
        sat.Add(p[3 * x + 1]);
        val.Add(p[3 * x + 2]);
        const double d2 = (x - cx) * (x - cx) + (y - cy) * (y - cy);
        if (d2 < seed_d2) {
          seed_d2 = d2;
          seed = {x, y};
        }
      }
    }
    if (seed.x < 0) return;
    uint8_t* s = rotated.ptr<uint8_t>(seed.y) + 3 * seed.x;
    s[0] = static_cast<uint8_t>(hue.Key());
    s[1] = static_cast<uint8_t>(sat.Key());
    s[2] = static_cast<uint8_t>(val.Key());
    cv::Mat fill(rotated.rows + 2, rotated.cols + 2, CV_8U, cv::Scalar(0));
    const int flags = 4 | cv::FLOODFILL_FIXED_RANGE | cv::FLOODFILL_MASK_ONLY | (255 << 8);
    cv::floodFill(rotated, fill, seed, cv::Scalar(), nullptr,
                  cv::Scalar(o_.fill_hue, o_.fill_saturation, o_.fill_value),
                  cv::Scalar(o_.fill_hue, o_.fill_saturation, o_.fill_value), flags);
    cv::Mat region = fill(cv::Rect(1, 1, rotated.cols, rotated.rows));
    if (o_.morphology_px > 1) {
      cv::morphologyEx(region, region, cv::MORPH_OPEN,
                       cv::getStructuringElement(cv::MORPH_ELLIPSE,
                                                 cv::Size(o_.morphology_px, o_.morphology_px)));
    }
    std::vector<std::vector<cv::Point>> contours;
    cv::findContours(region, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
    size_t best = contours.size();
    double best_area = 0.0;
    for (size_t k = 0; k < contours.size(); ++k) {
      const double a = cv::contourArea(contours[k]);
      if (a > best_area) {
        best_area = a;
        best = k;
      }
    }
    if (best == contours.size()) return;
    // A fill that leaked into a neighbour of similar colour, or lost most of the blob: keep the
    // threshold's outline.
    if (best_area > 1.6 * blob_area || best_area < 0.6 * blob_area) return;
    *outline = std::move(contours[best]);
  }

  // Sub-pixel outline points along the ellipse's normals (see the header).
  void EdgePoints(const cv::Mat& colour,
                  const cv::Mat& blob,
                  const std::vector<cv::Point>& outline,
                  const Ellipse& e,
                  const Eigen::Vector2d& motion_px,
                  const Eigen::Vector2d& offset,
                  bool dark,
                  std::vector<Eigen::Vector2d>* out) const {
    cv::Mat redness(colour.size(), CV_32F);
    // The inside's median by counting integer keys: 2R - G - B + 510 for redness (half steps of
    // -255 .. 255), 765 - B - G - R for darkness (so that the order is the values').
    CountingMedian<1021> inside;
    for (int y = 0; y < colour.rows; ++y) {
      const uint8_t* c = colour.ptr<uint8_t>(y);
      const uint8_t* b = blob.ptr<uint8_t>(y);
      float* r = redness.ptr<float>(y);
      for (int x = 0; x < colour.cols; ++x) {
        // Redness, or darkness for the black side: both linear in the mix with the outside.
        r[x] = dark ? -(static_cast<float>(c[3 * x]) + c[3 * x + 1] + c[3 * x + 2]) / 3.f
                    : static_cast<float>(c[3 * x + 2]) - 0.5f * (c[3 * x] + c[3 * x + 1]);
        if (b[x] != 0) {
          inside.Add(dark ? 765 - c[3 * x] - c[3 * x + 1] - c[3 * x + 2]
                          : 2 * c[3 * x + 2] - c[3 * x] - c[3 * x + 1] + 510);
        }
      }
    }
    const int key = inside.Key();
    const double inner = inside.empty() ? 0.0
                         : dark         ? -static_cast<float>(765 - key) / 3.f
                                        : static_cast<float>(key - 510) / 2.f;
    const double ca = std::cos(e.angle), sa = std::sin(e.angle);
    const double minor = std::min(e.a, e.b);
    const size_t step =
        std::max<size_t>(1, outline.size() / static_cast<size_t>(std::max(1, o_.max_edge_points)));
    constexpr double kStep = 0.5;
    std::vector<float> profile;
    for (size_t k = 0; k < outline.size(); k += step) {
      const Eigen::Vector2d p(outline[k].x, outline[k].y);
      // Outward normal of the ellipse at p's elliptic angle.
      const Eigen::Vector2d q = p - e.centre;
      const double u = q.x() * ca + q.y() * sa, v = -q.x() * sa + q.y() * ca;
      Eigen::Vector2d g_local(u / (e.a * e.a), v / (e.b * e.b));
      if (g_local.squaredNorm() < 1e-12) continue;
      g_local.normalize();
      const Eigen::Vector2d d(g_local.x() * ca - g_local.y() * sa,
                              g_local.x() * sa + g_local.y() * ca);
      const double reach = o_.edge_profile_px + std::abs(motion_px.dot(d));
      const double out_len = reach, in_len = std::min(reach, 0.6 * minor);
      const int n_in = static_cast<int>(in_len / kStep), n_out = static_cast<int>(out_len / kStep);
      const Eigen::Vector2d a = p - n_in * kStep * d, z = p + n_out * kStep * d;
      if (std::min({a.x(), a.y(), z.x(), z.y()}) < 0.0 ||
          std::max(a.x(), z.x()) > colour.cols - 2.0 ||
          std::max(a.y(), z.y()) > colour.rows - 2.0) {
        continue;
      }
      profile.clear();
      for (int i = -n_in; i <= n_out; ++i) {
        const Eigen::Vector2d s = p + i * kStep * d;
        profile.push_back(Bilinear(redness, s.x(), s.y()));
      }
      const double outer = 0.5 * (profile[profile.size() - 1] + profile[profile.size() - 2]);
      if (inner - outer < (dark ? 12.0 : 30.0)) continue;
      const double level = 0.5 * (inner + outer);
      double best_t = 1e9;
      for (size_t i = 0; i + 1 < profile.size(); ++i) {
        if (profile[i] >= level && profile[i + 1] < level) {
          const double t = (static_cast<double>(i) - n_in +
                            (profile[i] - level) / (profile[i] - profile[i + 1])) *
                           kStep;
          if (std::abs(t) < std::abs(best_t)) best_t = t;
        }
      }
      if (std::abs(best_t) > reach) continue;
      out->push_back(p + best_t * d + offset);
    }
  }

  void UpdateBackground(const cv::Mat& image, const std::optional<RacketImageDetection>& found, bool tracked) {
    cv::Rect keep;
    if (found) {
      const Eigen::Vector2d centre = found->centre_px;
      static_frames_ = (centre - last_centre_).norm() <= 2.0 && !tracked ? static_frames_ + 1 : 0;
      last_centre_ = centre;
    } else {
      static_frames_ = 0;
    }
    if (found && static_frames_ < o_.static_learn_frames) {
      const int grow = std::max(found->box[2], found->box[3]);  // the handle and the hand too
      keep = Clip(cv::Rect(found->box[0] - grow, found->box[1] - grow, found->box[2] + 2 * grow,
                           found->box[3] + 2 * grow),
                  width_, height_);
    }
    const int slices = std::max(1, o_.background_slices);
    const int rows_per = bayer_ ? 2 : 1;
    for (int y = phase_ * rows_per; y < height_; y += slices * rows_per) {
      for (int r = y; r < std::min(height_, y + rows_per); ++r) {
        const uint8_t* src = image.ptr<uint8_t>(r);
        uint8_t* dst = background_.ptr<uint8_t>(r);
        uint8_t* known = known_.ptr<uint8_t>(r);
        const int channels = bayer_ ? 1 : 3;
        const bool row_kept = r >= keep.y && r < keep.y + keep.height;
        if (!row_kept) {
          std::copy(src, src + width_ * channels, dst);
          std::fill(known, known + width_, uint8_t{255});
          continue;
        }
        std::copy(src, src + keep.x * channels, dst);
        std::fill(known, known + keep.x, uint8_t{255});
        const int right = keep.x + keep.width;
        std::copy(src + right * channels, src + width_ * channels, dst + right * channels);
        std::fill(known + right, known + width_, uint8_t{255});
      }
    }
    phase_ = (phase_ + 1) % slices;
  }

  RacketDetectorOptions o_;
  bool bayer_;
  double prior_hue_deg_ = 0.0;  // rubber_hue_deg
  LearntRubberColour learnt_;
  double saturation_sum_ = 0.0;
  int width_, height_;
  double focal_px_;
  RedTest red_, reddish_;
  int coarse_half_deg_ = 30;
  cv::Mat background_, known_;
  int phase_ = 0;
  int static_frames_ = 0;
  Eigen::Vector2d last_centre_ = Eigen::Vector2d::Constant(-1e9);
};

}  // namespace

Result<std::unique_ptr<RacketDetector>> RacketDetector::Create(const RacketDetectorOptions& options,
                                                               PixelFormat format,
                                                               int width,
                                                               int height,
                                                               double focal_px) {
  TTV_RETURN_IF_ERROR(options.Check());
  if (format == PixelFormat::kMono8) {
    return Status::Invalid(
        "racket detection needs colour: pixel_format mono8 is not supported (use bgr8 or "
        "bayer_rg8)");
  }
  if (width < 16 || height < 16)
    return Status::Invalid(StrCat("image ", width, "x", height, " is too small"));
  if (!(focal_px > 0.0)) return Status::Invalid("focal length must be positive");
  return std::unique_ptr<RacketDetector>(
      new RacketDetectorImpl(options, format, width, height, focal_px));
}

double OverlapDegree(const std::vector<Eigen::Vector2f>& contour,
                     const Eigen::Vector2d& centre,
                     double semi_a,
                     double semi_b,
                     double angle_rad,
                     std::vector<Eigen::Vector2d>* common) {
  if (contour.empty()) return 0.0;
  int x0 = INT32_MAX, y0 = INT32_MAX, x1 = INT32_MIN, y1 = INT32_MIN;
  for (const Eigen::Vector2f& p : contour) {
    x0 = std::min(x0, static_cast<int>(p.x()));
    y0 = std::min(y0, static_cast<int>(p.y()));
    x1 = std::max(x1, static_cast<int>(p.x()));
    y1 = std::max(y1, static_cast<int>(p.y()));
  }
  const int margin = 4;
  cv::Mat edge(y1 - y0 + 1 + 2 * margin, x1 - x0 + 1 + 2 * margin, CV_8U, cv::Scalar(0));
  for (const Eigen::Vector2f& p : contour) {
    edge.at<uint8_t>(static_cast<int>(p.y()) - y0 + margin, static_cast<int>(p.x()) - x0 + margin) =
        255;
  }
  cv::Mat drawn(edge.size(), CV_8U, cv::Scalar(0));
  const cv::RotatedRect r(
      cv::Point2f(static_cast<float>(centre.x() - x0 + margin),
                  static_cast<float>(centre.y() - y0 + margin)),
      cv::Size2f(static_cast<float>(2 * semi_a), static_cast<float>(2 * semi_b)),
      static_cast<float>(angle_rad * 180.0 / kPi));
  cv::ellipse(drawn, r, cv::Scalar(255), 1, cv::LINE_8);
  const int n_edge = cv::countNonZero(edge);
  cv::Mat both = edge & drawn;
  if (common != nullptr) {
    common->clear();
    for (int y = 0; y < both.rows; ++y) {
      const uint8_t* b = both.ptr<uint8_t>(y);
      for (int x = 0; x < both.cols; ++x) {
        if (b[x] != 0) common->emplace_back(x + x0 - margin, y + y0 - margin);
      }
    }
  }
  return n_edge > 0 ? static_cast<double>(cv::countNonZero(both)) / n_edge : 0.0;
}

std::array<int, 3> SampleBgr(const cv::Mat& image, PixelFormat format, int x, int y) {
  if (format == PixelFormat::kBayerRg8) {
    x &= ~1;
    y &= ~1;
    const uint8_t* r0 = image.ptr<uint8_t>(y) + x;
    const uint8_t* r1 = image.ptr<uint8_t>(y + 1) + x;
    return {r1[1], (r0[1] + r1[0] + 1) >> 1, r0[0]};
  }
  if (format == PixelFormat::kMono8) {
    const int v = image.ptr<uint8_t>(y)[x];
    return {v, v, v};
  }
  const uint8_t* p = image.ptr<uint8_t>(y) + 3 * x;
  return {p[0], p[1], p[2]};
}

}  // namespace ttv::racket
