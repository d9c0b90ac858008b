#include "sim/renderer.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <memory>
#include <mutex>
#include <opencv2/aruco/charuco.hpp>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <cstring>
#if defined(__SSE2__)
#include <emmintrin.h>  // every x86-64 has SSE2
#endif
#include <random>

#include "core/ball_physics.h"
#include "sim/racket_look.h"

namespace ttv::sim {
namespace {

constexpr size_t kNoiseField = 256 * 1024;  // bytes of precomputed Gaussian noise
constexpr float kInf = std::numeric_limits<float>::infinity();
using Vec3 = Eigen::Vector3d;
using Rays = std::vector<Eigen::Vector3f>;

// Deterministic value noise in [-1, 1] for texturing (no flat colours anywhere).
float Hash(int x, int y, int z = 0) {
  uint32_t h = static_cast<uint32_t>(x) * 374761393u + static_cast<uint32_t>(y) * 668265263u +
               static_cast<uint32_t>(z) * 2246822519u;
  h = (h ^ (h >> 13)) * 1274126177u;
  return static_cast<float>((h ^ (h >> 16)) & 0xffff) / 32767.5f - 1.0f;
}
float SmoothNoise(double x, double y, int octave_seed = 0) {
  const int ix = static_cast<int>(std::floor(x)), iy = static_cast<int>(std::floor(y));
  const double fx = x - ix, fy = y - iy;
  const double sx = fx * fx * (3 - 2 * fx), sy = fy * fy * (3 - 2 * fy);
  const double a = Hash(ix, iy, octave_seed), b = Hash(ix + 1, iy, octave_seed);
  const double c = Hash(ix, iy + 1, octave_seed), d = Hash(ix + 1, iy + 1, octave_seed);
  return static_cast<float>((a + (b - a) * sx) + ((c + (d - c) * sx) - (a + (b - a) * sx)) * sy);
}

const Vec3 kLight = Vec3(0.25, 0.1, 1.0).normalized();  // overhead lights, slightly to +x

// Ray-plane: distance along d to the plane through p with normal n, or inf.
double RayPlane(const Vec3& o, const Vec3& d, const Vec3& p, const Vec3& n) {
  const double denom = d.dot(n);
  if (std::abs(denom) < 1e-12) return kInf;
  const double t = (p - o).dot(n) / denom;
  return t > 1e-6 ? t : kInf;
}

double RaySphere(const Vec3& o, const Vec3& d, const Vec3& c, double r) {
  const Vec3 oc = o - c;
  const double b = oc.dot(d);
  const double disc = b * b - (oc.squaredNorm() - r * r);
  if (disc < 0.0) return kInf;
  const double t = -b - std::sqrt(disc);
  return t > 1e-6 ? t : kInf;
}

// Ray-capsule (segment a-b, radius r): nearest hit distance, or inf.
double RayCapsule(const Vec3& o, const Vec3& d, const Vec3& a, const Vec3& b, double r) {
  const Vec3 ba = b - a, oa = o - a;
  const double baba = ba.dot(ba), bard = ba.dot(d), baoa = ba.dot(oa), rdoa = d.dot(oa),
               oaoa = oa.dot(oa);
  if (baba < 1e-12) return RaySphere(o, d, a, r);
  const double qa = baba - bard * bard;
  const double qb = baba * rdoa - baoa * bard;
  const double qc = baba * oaoa - baoa * baoa - r * r * baba;
  const double h = qb * qb - qa * qc;
  if (h >= 0.0 && qa > 1e-12) {
    const double t = (-qb - std::sqrt(h)) / qa;
    const double y = baoa + t * bard;
    if (y > 0.0 && y < baba && t > 1e-6) return t;
  }
  return std::min(RaySphere(o, d, a, r), RaySphere(o, d, b, r));
}

// The axis-aligned box [lo, hi]: nearest hit distance and the face normal.
double RayBox(const Vec3& o, const Vec3& d, const Vec3& lo, const Vec3& hi, Vec3* normal) {
  double t0 = -kInf, t1 = kInf;
  int axis = 0;
  for (int k = 0; k < 3; ++k) {
    if (std::abs(d[k]) < 1e-12) {
      if (o[k] < lo[k] || o[k] > hi[k]) return kInf;
      continue;
    }
    double a = (lo[k] - o[k]) / d[k], b = (hi[k] - o[k]) / d[k];
    if (a > b) std::swap(a, b);
    if (a > t0) {
      t0 = a;
      axis = k;
    }
    t1 = std::min(t1, b);
  }
  if (t0 > t1 || t0 < 1e-6) return kInf;
  *normal = Vec3::Zero();
  (*normal)[axis] = d[axis] > 0 ? -1.0 : 1.0;
  return t0;
}

struct Distractor {
  Vec3 lo, hi;
  Eigen::Vector3f bgr;
};
const Distractor kDistractors[] = {
    {{-0.45, 1.35, -0.76}, {-0.05, 1.75, -0.42}, {20.f, 110.f, 235.f}},  // orange ball basket
    {{1.7, -1.75, -0.76}, {2.15, -1.3, -0.25}, {30.f, 25.f, 175.f}},      // red chair
};

Eigen::Vector3f Lit(const Eigen::Vector3f& bgr, const Vec3& normal, double ambient = 0.45) {
  const double diffuse = std::max(0.0, normal.dot(kLight));
  return bgr * static_cast<float>(ambient + (1.0 - ambient) * diffuse);
}

// The static scene along one ray: colour and distance.
Eigen::Vector3f StaticColour(const Vec3& o, const Vec3& d, bool distractors, float* depth) {
  const double half_l = 0.5 * kTableLength, half_w = 0.5 * kTableWidth;
  double best = kInf;
  Eigen::Vector3f colour(16.f, 15.f, 17.f);
  // Table top.
  const double t_table = RayPlane(o, d, Vec3::Zero(), Vec3::UnitZ());
  if (t_table < best) {
    const Vec3 p = o + t_table * d;
    if (std::abs(p.x()) <= half_l && std::abs(p.y()) <= half_w && d.z() < 0) {
      best = t_table;
      const bool line = std::abs(p.x()) > half_l - 0.02 || std::abs(p.y()) > half_w - 0.02 ||
                        std::abs(p.y()) < 0.0015;
      const float grain = 6.f * SmoothNoise(p.x() * 40, p.y() * 40) + 3.f * Hash(int(p.x() * 900), int(p.y() * 900));
      const float spot = static_cast<float>(1.0 - 0.12 * (p.x() * p.x() + p.y() * p.y()));
      colour = line ? Eigen::Vector3f(222.f, 224.f, 226.f) : Eigen::Vector3f(112.f, 62.f, 28.f);
      colour = (colour + Eigen::Vector3f::Constant(grain)) * spot;
    }
  }
  // Net (with mesh holes, so what is behind shows through).
  const double t_net = RayPlane(o, d, Vec3::Zero(), Vec3::UnitX());
  if (t_net < best) {
    const Vec3 p = o + t_net * d;
    if (std::abs(p.y()) <= half_w + kNetOverhang && p.z() >= 0.0 && p.z() <= kNetHeight) {
      const bool band = p.z() > kNetHeight - 0.015;
      const double gy = std::fmod(std::abs(p.y()) / 0.012, 1.0), gz = std::fmod(p.z() / 0.012, 1.0);
      const bool hole = !band && gy > 0.25 && gz > 0.25;
      if (!hole) {
        best = t_net;
        colour = band ? Eigen::Vector3f(215.f, 218.f, 220.f) : Eigen::Vector3f(48.f, 46.f, 44.f);
      }
    }
  }
  if (distractors) {
    for (const Distractor& box : kDistractors) {
      Vec3 normal;
      const double t = RayBox(o, d, box.lo, box.hi, &normal);
      if (t < best) {
        best = t;
        const Vec3 p = o + t * d;
        colour = Lit(box.bgr, normal, 0.5) * (1.f + 0.05f * SmoothNoise(p.x() * 30, p.y() * 30 + p.z() * 30));
      }
    }
  }
  // Floor and a dark enclosure (curtains with folds).
  const double t_floor = RayPlane(o, d, Vec3(0, 0, -kTableHeight), Vec3::UnitZ());
  if (t_floor < best && d.z() < 0) {
    const Vec3 p = o + t_floor * d;
    if (std::abs(p.x()) < 6.0 && std::abs(p.y()) < 4.0) {
      best = t_floor;
      const float g = 5.f * SmoothNoise(p.x() * 6, p.y() * 6, 1) + 2.f * Hash(int(p.x() * 300), int(p.y() * 300), 2);
      const float shade = static_cast<float>(std::exp(-0.04 * (p.x() * p.x() + p.y() * p.y())));
      colour = Eigen::Vector3f(40.f + g, 37.f + g, 42.f + g) * (0.5f + 0.5f * shade);
      // The table's shadow under it.
      if (std::abs(p.x()) < 1.37 && std::abs(p.y()) < 0.76) colour *= 0.55f;
    }
  }
  if (best == kInf) {
    // Walls at |x| = 6, |y| = 4 and a ceiling at 2.4 m: dark curtains.
    double t_wall = kInf;
    Vec3 p = Vec3::Zero();
    for (const auto& [point, normal] : {std::pair{Vec3(6, 0, 0), Vec3::UnitX()},
                                        std::pair{Vec3(-6, 0, 0), Vec3::UnitX()},
                                        std::pair{Vec3(0, 4, 0), Vec3::UnitY()},
                                        std::pair{Vec3(0, -4, 0), Vec3::UnitY()},
                                        std::pair{Vec3(0, 0, 2.4), Vec3::UnitZ()}}) {
      const double t = RayPlane(o, d, point, normal);
      if (t < t_wall) {
        t_wall = t;
        p = o + t * d;
      }
    }
    if (t_wall < kInf) {
      best = t_wall;
      const float folds = static_cast<float>(4.0 * std::sin((p.x() + p.y()) * 9.0) + 3.0 * SmoothNoise(p.x() * 3, p.z() * 3 + p.y() * 3, 3));
      colour = Eigen::Vector3f(20.f + folds, 19.f + folds, 22.f + folds);
    }
  }
  *depth = static_cast<float>(best);
  return colour;
}

// The per-pixel rays of a camera model (unit, table frame), shared by the renderers of every
// scene that has the camera: a scene switch builds the new scene's renderers while the old ones
// still render, and a calibration session switches scenes three times (2.2 MB per 480x384
// camera each).
class RayCache {
 public:
  static RayCache& Instance() {
    static RayCache cache;
    return cache;
  }
  std::shared_ptr<const Rays> Find(const CameraModel& m) {
    std::lock_guard<std::mutex> lock(mutex_);
    const auto it = entries_.find(Key(m));
    return it == entries_.end() ? nullptr : it->second.lock();
  }
  void Keep(const CameraModel& m, const std::shared_ptr<const Rays>& rays) {
    std::lock_guard<std::mutex> lock(mutex_);
    for (auto it = entries_.begin(); it != entries_.end();) it = it->second.expired() ? entries_.erase(it) : std::next(it);
    entries_[Key(m)] = rays;
  }

 private:
  // What the rays depend on, as bytes (the name does not count).
  static std::string Key(const CameraModel& m) {
    std::string key;
    auto add = [&key](const auto& value) { key.append(reinterpret_cast<const char*>(&value), sizeof(value)); };
    add(m.image_width);
    add(m.image_height);
    for (double v : {m.fx, m.fy, m.cx, m.cy}) add(v);
    add(m.distortion);
    add(m.rotation_cam_from_table);
    add(m.translation_cam_from_table);
    return key;
  }

  std::mutex mutex_;
  std::map<std::string, std::weak_ptr<const Rays>> entries_;
};

// The ChArUco board's print at 4 px per mm (7x5 squares of 50 mm, 37 mm markers), and which of
// its squares are plain (no marker: one grey level over the square). One for the process, made
// at the first board drawn: every camera of every scene reads the same (1.4 MB each before, and
// a scene switch holds two scenes while the new one is built).
struct CharucoPrint {
  cv::Mat texture;           // CV_8U
  std::vector<char> uniform; // per square
};

CharucoPrint MakeCharucoPrint() {
  CharucoPrint print;
  const BoardPose board = MakeBoard(BoardType::kCharuco);
  const int texels = 4000;  // per metre
  const cv::Ptr<cv::aruco::Dictionary> dictionary =
      cv::aruco::getPredefinedDictionary(cv::aruco::DICT_4X4_50);
  const cv::Ptr<cv::aruco::CharucoBoard> charuco = cv::aruco::CharucoBoard::create(
      board.cols, board.rows, static_cast<float>(board.square_m), static_cast<float>(board.marker_m), dictionary);
  const int square_px = static_cast<int>(std::lround(board.square_m * texels));
  charuco->draw(cv::Size(board.cols * square_px, board.rows * square_px), print.texture, 0, 1);
  print.uniform.assign(static_cast<size_t>(board.cols * board.rows), 0);
  for (int r = 0; r < board.rows; ++r) {
    for (int c = 0; c < board.cols; ++c) {
      double lo = 0.0, hi = 0.0;
      cv::minMaxLoc(print.texture(cv::Rect(c * square_px, r * square_px, square_px, square_px)), &lo, &hi);
      print.uniform[static_cast<size_t>(r * board.cols + c)] = (hi - lo) < 128.0;
    }
  }
  return print;
}

const CharucoPrint& TheCharucoPrint() {
  static const CharucoPrint print = MakeCharucoPrint();
  return print;
}

}  // namespace

// The racket's axes, computed once per sample.
struct RacketAxes {
  Vec3 centre, n, x, y;
  const RacketLook* look;
  explicit RacketAxes(const RacketState& racket, const RacketLook* racket_look = nullptr)
      : centre(racket.position), n(racket.normal()), x(racket.tip_direction()), y(n.cross(x)),
        look(racket_look != nullptr ? racket_look : &StandardRacketLooks().front()) {}
};

namespace {

// The racket blade (an ellipse in its plane) along a ray, if nearer than `max_t`: distance, the
// hit's squared elliptic radius (1 at the rim) and its blade coordinates; +inf if missed.
double RayBlade(const Vec3& o, const Vec3& d, const RacketAxes& r, double max_t,
                double* rim2 = nullptr, Eigen::Vector2d* local = nullptr) {
  const double t = RayPlane(o, d, r.centre, r.n);
  if (!(t < max_t)) return kInf;
  const Vec3 q = o + t * d - r.centre;
  const double along = q.dot(r.x), across = q.dot(r.y);
  const double a = along / r.look->blade_semi_along_m, b = across / r.look->blade_semi_across_m;
  if (a * a + b * b > 1.0) return kInf;
  if (rim2 != nullptr) *rim2 = a * a + b * b;
  if (local != nullptr) *local = Eigen::Vector2d(along, across);
  return t;
}

// The handle: from the blade's rim back along the racket's x, two capsules (a flared handle
// widens in its back half).
double RayHandle(const Vec3& o, const Vec3& d, const RacketAxes& r) {
  const RacketLook& l = *r.look;
  const double from = l.blade_semi_along_m - 0.005, to = from + 0.105;
  const Vec3 a = r.centre - from * r.x, m = r.centre - 0.5 * (from + to) * r.x, b = r.centre - to * r.x;
  return std::min(RayCapsule(o, d, a, m, l.handle_radius_m),
                  RayCapsule(o, d, m, b, 0.5 * (l.handle_radius_m + l.handle_end_radius_m)));
}

// A body part's shaded colour at point p on its surface, with `grain` (about -1..1) of texture.
Eigen::Vector3f BodyColour(const Capsule& part, const Vec3& p, float grain, bool white_clothes) {
  const Vec3 ab = part.b - part.a;
  const double s =
      ab.squaredNorm() > 1e-12 ? std::clamp((p - part.a).dot(ab) / ab.squaredNorm(), 0.0, 1.0) : 0.0;
  const Vec3 n = (p - (part.a + s * ab)).normalized();
  // Shirt and shoes: dark blue and dark grey, or white (ball-white: the hardest distractor).
  const Eigen::Vector3f white(226.f, 228.f, 230.f);
  const Eigen::Vector3f base = part.material == 1   ? Eigen::Vector3f(128.f, 152.f, 184.f)  // skin
                               : white_clothes      ? white
                               : part.material == 0 ? Eigen::Vector3f(92.f, 52.f, 34.f)
                                                    : Eigen::Vector3f(48.f, 48.f, 52.f);
  return Lit(base, n, 0.4) * (1.f + 0.06f * grain);
}

Eigen::Vector3f BallColour(BallColor colour) {
  return colour == BallColor::kOrange ? Eigen::Vector3f(28.f, 128.f, 246.f)
                                      : Eigen::Vector3f(232.f, 234.f, 236.f);
}

}  // namespace

Status RenderOptions::Check() const {
  TTV_OPTION_GE(motion_samples, 1);
  TTV_OPTION_LE(motion_samples, 64);
  TTV_OPTION_GE(noise_sigma, 0.0);
  TTV_OPTION_LE(noise_sigma, 30.0);
  TTV_OPTION_GE(exposure_drift, 0.0);
  TTV_OPTION_LE(exposure_drift, 0.5);
  TTV_OPTION_GE(white_balance_drift, 0.0);
  TTV_OPTION_LE(white_balance_drift, 0.5);
  TTV_OPTION_GE(jpeg_quality, 5);
  TTV_OPTION_LE(jpeg_quality, 100);
  if (bayer && mono) return Status::BadField("mono", "bayer and mono exclude each other");
  if (bayer && compression != Compression::kNone) {
    return Status::BadField("compression", "a Bayer mosaic is not compressed (cameras that compress send "
                                           "colour images): set bayer false or compression none");
  }
  return Status::Ok();
}

double NearestDynamicHit(const Vec3& o, const Vec3& d, const SceneSample& sample,
                         bool include_ball, bool include_racket) {
  double best = kInf;
  if (include_ball && sample.ball) {
    best = std::min(best, RaySphere(o, d, sample.ball->position, kBallRadius));
  }
  if (include_racket && sample.racket) {
    const RacketAxes axes(*sample.racket);
    best = std::min({best, RayBlade(o, d, axes, best), RayHandle(o, d, axes)});
  }
  if (sample.body) {
    for (const Capsule& part : sample.body->parts) {
      best = std::min(best, RayCapsule(o, d, part.a, part.b, part.radius));
    }
  }
  return best;
}

CameraRenderer::CameraRenderer(const RigCamera& camera, const RenderOptions& options,
                               uint64_t seed)
    : camera_(camera), options_(options), seed_(seed) {
  TTV_CHECK(options_.Check().ok()) << options_.Check().ToString();
  const CameraModel& m = camera_.model;
  const int w = m.image_width, h = m.image_height;
  center_ = m.CenterInTable().cast<float>();
  std::shared_ptr<const Rays> shared_rays = RayCache::Instance().Find(m);
  std::shared_ptr<Rays> new_rays;
  if (!shared_rays) new_rays = std::make_shared<Rays>(static_cast<size_t>(w) * h);
  background_.create(h, w, CV_8UC3);
  depth_.create(h, w, CV_32F);
  const Vec3 o = m.CenterInTable();
  cv::parallel_for_(cv::Range(0, h), [&](const cv::Range& rows) {
    for (int v = rows.start; v < rows.end; ++v) {
      for (int u = 0; u < w; ++u) {
        const std::optional<Eigen::Vector3d> ray = m.RayInTable(Eigen::Vector2d(u, v));
        const Vec3 d = ray ? *ray : Vec3(m.rotation_cam_from_table.row(2).transpose());
        if (new_rays) (*new_rays)[static_cast<size_t>(v) * w + u] = d.cast<float>();
        float depth = kInf;
        Eigen::Vector3f c = StaticColour(o, d, options_.distractors, &depth);
        // Lens vignetting.
        const double rx = (u - m.cx) / m.fx, ry = (v - m.cy) / m.fy;
        c *= static_cast<float>(1.0 / std::pow(1.0 + 0.35 * (rx * rx + ry * ry), 2));
        cv::Vec3b& px = background_.at<cv::Vec3b>(v, u);
        for (int k = 0; k < 3; ++k) px[k] = cv::saturate_cast<uint8_t>(c[k]);
        depth_.at<float>(v, u) = depth;
      }
    }
  });
  std::mt19937_64 rng(seed ^ 0x5eedULL);
  std::normal_distribution<double> gauss(0.0, options_.noise_sigma);
  // A noise field of 256 KiB (it stays in the cache) read at a per-frame, per-row offset.
  const size_t field = static_cast<size_t>(kNoiseField) + 3 * static_cast<size_t>(w);
  noise_up_.resize(field);
  noise_down_.resize(field);
  for (size_t i = 0; i < field; ++i) {
    const long n = std::clamp(std::lround(gauss(rng)), -127L, 127L);
    noise_up_[i] = static_cast<uint8_t>(std::max(0L, n));
    noise_down_[i] = static_cast<uint8_t>(std::max(0L, -n));
  }
  if (new_rays) {
    RayCache::Instance().Keep(m, new_rays);
    shared_rays = std::move(new_rays);
  }
  rays_owner_ = std::move(shared_rays);
  rays_ = rays_owner_->data();
}

bool CameraRenderer::Sees(const Eigen::Vector3d& point) const {
  const std::optional<Eigen::Vector2d> pixel = camera_.model.Project(point);
  if (!pixel || !camera_.model.InImage(*pixel)) return false;
  const int u = std::clamp(static_cast<int>(std::lround(pixel->x())), 0, camera_.model.image_width - 1);
  const int v = std::clamp(static_cast<int>(std::lround(pixel->y())), 0, camera_.model.image_height - 1);
  const double distance = (point - camera_.model.CenterInTable()).norm();
  return distance < depth_.at<float>(v, u) + 0.005;
}

Eigen::Vector3f CameraRenderer::Shade(int index,
                                      const SceneSample& sample,
                                      const RacketAxes* racket,
                                      float max_depth) const {
  const Vec3 o = center_.cast<double>();
  const Vec3 d = rays_[static_cast<size_t>(index)].cast<double>();
  double best = max_depth >= 0.f ? max_depth : depth_.at<float>(index);
  Eigen::Vector3f colour(-1.f, 0.f, 0.f);  // negative: the background
  if (sample.ball) {
    const double t = RaySphere(o, d, sample.ball->position, kBallRadius);
    if (t < best) {
      best = t;
      const Vec3 n = (o + t * d - sample.ball->position) / kBallRadius;
      const Vec3 reflected = d - 2.0 * d.dot(n) * n;
      const float specular = static_cast<float>(60.0 * std::pow(std::max(0.0, reflected.dot(kLight)), 30));
      colour = Lit(BallColour(options_.ball_color), n, 0.5) + Eigen::Vector3f::Constant(specular);
    }
  }
  if (racket != nullptr) {
    const RacketAxes& axes = *racket;
    const Vec3& n = axes.n;
    double rr = 0.0;
    Eigen::Vector2d q;
    const double t = RayBlade(o, d, axes, best, &rr, &q);
    if (t < best) {
      {
        best = t;
        const RacketLook& look = *axes.look;
        const bool red_side = d.dot(n) < 0.0;
        const float pimples = 7.f * Hash(int(q.x() * 600), int(q.y() * 600), 5);
        const Vec3 to_light = look.light_direction.squaredNorm() > 0.0 ? Vec3(look.light_direction.normalized()) : kLight;
        const float light =
            static_cast<float>(look.light_ambient + (1.0 - look.light_ambient) * std::abs(n.dot(to_light)));
        const Vec3 reflected = d - 2.0 * d.dot(n) * n;
        const float gloss =
            look.gloss > 0.0 ? static_cast<float>(look.gloss * std::pow(std::max(0.0, reflected.dot(to_light)), 25)) : 0.f;
        const double rim = std::sqrt(rr);  // elliptic radius, 1 at the rim
        const double tape = look.tape_m / std::min(look.blade_semi_along_m, look.blade_semi_across_m);
        if (rim > 1.0 - tape) {
          colour = look.tape_bgr * light;  // edge tape round the rim
        } else if (rim > 1.0 - look.wood_edge_fraction) {
          colour = look.wood_bgr * light;  // wooden edge of the blade
        } else if (red_side) {
          colour = (look.rubber_bgr + Eigen::Vector3f::Constant(pimples)) * light + Eigen::Vector3f::Constant(gloss);
        } else {
          colour = (look.back_bgr + Eigen::Vector3f::Constant(pimples)) * light + Eigen::Vector3f::Constant(gloss);
        }
      }
    }
    const double from = axes.look->blade_semi_along_m - 0.005;
    const Vec3 handle_a = axes.centre - from * axes.x, handle_b = axes.centre - (from + 0.105) * axes.x;
    const double th = RayHandle(o, d, axes);
    if (th < best) {
      best = th;
      const Vec3 p = o + th * d;
      const Vec3 axis = (handle_b - handle_a).normalized();
      const Vec3 n_h = (p - handle_a - (p - handle_a).dot(axis) * axis).normalized();
      colour = Lit(axes.look->handle_bgr, n_h, 0.5);
    }
  }
  return colour;
}

namespace {

// The pixel box a sphere (centre, radius, table frame) can cover in the camera's image.
cv::Rect SphereBox(const CameraModel& m, const Vec3& centre, double radius) {
  const Vec3 in_cam = m.CamFromTable(centre);
  if (in_cam.z() < 0.05) return {};
  const std::optional<Eigen::Vector2d> p = m.Project(centre);
  if (!p) return {};
  const double r = 1.25 * std::max(m.fx, m.fy) * radius / in_cam.z() + 3.0;
  return cv::Rect(static_cast<int>(p->x() - r), static_cast<int>(p->y() - r),
                  static_cast<int>(2 * r) + 1, static_cast<int>(2 * r) + 1) &
         cv::Rect(0, 0, m.image_width, m.image_height);
}

// The pixel box of the blade (its ellipse's bounding rectangle in its plane) and handle.
cv::Rect RacketBox(const CameraModel& m, const RacketState& racket) {
  const Vec3 x = racket.tip_direction(), y = racket.normal().cross(x);
  cv::Rect box;
  double min_u = 1e9, min_v = 1e9, max_u = -1e9, max_v = -1e9;
  // Large enough for every look (sim/racket_look.h): blades up to 92 mm, flared handles.
  constexpr double kAlong = 0.092, kAcross = 0.082;
  for (const Vec3& corner : {Vec3(kAlong * x + kAcross * y), Vec3(kAlong * x - kAcross * y),
                             Vec3(-kAlong * x + kAcross * y), Vec3(-kAlong * x - kAcross * y),
                             Vec3(-0.20 * x + 0.022 * y), Vec3(-0.20 * x - 0.022 * y)}) {
    const Vec3 p = racket.position + corner;
    if (m.CamFromTable(p).z() < 0.05) return SphereBox(m, racket.position, 0.2);
    const std::optional<Eigen::Vector2d> pixel = m.Project(p);
    if (!pixel) return SphereBox(m, racket.position, 0.2);
    min_u = std::min(min_u, pixel->x());
    max_u = std::max(max_u, pixel->x());
    min_v = std::min(min_v, pixel->y());
    max_v = std::max(max_v, pixel->y());
  }
  // The handle's thickness and the distortion between corners: a few pixels of margin.
  const double margin = 4.0 + m.fx * 0.022 / std::max(0.1, m.CamFromTable(racket.position).z());
  box = cv::Rect(static_cast<int>(min_u - margin), static_cast<int>(min_v - margin),
                 static_cast<int>(max_u - min_u + 2 * margin) + 1,
                 static_cast<int>(max_v - min_v + 2 * margin) + 1);
  return box & cv::Rect(0, 0, m.image_width, m.image_height);
}

// The pixel box of a board (both faces, border included): its outline projected, a few pixels
// of margin; the whole image when part of it is behind the camera or far outside the view.
cv::Rect BoardBox(const CameraModel& m, const BoardPose& board) {
  const cv::Rect image(0, 0, m.image_width, m.image_height);
  const double reach_x = 3.0 * std::max(m.cx, m.image_width - m.cx) / m.fx;
  const double reach_y = 3.0 * std::max(m.cy, m.image_height - m.cy) / m.fy;
  const double b = board.margin_m(), x1 = board.width_m() + b, y1 = board.height_m() + b;
  const Vec3 corners[4] = {{-b, -b, 0}, {x1, -b, 0}, {x1, y1, 0}, {-b, y1, 0}};
  double min_u = 1e9, min_v = 1e9, max_u = -1e9, max_v = -1e9;
  for (const double z : {0.0, board.thickness_m}) {
    for (int i = 0; i < 4; ++i) {
      for (int k = 0; k < 8; ++k) {
        const Vec3 in_board =
            corners[i] + (k / 8.0) * (corners[(i + 1) % 4] - corners[i]) + Vec3(0, 0, z);
        const Vec3 p = board.InTable(in_board);
        const Vec3 in_cam = m.CamFromTable(p);
        if (in_cam.z() < 0.05 || std::abs(in_cam.x() / in_cam.z()) > reach_x ||
            std::abs(in_cam.y() / in_cam.z()) > reach_y) {
          return image;
        }
        const std::optional<Eigen::Vector2d> pixel = m.Project(p);
        if (!pixel) return image;
        min_u = std::min(min_u, pixel->x());
        max_u = std::max(max_u, pixel->x());
        min_v = std::min(min_v, pixel->y());
        max_v = std::max(max_v, pixel->y());
      }
    }
  }
  const double margin = 3.0;
  const cv::Rect box(static_cast<int>(std::floor(min_u - margin)),
                     static_cast<int>(std::floor(min_v - margin)),
                     static_cast<int>(max_u - min_u + 2 * margin) + 2,
                     static_cast<int>(max_v - min_v + 2 * margin) + 2);
  return box & image;
}

cv::Rect Union(const cv::Rect& a, const cv::Rect& b) {
  if (a.area() == 0) return b;
  if (b.area() == 0) return a;
  return a | b;
}

// dst = min(255, src * scale[channel] / 128) over n interleaved BGR bytes (vectorised in
// blocks of 48 = lcm(3, 16) bytes).
void ApplyGain(const uint8_t* src, uint8_t* dst, int n, const std::array<int16_t, 3>& scale) {
  int16_t pattern[48];
  for (int i = 0; i < 48; ++i) pattern[i] = scale[static_cast<size_t>(i % 3)];
  int i = 0;
  for (; i + 48 <= n; i += 48) {
    for (int j = 0; j < 48; ++j) {
      const int value = (src[i + j] * pattern[j]) >> 7;
      dst[i + j] = static_cast<uint8_t>(value > 255 ? 255 : value);
    }
  }
  for (; i < n; ++i) dst[i] = static_cast<uint8_t>(std::min(255, (src[i] * pattern[i % 3]) >> 7));
}

}  // namespace

void CameraRenderer::Render(const Scene& scene, double t_end_s, uint64_t frame,
                            cv::Mat* image) const {
  const CameraModel& m = camera_.model;
  const int w = m.image_width;
  const int samples = options_.motion_samples;
  const double exposure = camera_.exposure_s;
  std::vector<SceneSample> at(static_cast<size_t>(samples));
  for (int k = 0; k < samples; ++k) {
    const double t =
        samples == 1 ? t_end_s : t_end_s - exposure * (1.0 - double(k) / (samples - 1));
    at[static_cast<size_t>(k)] = scene.At(t);
  }
  SceneSample middle = at[static_cast<size_t>(samples / 2)];
  middle.ball.reset();
  middle.racket.reset();
  const auto look_of = [](const SceneSample& sample) {
    return sample.racket_look != nullptr ? sample.racket_look : &StandardRacketLooks().front();
  };

  // Boxes: per body part and board (slow: one sample), per sample for ball and racket (fast).
  std::vector<cv::Rect> part_boxes;
  if (middle.body) {
    for (const Capsule& part : middle.body->parts) {
      // The capsule lies within the hull of its end spheres.
      part_boxes.push_back(Union(SphereBox(m, part.a, part.radius), SphereBox(m, part.b, part.radius)));
    }
  }
  cv::Rect board_box;
  if (middle.board) board_box = BoardBox(m, *middle.board);
  std::vector<cv::Rect> ball_boxes(at.size()), racket_boxes(at.size());
  cv::Rect fast_roi, base_roi;
  for (size_t k = 0; k < at.size(); ++k) {
    if (at[k].ball) ball_boxes[k] = SphereBox(m, at[k].ball->position, kBallRadius);
    if (at[k].racket) racket_boxes[k] = RacketBox(m, *at[k].racket);
    fast_roi = Union(fast_roi, Union(ball_boxes[k], racket_boxes[k]));
  }
  base_roi = Union(fast_roi, board_box);
  for (const cv::Rect& box : part_boxes) base_roi = Union(base_roi, box);

  // Base layer (background, body, board) with its depth, over base_roi.
  cv::Mat base_colour = background_(base_roi).clone();
  cv::Mat base_depth = depth_(base_roi).clone();
  for (size_t i = 0; i < part_boxes.size(); ++i) {
    DrawBodyPart(middle.body->parts[i], part_boxes[i], base_roi, &base_colour, &base_depth);
  }
  if (board_box.area() > 0) {
    DrawBoard(*middle.board, board_box, base_roi, &base_colour, &base_depth);
  }

  // Fast layer: the ball and the racket over the exposure, in front of the base layer. Pixels
  // the ball can touch take every sample; elsewhere the racket takes as many samples as its
  // image motion needs (about one per pixel it moves, at least the end of exposure), each
  // weighted to stand for the ones skipped.
  cv::Mat composed = base_colour;
  if (fast_roi.area() > 0) {
    const size_t count = at.size();
    std::vector<char> racket_sample(count, 0);
    size_t racket_samples = count;
    if (at.front().racket && at.back().racket) {
      double motion = 0.0;
      const RacketAxes first(*at.front().racket), last(*at.back().racket);
      for (const Eigen::Vector2d& corner : {Eigen::Vector2d(1, 1), Eigen::Vector2d(1, -1),
                                            Eigen::Vector2d(-1, 1), Eigen::Vector2d(-2.1, 0)}) {
        const auto corner_at = [&](const RacketAxes& r) {
          return m.Project(r.centre + corner.x() * kBladeSemiAlong * r.x +
                           corner.y() * kBladeSemiAcross * r.y);
        };
        const auto p0 = corner_at(first), p1 = corner_at(last);
        motion = p0 && p1 ? std::max(motion, (*p1 - *p0).norm()) : 1e9;
      }
      racket_samples = std::clamp<size_t>(static_cast<size_t>(std::ceil(motion)), 1, count);
    }
    for (size_t j = 0; j < racket_samples; ++j) {
      racket_sample[count - 1 - (racket_samples == 1 ? 0 : j * (count - 1) / (racket_samples - 1))] = 1;
    }
    const float racket_weight = static_cast<float>(count) / static_cast<float>(racket_samples);
    cv::Rect ball_union;
    for (const cv::Rect& box : ball_boxes) ball_union = Union(ball_union, box);

    // The ball's pixels integrate the exposure finely: midpoint-rule samples, about two per
    // pixel of image motion (at least motion_samples), so that the streak's intensity profile is
    // that of a continuous exposure.
    std::vector<SceneSample> ball_at;
    if (samples > 1 && ball_union.area() > 0 && at.front().ball && at.back().ball) {
      const auto p0 = m.Project(at.front().ball->position), p1 = m.Project(at.back().ball->position);
      const double motion = p0 && p1 ? (*p1 - *p0).norm() : 0.0;
      const int n = std::clamp(static_cast<int>(std::ceil(2.0 * motion)) + 2, samples, 96);
      ball_at.resize(static_cast<size_t>(n));
      for (int k = 0; k < n; ++k) {
        ball_at[static_cast<size_t>(k)] = scene.At(t_end_s - exposure * (1.0 - (k + 0.5) / n));
      }
    } else if (ball_union.area() > 0) {
      ball_at = at;
    }

    cv::Mat sum(fast_roi.size(), CV_32FC3, cv::Scalar::all(0));
    cv::Mat hits(fast_roi.size(), CV_32F, cv::Scalar::all(0));
    auto visit = [&](const SceneSample& sample, const cv::Rect& box, bool skip_ball_union, float weight) {
      std::optional<RacketAxes> axes;
      if (sample.racket) axes.emplace(*sample.racket, look_of(sample));
      for (int v = box.y; v < box.y + box.height; ++v) {
        for (int u = box.x; u < box.x + box.width; ++u) {
          if (skip_ball_union && ball_union.contains(cv::Point(u, v))) continue;
          // In front of the base layer (static scene, body, board) only.
          const Eigen::Vector3f c = Shade(v * w + u, sample, axes ? &*axes : nullptr,
                                          base_depth.at<float>(v - base_roi.y, u - base_roi.x));
          if (c[0] < 0.f) continue;
          const int fy = v - fast_roi.y, fx = u - fast_roi.x;
          cv::Vec3f& acc = sum.at<cv::Vec3f>(fy, fx);
          for (int c3 = 0; c3 < 3; ++c3) acc[c3] += weight * c[c3];
          hits.at<float>(fy, fx) += weight;
        }
      }
    };
    auto without_slow = [](SceneSample sample) {
      sample.body.reset();
      sample.board.reset();
      return sample;
    };
    const float ball_weight = ball_at.empty() ? 0.f : static_cast<float>(count) / static_cast<float>(ball_at.size());
    for (const SceneSample& sample : ball_at) visit(without_slow(sample), ball_union, false, ball_weight);
    for (size_t k = 0; k < count; ++k) {
      if (racket_sample[k]) visit(without_slow(at[k]), racket_boxes[k], true, racket_weight);
    }
    const float inv = 1.f / static_cast<float>(samples);
    for (int y = 0; y < fast_roi.height; ++y) {
      for (int x = 0; x < fast_roi.width; ++x) {
        const float n = hits.at<float>(y, x);
        if (n == 0.f) continue;
        cv::Vec3b& px = composed.at<cv::Vec3b>(y + fast_roi.y - base_roi.y, x + fast_roi.x - base_roi.x);
        const cv::Vec3f& acc = sum.at<cv::Vec3f>(y, x);
        for (int c3 = 0; c3 < 3; ++c3) {
          px[c3] = cv::saturate_cast<uint8_t>((acc[c3] + (samples - n) * px[c3]) * inv);
        }
      }
    }
  }
  // The look's camera: exposure, white balance and defocus over the whole image (BGR and mono
  // output; a Bayer mosaic is left as it is).
  const RacketLook& camera_look = *look_of(at[static_cast<size_t>(samples / 2)]);
  const bool look_camera = !options_.bayer && (camera_look.exposure_gain != 1.0 || camera_look.defocus_sigma_px > 0.0 ||
                                               camera_look.white_balance != Eigen::Vector3f::Ones());
  if (!options_.mono && options_.compression != RenderOptions::Compression::kJpeg && !look_camera) {
    PostProcess(composed, base_roi, t_end_s, frame, image);
    return;
  }
  thread_local cv::Mat bgr;
  PostProcess(composed, base_roi, t_end_s, frame, &bgr);
  if (look_camera) {
    const Eigen::Vector3f g = static_cast<float>(camera_look.exposure_gain) * camera_look.white_balance;
    cv::multiply(bgr, cv::Scalar(g.x(), g.y(), g.z()), bgr);
    if (camera_look.defocus_sigma_px > 0.0) {
      cv::GaussianBlur(bgr, bgr, cv::Size(), camera_look.defocus_sigma_px * m.image_width / 1280.0);
    }
  }
  if (options_.mono) {
    cv::cvtColor(bgr, *image, cv::COLOR_BGR2GRAY);
  } else {
    bgr.copyTo(*image);
  }
  if (options_.compression == RenderOptions::Compression::kJpeg) {
    thread_local std::vector<uint8_t> bytes;
    cv::imencode(".jpg", *image, bytes, {cv::IMWRITE_JPEG_QUALITY, options_.jpeg_quality});
    cv::imdecode(bytes, options_.mono ? cv::IMREAD_GRAYSCALE : cv::IMREAD_COLOR, image);
  }
}

void CameraRenderer::DrawBodyPart(const Capsule& part, const cv::Rect& box, const cv::Rect& roi,
                                  cv::Mat* colour, cv::Mat* depth) const {
  const CameraModel& m = camera_.model;
  const int w = m.image_width;
  const Vec3 o = center_.cast<double>();
  auto ray = [&](int u, int v) { return rays_[static_cast<size_t>(v) * w + u].cast<double>(); };
  auto plot = [&](int u, int v, double t, const Eigen::Vector3f& c) {
    float& z = depth->at<float>(v - roi.y, u - roi.x);
    if (!(t < z)) return;
    z = static_cast<float>(t);
    cv::Vec3b& px = colour->at<cv::Vec3b>(v - roi.y, u - roi.x);
    for (int k = 0; k < 3; ++k) px[k] = cv::saturate_cast<uint8_t>(c[k]);
  };
  // Texture: stripes along the part (cloth folds), from a small table.
  const Vec3 ab = part.b - part.a;
  const double length = ab.norm();
  std::array<float, 65> grain;
  for (size_t k = 0; k < grain.size(); ++k) {
    grain[k] = SmoothNoise(static_cast<double>(k) / 64.0 * length * 25.0, part.radius * 97.0, 7);
  }
  const auto pa = m.Project(part.a), pb = m.Project(part.b);
  const double za = m.CamFromTable(part.a).z(), zb = m.CamFromTable(part.b).z();
  if (!pa || !pb || za < 0.1 || zb < 0.1) {
    // Ends behind or beside the camera: exact ray casting over the box.
    for (int v = box.y; v < box.y + box.height; ++v) {
      for (int u = box.x; u < box.x + box.width; ++u) {
        const Vec3 d = ray(u, v);
        const double t = RayCapsule(o, d, part.a, part.b, part.radius);
        if (t < kInf) plot(u, v, t, BodyColour(part, o + t * d, 0.f, options_.white_clothes));
      }
    }
    return;
  }
  // Rasterised as its image: a tapered 2D capsule between the projected ends, radii f r / z;
  // each covered pixel's surface point is its ray's at the axis point's distance less the depth
  // of the surface over the axis there.
  const Eigen::Vector2d axis = *pb - *pa;
  const double inv_axis2 = 1.0 / std::max(1e-9, axis.squaredNorm());
  const double ra = m.fx * part.radius / za, rb = m.fx * part.radius / zb;
  const double reach = std::max(ra, rb) + 1.0;
  // Shading varies slowly over the part, so it is computed once per 2x2 pixel block (at the
  // block's centre) and shared; coverage is decided per pixel.
  struct Shaded {
    double t;
    Eigen::Vector3f colour;
  };
  auto shade_at = [&](double x, double y) {
    const Eigen::Vector2d q = Eigen::Vector2d(x, y) - *pa;
    const double s = std::clamp(q.dot(axis) * inv_axis2, 0.0, 1.0);
    const double radius = ra + s * (rb - ra);
    const double lateral = std::min(1.0, (q - s * axis).squaredNorm() / (radius * radius));
    const Vec3 centre = part.a + s * ab;
    const double t = (centre - o).norm() - part.radius * std::sqrt(1.0 - lateral);
    const int ix = std::clamp(static_cast<int>(x), 0, w - 1);
    const int iy = std::clamp(static_cast<int>(y), 0, m.image_height - 1);
    return Shaded{t, BodyColour(part, o + t * ray(ix, iy), grain[static_cast<size_t>(s * 64.0 + 0.5)],
                                  options_.white_clothes)};
  };
  const int blocks = box.width / 2 + 2;
  std::vector<Shaded> block(static_cast<size_t>(blocks));
  std::vector<char> block_done(static_cast<size_t>(blocks));
  int block_row = -1;
  for (int v = box.y; v < box.y + box.height; ++v) {
    // The row's span: where the segment comes within `reach` of the row.
    double t0 = 0.0, t1 = 1.0;
    if (std::abs(axis.y()) > 1e-9) {
      t0 = (v - reach - pa->y()) / axis.y();
      t1 = (v + reach - pa->y()) / axis.y();
      if (t0 > t1) std::swap(t0, t1);
      t0 = std::max(t0, 0.0);
      t1 = std::min(t1, 1.0);
      if (t0 > t1) continue;
    } else if (std::abs(v - pa->y()) > reach) {
      continue;
    }
    if ((v >> 1) != block_row) {
      block_row = v >> 1;
      std::fill(block_done.begin(), block_done.end(), 0);
    }
    const double x0 = pa->x() + t0 * axis.x(), x1 = pa->x() + t1 * axis.x();
    const int u0 = std::max(box.x, static_cast<int>(std::floor(std::min(x0, x1) - reach)));
    const int u1 = std::min(box.x + box.width - 1, static_cast<int>(std::ceil(std::max(x0, x1) + reach)));
    for (int u = u0; u <= u1; ++u) {
      const Eigen::Vector2d q = Eigen::Vector2d(u, v) - *pa;
      const double s = std::clamp(q.dot(axis) * inv_axis2, 0.0, 1.0);
      const double radius = ra + s * (rb - ra);
      if ((q - s * axis).squaredNorm() >= radius * radius) continue;
      const size_t k = static_cast<size_t>((u >> 1) - (box.x >> 1));
      if (!block_done[k]) {
        block[k] = shade_at((u & ~1) + 0.5, (v & ~1) + 0.5);
        block_done[k] = 1;
      }
      plot(u, v, block[k].t, block[k].colour);
    }
  }
}

float CameraRenderer::BoardPrint(const BoardPose& board, double x, double y, int* region) const {
  const double border = board.margin_m(), width = board.width_m(), height = board.height_m();
  if (x < -border || y < -border || x > width + border || y > height + border) {
    *region = -2;  // off the board
    return 0.f;
  }
  if (x < 0.0 || y < 0.0 || x >= width || y >= height) {
    *region = -1;  // the white border
    return 235.f;
  }
  const int cx = std::min(board.cols - 1, static_cast<int>(x / board.square_m));
  const int cy = std::min(board.rows - 1, static_cast<int>(y / board.square_m));
  const int cell = cy * board.cols + cx;
  if (board.type == BoardType::kCheckerboard) {
    *region = cell;
    return (cx + cy) % 2 == 0 ? 22.f : 232.f;  // the top-left square black
  }
  const CharucoPrint& print = TheCharucoPrint();
  const cv::Mat& texture = print.texture;
  const int c = std::min(texture.cols - 1, static_cast<int>(x / width * texture.cols));
  const int r = std::min(texture.rows - 1, static_cast<int>(y / height * texture.rows));
  // A plain square is one region; in a marker's square each texel is its own.
  const bool plain = board.cols * board.rows == static_cast<int>(print.uniform.size()) &&
                     print.uniform[static_cast<size_t>(cell)];
  *region = plain ? cell : -3 - (r * texture.cols + c);
  return texture.at<uint8_t>(r, c) < 128 ? 22.f : 232.f;
}

void CameraRenderer::DrawBoard(const BoardPose& board,
                               const cv::Rect& box,
                               const cv::Rect& roi,
                               cv::Mat* colour,
                               cv::Mat* depth) const {
  constexpr int kSub = 6;            // sub-pixel samples per axis where a footprint crosses an edge
  constexpr float kBacking = 118.f;  // the grey back
  const CameraModel& m = camera_.model;
  const int w = m.image_width, h = m.image_height;
  const Vec3 o = center_.cast<double>();
  const Vec3 n = board.NormalInTable();
  const Eigen::Matrix3d board_from_table = board.table_from_board.conjugate().toRotationMatrix();
  const Vec3 print_origin = board.position, back_origin = board.position + board.thickness_m * n;
  const float light = static_cast<float>(0.6 + 0.4 * std::abs(n.dot(kLight)));
  const double border = board.margin_m();
  const double x0 = -border, y0 = -border, x1 = board.width_m() + border,
               y1 = board.height_m() + border;
  for (int v = box.y; v < box.y + box.height; ++v) {
    for (int u = box.x; u < box.x + box.width; ++u) {
      const int index = v * w + u;
      const bool print = rays_[static_cast<size_t>(index)].cast<double>().dot(n) > 0.0;
      const Vec3& origin = print ? print_origin : back_origin;
      // The ray of pixel `i` on the board's plane: distance, board coordinates.
      auto hit = [&](int i, Eigen::Vector2d* q) {
        const Vec3 d = rays_[static_cast<size_t>(i)].cast<double>();
        const double t = RayPlane(o, d, origin, n);
        if (t < kInf) *q = (board_from_table * (o + t * d - origin)).head<2>();
        return t;
      };
      auto grey = [&](const Eigen::Vector2d& q, int* region) {
        if (print) return BoardPrint(board, q.x(), q.y(), region);
        const bool on = q.x() >= x0 && q.y() >= y0 && q.x() <= x1 && q.y() <= y1;
        *region = on ? 0 : -2;
        return kBacking;
      };
      Eigen::Vector2d q;
      float& z = depth->at<float>(v - roi.y, u - roi.x);
      const double t = hit(index, &q);
      if (!(t < z)) continue;
      // The pixel's footprint: the unit square about its centre through the hit's Jacobian
      // (from the neighbouring pixels' hits).
      Eigen::Matrix2d jacobian = Eigen::Matrix2d::Zero();
      const int su = u + 1 < w ? 1 : -1, sv = v + 1 < h ? 1 : -1;
      Eigen::Vector2d qu = q, qv = q;
      if (hit(index + su, &qu) < kInf && hit(index + sv * w, &qv) < kInf) {
        jacobian.col(0) = su * (qu - q);
        jacobian.col(1) = sv * (qv - q);
      }
      int region = 0;
      float value = grey(q, &region);
      bool uniform = true;
      for (const Eigen::Vector2d& corner :
           {Eigen::Vector2d(-0.5, -0.5), Eigen::Vector2d(0.5, -0.5), Eigen::Vector2d(0.5, 0.5),
            Eigen::Vector2d(-0.5, 0.5)}) {
        int other = 0;
        grey(q + jacobian * corner, &other);
        uniform = uniform && other == region;
      }
      float coverage = region == -2 ? 0.f : 1.f;
      if (!uniform) {
        float sum = 0.f;
        int inside = 0;
        for (int i = 0; i < kSub; ++i) {
          for (int j = 0; j < kSub; ++j) {
            const Eigen::Vector2d offset((i + 0.5) / kSub - 0.5, (j + 0.5) / kSub - 0.5);
            int sample_region = 0;
            const float g = grey(q + jacobian * offset, &sample_region);
            if (sample_region == -2) continue;
            sum += g;
            ++inside;
          }
        }
        coverage = static_cast<float>(inside) / (kSub * kSub);
        value = inside > 0 ? sum / inside : 0.f;
      }
      if (coverage <= 0.f) continue;
      cv::Vec3b& px = colour->at<cv::Vec3b>(v - roi.y, u - roi.x);
      const float lit = value * light;
      for (int k = 0; k < 3; ++k) {
        px[k] = cv::saturate_cast<uint8_t>(coverage * lit + (1.f - coverage) * px[k]);
      }
      if (coverage >= 0.5f) z = static_cast<float>(t);
    }
  }
}

void CameraRenderer::PostProcess(const cv::Mat& roi_colour, const cv::Rect& roi, double t_end_s,
                                 uint64_t frame, cv::Mat* out) const {
  // Auto-exposure and white balance wander slowly, differently per camera. The camera's control
  // loop updates them ten times a second (and they are quantised to 1/128), so the gained
  // background is cached between updates.
  const double phase = static_cast<double>(seed_ % 1000) * 0.37;
  const double t_control = std::floor(t_end_s * 10.0) / 10.0;
  const double gain = 1.0 + options_.exposure_drift * std::sin(2 * M_PI * t_control / 7.3 + phase);
  std::array<int16_t, 3> scale;
  for (int c = 0; c < 3; ++c) {
    const double wb = 1.0 + options_.white_balance_drift *
                                std::sin(2 * M_PI * t_control / (11.0 + 2.0 * c) + phase + c);
    scale[static_cast<size_t>(c)] = static_cast<int16_t>(std::lround(128.0 * gain * wb));
  }
  const int w = background_.cols, h = background_.rows;
  std::lock_guard<std::mutex> lock(cache_mutex_);
  if (scale != cached_scale_ || cached_background_.empty()) {
    cached_scale_ = scale;
    cached_background_.create(h, w, CV_8UC3);
    for (int v = 0; v < h; ++v) {
      ApplyGain(background_.ptr<uint8_t>(v), cached_background_.ptr<uint8_t>(v), 3 * w, scale);
    }
  }
  // The moving things' region, gained.
  cv::Mat gained_roi(roi_colour.size(), CV_8UC3);
  for (int y = 0; y < roi_colour.rows; ++y) {
    const uint8_t* src = roi_colour.ptr<uint8_t>(y);
    uint8_t* dst = gained_roi.ptr<uint8_t>(y);
    ApplyGain(src, dst, 3 * roi_colour.cols, scale);
  }
  out->create(h, w, options_.bayer ? CV_8UC1 : CV_8UC3);
  // Sensor noise: a saturating add and subtract per byte (16 at a time), each row read at its
  // own offset.
  auto row_noise = [&](int v) -> size_t {
    uint64_t x = (frame + 1) * 0x9E3779B97F4A7C15ULL ^ (static_cast<uint64_t>(v) + 1) * 0xBF58476D1CE4E5B9ULL ^ seed_;
    x ^= x >> 29;
    x *= 0x94D049BB133111EBULL;
    x ^= x >> 32;
    return x % static_cast<uint64_t>(kNoiseField);
  };
  auto add_noise = [&](const uint8_t* src, int v, int u0, int n) {
    const size_t offset = row_noise(v) + static_cast<size_t>(u0) * 3;
    const uint8_t* up = noise_up_.data() + offset;
    const uint8_t* down = noise_down_.data() + offset;
    if (!options_.bayer) {
      uint8_t* dst = out->ptr<uint8_t>(v) + 3 * u0;
      if (!options_.noise) {
        std::memcpy(dst, src, static_cast<size_t>(3 * n));
        return;
      }
      int i = 0;
#if defined(__SSE2__)
      for (; i + 16 <= 3 * n; i += 16) {
        const __m128i pixels = _mm_loadu_si128(reinterpret_cast<const __m128i*>(src + i));
        const __m128i raised =
            _mm_adds_epu8(pixels, _mm_loadu_si128(reinterpret_cast<const __m128i*>(up + i)));
        _mm_storeu_si128(reinterpret_cast<__m128i*>(dst + i),
                         _mm_subs_epu8(raised, _mm_loadu_si128(reinterpret_cast<const __m128i*>(down + i))));
      }
#endif
      for (; i < 3 * n; ++i) dst[i] = static_cast<uint8_t>(std::clamp(src[i] + up[i] - down[i], 0, 255));
    } else {
      // BayerRG8: R G / G B. BGR channel index: R = 2, G = 1, B = 0.
      uint8_t* dst = out->ptr<uint8_t>(v) + u0;
      for (int x = 0; x < n; ++x) {
        const int u = u0 + x;
        const int c = (v % 2 == 0) ? (u % 2 == 0 ? 2 : 1) : (u % 2 == 0 ? 1 : 0);
        const int value = src[3 * x + c] + (options_.noise ? up[3 * x + c] - down[3 * x + c] : 0);
        dst[x] = static_cast<uint8_t>(std::clamp(value, 0, 255));
      }
    }
  };
  for (int v = 0; v < h; ++v) {
    const uint8_t* background = cached_background_.ptr<uint8_t>(v);
    if (v < roi.y || v >= roi.y + roi.height) {
      add_noise(background, v, 0, w);
      continue;
    }
    add_noise(background, v, 0, roi.x);
    add_noise(gained_roi.ptr<uint8_t>(v - roi.y), v, roi.x, roi.width);
    const int right = roi.x + roi.width;
    add_noise(background + 3 * right, v, right, w - right);
  }
}

}  // namespace ttv::sim
