// Speed of the stroke classifier's network (racket seed paper section 3.4, 180-128-5): one
// window's class probabilities (the target is <= 20 us), a batch per window, and one training
// epoch on 1000 windows (800 trained, the defaults); and the online classifier (stroke/online.h):
// a window resampled from the pose history, the whole classification at a swing's peak (window,
// gate and classifier), and one ordinary frame's update. Single-threaded (Eigen without OpenMP).
// Run: build-bench/server/stroke/stroke_benchmark
#include <benchmark/benchmark.h>

#include <cmath>
#include <random>
#include <vector>

#include "stroke/contact.h"
#include "stroke/mlp.h"
#include "stroke/online.h"
#include "stroke/window.h"

namespace ttv::stroke {
namespace {

Eigen::MatrixXf RandomMatrix(std::mt19937_64& rng, int rows, int cols, float low, float high) {
  Eigen::MatrixXf m(rows, cols);
  for (Eigen::Index k = 0; k < m.size(); ++k) {
    m.data()[k] = low + (high - low) * static_cast<float>(rng() >> 40) * 0x1p-24f;
  }
  return m;
}

Mlp Model() {
  std::mt19937_64 rng(1);
  const MlpShape shape;
  Mlp model = Mlp::Create(shape, 1).value();
  model.mutable_parameters()->b1 = RandomMatrix(rng, shape.hidden, 1, -0.1f, 0.1f);
  if (!model
           .SetNormalization(RandomMatrix(rng, shape.inputs, 1, -1, 1),
                             RandomMatrix(rng, shape.inputs, 1, 0.5f, 2))
           .ok()) {
    std::abort();
  }
  return model;
}

void BM_Predict(benchmark::State& state) {
  const Mlp model = Model();
  std::mt19937_64 rng(2);
  const Eigen::VectorXf x = RandomMatrix(rng, model.shape().inputs, 1, -3, 3);
  for (auto _ : state) {
    Eigen::VectorXf p = model.Predict(x);
    benchmark::DoNotOptimize(p.data());
    benchmark::ClobberMemory();
  }
}
BENCHMARK(BM_Predict);

// Per window in items_per_second.
void BM_PredictBatch(benchmark::State& state) {
  const Mlp model = Model();
  std::mt19937_64 rng(3);
  const Eigen::MatrixXf x =
      RandomMatrix(rng, model.shape().inputs, static_cast<int>(state.range(0)), -3, 3);
  for (auto _ : state) {
    Eigen::MatrixXf p = model.PredictBatch(x);
    benchmark::DoNotOptimize(p.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * state.range(0));
}
BENCHMARK(BM_PredictBatch)->Arg(200);

void BM_TrainEpoch(benchmark::State& state) {
  std::mt19937_64 rng(4);
  const MlpShape shape;
  const Eigen::MatrixXf x = RandomMatrix(rng, shape.inputs, 1000, -1, 1);
  std::vector<int> labels(1000);
  for (int i = 0; i < 1000; ++i) labels[i] = i % shape.classes;
  TrainOptions options;
  options.epochs = 1;
  for (auto _ : state) {
    Result<TrainedMlp> trained = Train(shape, options, x, labels);
    benchmark::DoNotOptimize(trained.ok());
  }
  state.SetItemsProcessed(state.iterations() * 800);
}
BENCHMARK(BM_TrainEpoch)->Unit(benchmark::kMillisecond);

// A second of poses at 150 fps: a swing through (-2, -0.2, 0.2) peaking at 4 m/s at t = 0.6 s.
std::vector<PoseSample> SwingPoses() {
  std::vector<PoseSample> poses;
  for (int k = 0; k < 150; ++k) {
    const double t = k / 150.0, tau = t - 0.6;
    const double travel = tau < 0 ? 4.0 * tau + 0.5 * 20.0 * tau * tau * (tau > -0.2) : 4.0 * tau - 20.0 * tau * tau;
    PoseSample p;
    p.timestamp_ns = static_cast<int64_t>(t * 1e9);
    p.position = Eigen::Vector3d(-2.0 + travel, -0.2, 0.2);
    p.normal = Eigen::Vector3d(std::cos(tau), std::sin(tau), 0.0).normalized();
    poses.push_back(p);
  }
  return poses;
}

void BM_MakeWindow(benchmark::State& state) {
  const std::vector<PoseSample> poses = SwingPoses();
  const WindowOptions options;
  for (auto _ : state) {
    std::optional<Eigen::VectorXf> w = MakeWindow(options, poses, poses[90].timestamp_ns + 1234567);
    benchmark::DoNotOptimize(w->data());
  }
}
BENCHMARK(BM_MakeWindow);

Mlp Gate() {
  MlpShape shape;
  shape.hidden = 32;
  shape.classes = 2;
  return Mlp::Create(shape, 2).value();
}

// Window, gate and classifier, as at a confirmed swing peak (the inference target: <= 20 us).
void BM_ClassifyWindow(benchmark::State& state) {
  const std::vector<PoseSample> poses = SwingPoses();
  const Mlp model = Model(), gate = Gate();
  const WindowOptions options;
  for (auto _ : state) {
    const std::optional<Eigen::VectorXf> w = MakeWindow(options, poses, poses[90].timestamp_ns + 1234567);
    const Eigen::VectorXf g = gate.Predict(*w);
    Eigen::VectorXf p = model.Predict(*w);
    benchmark::DoNotOptimize(g.data());
    benchmark::DoNotOptimize(p.data());
  }
}
BENCHMARK(BM_ClassifyWindow);

// As shipped since issue 27: the gate on the 6D window, the classifier (10-128-5) on the
// contact's quantities measured from the poses around the peak, and the quantities published
// with the event (measured once more). The inference target: <= 20 us per decision.
void BM_ClassifyContact(benchmark::State& state) {
  const std::vector<PoseSample> poses = SwingPoses();
  MlpShape shape;
  shape.inputs = kContactFeatures;
  const Mlp model = Mlp::Create(shape, 3).value(), gate = Gate();
  WindowOptions window, contact;
  contact.features = WindowFeatures::kContact;
  const int64_t peak = poses[90].timestamp_ns + 1234567;
  for (auto _ : state) {
    const std::optional<Eigen::VectorXf> w = MakeWindow(window, poses, peak);
    const Eigen::VectorXf g = gate.Predict(*w);
    const std::optional<Eigen::VectorXf> c = MakeWindow(contact, poses, peak);
    Eigen::VectorXf p = model.Predict(*c);
    std::optional<ContactQuantities> q = MeasureContact(ContactOptions{}, poses, peak);
    benchmark::DoNotOptimize(g.data());
    benchmark::DoNotOptimize(p.data());
    benchmark::DoNotOptimize(q);
  }
}
BENCHMARK(BM_ClassifyContact);

// The classifier's cost per frame over a whole swing (mostly speed updates; one classification).
void BM_ClassifierFrame(benchmark::State& state) {
  const std::vector<PoseSample> poses = SwingPoses();
  StrokeClassifierOptions options;
  options.gate_threshold = 0.0;
  int64_t frames = 0;
  for (auto _ : state) {
    state.PauseTiming();
    std::unique_ptr<StrokeClassifier> classifier = StrokeClassifier::Create(options, Model(), Gate()).value();
    state.ResumeTiming();
    for (size_t k = 0; k < poses.size(); ++k) {
      std::optional<StrokeEvent> e = classifier->Update(k, poses[k].timestamp_ns, &poses[k], nullptr);
      benchmark::DoNotOptimize(e);
    }
    frames += static_cast<int64_t>(poses.size());
  }
  state.SetItemsProcessed(frames);
}
BENCHMARK(BM_ClassifierFrame)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace ttv::stroke
