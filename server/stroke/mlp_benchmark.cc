// Speed of the stroke classifier's network (racket seed paper section 3.4, 180-128-5): one
// window's class probabilities (the target is <= 20 us), a batch per window, and one training
// epoch on 1000 windows (800 trained, the defaults). Single-threaded (Eigen without OpenMP).
// Run: build-bench/server/stroke/stroke_benchmark
#include <benchmark/benchmark.h>

#include <random>

#include "stroke/mlp.h"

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

}  // namespace
}  // namespace ttv::stroke
