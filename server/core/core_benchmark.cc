// Geometry core speed. Run: build-bench/server/core/core_benchmark (see README, "Speed").
#include <benchmark/benchmark.h>

#include <vector>

#include "core/plane_fit.h"
#include "core/test_rigs.h"
#include "core/triangulation.h"

namespace ttv {
namespace {

// A fixed rig of `n` distorted cameras seeing one point, with 0.2 px noise on the pixels.
struct Scene {
  std::vector<CameraModel> cameras;
  std::vector<ViewObservation> views;
};

Scene MakeScene(int n) {
  std::mt19937_64 rng(42);
  std::normal_distribution<double> noise(0.0, 0.2);
  const Eigen::Vector3d point(0.3, -0.2, 0.25);
  Scene scene;
  while (static_cast<int>(scene.cameras.size()) < n) {
    CameraModel camera = testing::RandomCamera(rng, "cam");
    const auto pixel = camera.Project(point);
    if (pixel && camera.InImage(*pixel)) scene.cameras.push_back(camera);
  }
  for (const CameraModel& camera : scene.cameras) {
    scene.views.push_back({&camera, *camera.Project(point) + Eigen::Vector2d(noise(rng), noise(rng))});
  }
  return scene;
}

void BM_Triangulate(benchmark::State& state) {
  const Scene scene = MakeScene(static_cast<int>(state.range(0)));
  const TriangulationOptions options;
  for (auto _ : state) {
    Result<Triangulation> result = Triangulate(options, scene.views);
    benchmark::DoNotOptimize(result);
  }
}
BENCHMARK(BM_Triangulate)->Arg(2)->Arg(4);

void BM_FitPlane(benchmark::State& state) {
  std::mt19937_64 rng(43);
  std::normal_distribution<double> noise(0.0, 0.001);
  std::vector<Eigen::Vector3d> points;
  const Eigen::Vector3d normal = Eigen::Vector3d(0.2, 0.9, 0.3).normalized();
  const Eigen::Vector3d u = normal.unitOrthogonal(), v = normal.cross(u);
  for (int i = 0; i < state.range(0); ++i) {
    const double a = 2.0 * M_PI * i / static_cast<double>(state.range(0));
    points.push_back(Eigen::Vector3d(0.1, -0.3, 0.4) + 0.075 * std::cos(a) * u +
                     0.090 * std::sin(a) * v + noise(rng) * normal);
  }
  for (auto _ : state) {
    std::optional<PlaneFit> fit = FitPlane(points);
    benchmark::DoNotOptimize(fit);
  }
}
BENCHMARK(BM_FitPlane)->Arg(50);

}  // namespace
}  // namespace ttv
