#include "ball/motion_detector.h"

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "core/logging.h"

namespace ttv::ball {
namespace {

class MotionDetectorImpl final : public BallDetector {
 public:
  MotionDetectorImpl(const BallDetectorOptions& options, PixelFormat format, int width, int height,
                     double frame_rate_hz)
      : options_(options),
        format_(format),
        width_(width),
        height_(height),
        cell_(format == PixelFormat::kBayerRg8 ? 2 : 1),
        frame_rate_hz_(frame_rate_hz > 0.0 ? frame_rate_hz : 25.0),
        stride_(std::max(1, static_cast<int>(std::lround(frame_rate_hz_ / 50.0)))),
        tracker_(TrackerOptions(options), width),
        luma_(static_cast<size_t>(2 * stride_ + 1)),
        colour_(static_cast<size_t>(stride_)) {}

  Status SetOptions(const BallDetectorOptions& options) override {
    TTV_RETURN_IF_ERROR(options.Check());
    options_ = options;
    tracker_.SetOptions(TrackerOptions(options));
    return Status::Ok();
  }

  bool last_used_roi() const override { return false; }
  std::vector<std::pair<int, BallCandidate>> revisions() const override { return revisions_; }

  LearntAppearance learnt() const override { return tracker_.learnt(); }

  std::vector<BallCandidate> Detect(const cv::Mat& image,
                                    const std::optional<DetectionHint>& /*hint*/) override {
    TTV_CHECK(image.cols == width_ && image.rows == height_ &&
              image.type() == (format_ == PixelFormat::kBgr8 ? CV_8UC3 : CV_8UC1))
        << "image " << image.cols << "x" << image.rows << " type " << image.type()
        << " does not match the detector's";
    // luma_[0] is this frame, luma_[j] the one j frames back; colour_[j - 1] likewise.
    std::rotate(luma_.rbegin(), luma_.rbegin() + 1, luma_.rend());
    Luma(image, &luma_[0]);
    const uint64_t frame = frame_++;
    revisions_.clear();
    const bool colour = format_ != PixelFormat::kMono8;
    auto remember = [&] {
      if (!colour) return;
      std::rotate(colour_.rbegin(), colour_.rbegin() + 1, colour_.rend());
      image.copyTo(colour_[0]);
    };
    if (luma_.back().empty()) {
      remember();
      return {};
    }
    const std::vector<MotionBlob> blobs = FindBlobs(image);
    remember();
    const std::vector<TrackedBlob> tracked = tracker_.Update(frame, blobs);
    revisions_.clear();
    for (const BallRevision& r : tracker_.revisions()) {
      revisions_.emplace_back(static_cast<int>(frame - r.frame), ToCandidate(r.ball));
    }
    std::vector<BallCandidate> out;
    for (const TrackedBlob& t : tracked) {
      if (t.track_id == 0 || (!t.is_ball && t.confidence < options_.min_score)) continue;
      if (out.size() >= static_cast<size_t>(options_.max_candidates)) break;
      out.push_back(ToCandidate(t));
    }
    return out;
  }

 private:
  // The 2D track's colour prior (none for mono cameras) and size range, from the detector's.
  ImageTrackerOptions TrackerOptions(const BallDetectorOptions& options) const {
    ImageTrackerOptions o;
    o.colour = format_ == PixelFormat::kMono8           ? ImageTrackerOptions::Colour::kAny
               : options.colour == BallColour::kWhite ? ImageTrackerOptions::Colour::kWhite
                                                      : ImageTrackerOptions::Colour::kOrange;
    o.min_width_px = std::max(1.5, 1.25 * options.min_radius_px);
    o.max_width_px = 2.0 * options.max_radius_px * 1.2;
    o.frame_rate_hz = frame_rate_hz_;
    return o;
  }

  // Full-resolution pixel coordinates of a luma pixel's centre.
  Eigen::Vector2d ToImage(const Eigen::Vector2d& p) const {
    return cell_ == 1 ? p : Eigen::Vector2d(2.0 * p.x() + 0.5, 2.0 * p.y() + 0.5);
  }

  // The motion signal: luma, or for an orange ball on a colour camera its red channel (an
  // orange ball is far brighter in red than a blue or green table and floor, and not much
  // brighter in luma).
  void Luma(const cv::Mat& image, cv::Mat* luma) const {
    const bool red = options_.colour == BallColour::kOrange;
    switch (format_) {
      case PixelFormat::kBgr8:
        if (red) {
          cv::extractChannel(image, *luma, 2);
        } else {
          cv::cvtColor(image, *luma, cv::COLOR_BGR2GRAY);
        }
        break;
      case PixelFormat::kMono8: image.copyTo(*luma); break;
      case PixelFormat::kBayerRg8: {
        luma->create(height_ / 2, width_ / 2, CV_8U);
        for (int y = 0; y < luma->rows; ++y) {
          const uint8_t* r0 = image.ptr<uint8_t>(2 * y);
          const uint8_t* r1 = image.ptr<uint8_t>(2 * y + 1);
          uint8_t* o = luma->ptr<uint8_t>(y);
          for (int x = 0; x < luma->cols; ++x) {
            // R G / G B: Y = 0.299 R + 0.587 G + 0.114 B, G the mean of the two.
            const int r = r0[2 * x], g = r0[2 * x + 1] + r1[2 * x], b = r1[2 * x + 1];
            o[x] = red ? static_cast<uint8_t>(r) : static_cast<uint8_t>((306 * r + 300 * g + 117 * b + 512) >> 10);
          }
        }
        break;
      }
    }
  }

  // B, G, R at luma pixel (x, y).
  void Colour(const cv::Mat& image, int x, int y, double* b, double* g, double* r) const {
    if (format_ == PixelFormat::kBgr8) {
      const uint8_t* p = image.ptr<uint8_t>(y) + 3 * x;
      *b = p[0], *g = p[1], *r = p[2];
    } else {
      const uint8_t* r0 = image.ptr<uint8_t>(2 * y) + 2 * x;
      const uint8_t* r1 = image.ptr<uint8_t>(2 * y + 1) + 2 * x;
      *r = r0[0], *g = 0.5 * (r0[1] + r1[0]), *b = r1[1];
    }
  }

  std::vector<MotionBlob> FindBlobs(const cv::Mat& image) {
    cv::Mat d1, d2;
    const size_t stride = static_cast<size_t>(stride_);
    cv::subtract(luma_[0], luma_[stride], d1);  // saturating: brighter than before, else 0
    cv::subtract(luma_[0], luma_[2 * stride], d2);
    const cv::Mat& before = colour_.empty() ? image : colour_.back();  // k frames back
    cv::min(d1, d2, moved_);
    const LearntAppearance& l = tracker_.learnt();
    const double threshold =
        std::max(options_.motion_min_contrast, l.samples >= 8 ? 0.25 * l.contrast : 0.0);
    cv::threshold(moved_, mask_, threshold, 255, cv::THRESH_BINARY);
    cv::Mat labels, stats, centroids;
    const int n = cv::connectedComponentsWithStats(mask_, labels, stats, centroids, 8, CV_32S);
    const double s = cell_;
    const int max_extent = static_cast<int>(std::ceil(1.5 * (options_.max_radius_px * 2.0 + 100.0) / s));
    const int min_area = std::max(2, static_cast<int>(std::floor(0.5 * options_.min_radius_px *
                                                                 options_.min_radius_px / (s * s))));
    std::vector<MotionBlob> blobs;
    const bool colour = format_ != PixelFormat::kMono8;
    for (int k = 1; k < n; ++k) {
      const int area = stats.at<int>(k, cv::CC_STAT_AREA);
      const int bw = stats.at<int>(k, cv::CC_STAT_WIDTH), bh = stats.at<int>(k, cv::CC_STAT_HEIGHT);
      if (area < min_area || bw > max_extent || bh > max_extent) continue;
      const int x0 = stats.at<int>(k, cv::CC_STAT_LEFT), y0 = stats.at<int>(k, cv::CC_STAT_TOP);
      double sw = 0, sx = 0, sy = 0, sxx = 0, syy = 0, sxy = 0, peak = 0, sl = 0, sb = 0, sg = 0, sr = 0;
      double pb = 0, pg = 0, pr = 0;
      for (int y = y0; y < y0 + bh; ++y) {
        const int* lab = labels.ptr<int>(y);
        const uint8_t* m = moved_.ptr<uint8_t>(y);
        const uint8_t* lum = luma_[0].ptr<uint8_t>(y);
        for (int x = x0; x < x0 + bw; ++x) {
          if (lab[x] != k) continue;
          const double w = m[x] - 0.5 * threshold;
          const double dx = x - x0, dy = y - y0;
          sw += w, sx += w * dx, sy += w * dy;
          sxx += w * dx * dx, syy += w * dy * dy, sxy += w * dx * dy;
          peak = std::max(peak, static_cast<double>(m[x]));
          sl += w * lum[x];
          if (colour) {
            double b, g, r;
            Colour(image, x, y, &b, &g, &r);
            sb += w * b, sg += w * g, sr += w * r;
            Colour(before, x, y, &b, &g, &r);
            pb += w * b, pg += w * g, pr += w * r;
          }
        }
      }
      if (sw <= 0.0) continue;
      const double mx = sx / sw, my = sy / sw;
      Eigen::Matrix2d cov;
      cov << sxx / sw - mx * mx, sxy / sw - mx * my, sxy / sw - mx * my, syy / sw - my * my;
      const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(cov);
      const double along = std::max(0.0, eig.eigenvalues()(1)), across = std::max(0.0, eig.eigenvalues()(0));
      MotionBlob b;
      b.centre = ToImage(Eigen::Vector2d(x0 + mx, y0 + my));
      b.axis = eig.eigenvectors().col(1).normalized();
      b.width_px = 4.0 * std::sqrt(across) * s;  // a disk of diameter d has variance d^2 / 16
      const double swept = std::sqrt(std::max(0.0, 12.0 * (along - across))) * s;
      b.length_px = swept + b.width_px;
      b.contrast = peak;
      b.luma = sl / sw;
      if (colour) {
        const double y = 0.299 * sr / sw + 0.587 * sg / sw + 0.114 * sb / sw;
        b.luma = y;  // the motion signal may be the red channel
        b.cb = 0.564 * (sb / sw - y);
        b.cr = 0.713 * (sr / sw - y);
        const double py = 0.299 * pr / sw + 0.587 * pg / sw + 0.114 * pb / sw;
        b.background_cb = 0.564 * (pb / sw - py);
        b.background_cr = 0.713 * (pr / sw - py);
      }
      b.area_px = static_cast<int>(area * s * s);
      const double capsule = swept * b.width_px + M_PI * 0.25 * b.width_px * b.width_px;
      b.fill = capsule > 0.0 ? std::min(1.0, b.area_px / capsule) : 0.0;
      blobs.push_back(b);
    }
    return blobs;
  }

  BallCandidate ToCandidate(const TrackedBlob& t) const {
    const MotionBlob& b = t.blob;
    BallCandidate c;
    c.midpoint_px = b.centre;
    c.centre_px = b.centre;
    c.radius_px = 0.5 * b.width_px;
    c.semi_major_px = 0.5 * b.length_px;
    c.semi_minor_px = c.radius_px;
    c.area_px = b.area_px;
    c.colour = b.contrast;
    c.score = t.confidence;
    c.track_id = t.track_id;
    c.velocity_px_per_frame = t.velocity_px;
    c.is_ball = t.is_ball;
    c.direction = b.axis;
    if (t.velocity_px.norm() > 0.5) {
      c.direction = b.axis.dot(t.velocity_px) >= 0.0 ? b.axis : Eigen::Vector2d(-b.axis);
      if (options_.shadow_correction) {
        c.half_length_px = 0.5 * (b.length_px - b.width_px);
        c.centre_px = b.centre + c.half_length_px * c.direction;
        c.shadow_corrected = true;
      }
    }
    return c;
  }

  BallDetectorOptions options_;
  PixelFormat format_;
  int width_, height_;
  int cell_;  // luma pixel size in image pixels: 2 for a Bayer mosaic
  double frame_rate_hz_;
  int stride_;  // k: the difference is taken against the frames k and 2k back
  ImageTracker tracker_;
  std::vector<cv::Mat> luma_;    // this frame and the 2k before it, newest first
  std::vector<cv::Mat> colour_;  // the last k colour images (BGR or Bayer), newest first: the
                                 // background's chroma under a blob, k frames back
  cv::Mat moved_, mask_;
  uint64_t frame_ = 0;
  std::vector<std::pair<int, BallCandidate>> revisions_;
};

}  // namespace

std::unique_ptr<BallDetector> CreateMotionDetector(const BallDetectorOptions& options,
                                                   PixelFormat format, int width, int height,
                                                   double frame_rate_hz) {
  return std::make_unique<MotionDetectorImpl>(options, format, width, height, frame_rate_hz);
}

}  // namespace ttv::ball
