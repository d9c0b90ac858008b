#include "stroke/mlp.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <Eigen/QR>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

namespace ttv::stroke {
namespace {

namespace fs = std::filesystem;

// Test data from std::mt19937_64 with explicit mappings, so that it is the same with any
// standard library.
double Uniform(std::mt19937_64& rng, double low, double high) {
  return low + (high - low) * static_cast<double>(rng() >> 11) * 0x1p-53;
}

double Normal(std::mt19937_64& rng) {
  const double u1 = 1.0 - Uniform(rng, 0.0, 1.0);  // (0, 1]
  const double u2 = Uniform(rng, 0.0, 1.0);
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * M_PI * u2);
}

Eigen::MatrixXf RandomMatrix(std::mt19937_64& rng, int rows, int cols, double low, double high) {
  Eigen::MatrixXf m(rows, cols);
  for (int c = 0; c < cols; ++c) {
    for (int r = 0; r < rows; ++r) m(r, c) = static_cast<float>(Uniform(rng, low, high));
  }
  return m;
}

struct Dataset {
  Eigen::MatrixXf x;
  std::vector<int> labels;
};

// Stroke-like windows: 30 frames x 6 channels, each class a smooth mean trajectory per channel
// (class-dependent frequency and phase), unit-variance noise, and per-channel offsets and units
// as different as metres and unit-vector components, so that the normalisation matters.
Dataset StrokeLikeData(int per_class, uint64_t seed) {
  constexpr int kFrames = 30;
  constexpr int kChannels = 6;
  constexpr int kClasses = 5;
  constexpr double kAmplitude = 0.5;
  const double offset[kChannels] = {1.2, -0.5, 0.8, 0.0, 0.0, 1.0};
  const double unit[kChannels] = {0.05, 0.1, 0.02, 1.0, 1.0, 0.5};
  std::mt19937_64 rng(seed);
  Dataset data;
  data.x.resize(kFrames * kChannels, per_class * kClasses);
  for (int i = 0; i < per_class * kClasses; ++i) {
    const int k = i % kClasses;
    data.labels.push_back(k);
    for (int f = 0; f < kFrames; ++f) {
      for (int v = 0; v < kChannels; ++v) {
        const double mean =
            kAmplitude * std::sin(2.0 * M_PI * (1 + (k + v) % 3) * f / kFrames + 1.3 * k * (v + 1));
        data.x(f * kChannels + v, i) =
            static_cast<float>(offset[v] + unit[v] * (mean + Normal(rng)));
      }
    }
  }
  return data;
}

// XOR of two coordinates in [-1, 1] (label: same sign), embedded linearly in `inputs` values
// with a little noise. No linear classifier does much better than chance.
Dataset XorData(int n, int inputs, uint64_t seed) {
  std::mt19937_64 rng(seed);
  Eigen::MatrixXf embedding(inputs, 2);
  for (int c = 0; c < 2; ++c) {
    for (int r = 0; r < inputs; ++r) embedding(r, c) = static_cast<float>(Normal(rng));
  }
  Dataset data;
  data.x.resize(inputs, n);
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector2f u(static_cast<float>(Uniform(rng, -1, 1)),
                            static_cast<float>(Uniform(rng, -1, 1)));
    data.labels.push_back(u.x() * u.y() > 0.f ? 1 : 0);
    data.x.col(i) = embedding * u;
    for (int r = 0; r < inputs; ++r) data.x(r, i) += static_cast<float>(0.05 * Normal(rng));
  }
  return data;
}

Dataset Columns(const Dataset& data, int begin, int n) {
  return {data.x.middleCols(begin, n),
          std::vector<int>(data.labels.begin() + begin, data.labels.begin() + begin + n)};
}

// Least squares on +-1 targets with a bias, fitted on `train`: the accuracy of that linear
// classifier on `test`.
double LinearAccuracy(const Dataset& train, const Dataset& test) {
  const auto design = [](const Dataset& data) {
    Eigen::MatrixXd d(data.x.cols(), data.x.rows() + 1);
    d << data.x.cast<double>().transpose(), Eigen::VectorXd::Ones(data.x.cols());
    return d;
  };
  Eigen::VectorXd target(train.x.cols());
  for (Eigen::Index i = 0; i < target.size(); ++i) target[i] = train.labels[i] == 1 ? 1.0 : -1.0;
  const Eigen::VectorXd w = design(train).colPivHouseholderQr().solve(target);
  const Eigen::VectorXd score = design(test) * w;
  int correct = 0;
  for (Eigen::Index i = 0; i < score.size(); ++i) {
    correct += (score[i] > 0) == (test.labels[i] == 1);
  }
  return static_cast<double>(correct) / static_cast<double>(score.size());
}

bool SameParameters(const Mlp& a, const Mlp& b) {
  const MlpParameters& p = a.parameters();
  const MlpParameters& q = b.parameters();
  return a.shape() == b.shape() && p.w1 == q.w1 && p.b1 == q.b1 && p.w2 == q.w2 && p.b2 == q.b2 &&
         a.input_offset() == b.input_offset() && a.input_scale() == b.input_scale();
}

TEST(MlpShape, CheckNamesTheField) {
  EXPECT_TRUE(MlpShape().Check().ok());
  EXPECT_EQ(MlpShape().ToString(), "180-128-5");
  EXPECT_EQ((MlpShape{0, 128, 5}).Check().field(), "inputs");
  EXPECT_EQ((MlpShape{180, 0, 5}).Check().field(), "hidden");
  EXPECT_EQ((MlpShape{180, 128, 1}).Check().field(), "classes");
  EXPECT_FALSE(Mlp::Create(MlpShape{180, 128, 1}).ok());
}

TEST(TrainOptions, CheckNamesTheField) {
  EXPECT_TRUE(TrainOptions().Check().ok());
  const auto field = [](void (*edit)(TrainOptions*)) {
    TrainOptions options;
    edit(&options);
    return options.Check().field();
  };
  EXPECT_EQ(field([](TrainOptions* o) { o->epochs = 0; }), "epochs");
  EXPECT_EQ(field([](TrainOptions* o) { o->batch_size = 0; }), "batch_size");
  EXPECT_EQ(field([](TrainOptions* o) { o->learning_rate = 0.f; }), "learning_rate");
  EXPECT_EQ(field([](TrainOptions* o) { o->learning_rate = NAN; }), "learning_rate");
  EXPECT_EQ(field([](TrainOptions* o) { o->beta1 = 1.f; }), "beta1");
  EXPECT_EQ(field([](TrainOptions* o) { o->beta2 = -0.1f; }), "beta2");
  EXPECT_EQ(field([](TrainOptions* o) { o->epsilon = 0.f; }), "epsilon");
  EXPECT_EQ(field([](TrainOptions* o) { o->dropout = 1.f; }), "dropout");
  EXPECT_EQ(field([](TrainOptions* o) { o->dropout = -0.1f; }), "dropout");
  EXPECT_EQ(field([](TrainOptions* o) { o->validation_fraction = 1.f; }), "validation_fraction");
  EXPECT_EQ(field([](TrainOptions* o) { o->min_input_std = 0.f; }), "min_input_std");

  TrainOptions bad;
  bad.batch_size = -3;
  const Dataset data = XorData(10, 4, 1);
  const Result<TrainedMlp> trained = Train(MlpShape{4, 3, 2}, bad, data.x, data.labels);
  ASSERT_FALSE(trained.ok());
  EXPECT_EQ(trained.status().field(), "batch_size");
  EXPECT_EQ(trained.status().ToString(), "batch_size: must be >= 1, got -3");
}

TEST(Mlp, TrainRejectsBadData) {
  const Dataset data = XorData(10, 4, 1);
  const MlpShape shape{4, 3, 2};
  const TrainOptions options;
  const auto message = [&](const Eigen::MatrixXf& x, const std::vector<int>& labels) {
    const Result<TrainedMlp> trained = Train(shape, options, x, labels);
    return trained.ok() ? std::string("ok") : trained.status().message();
  };
  EXPECT_EQ(message(data.x.topRows(3), data.labels), "samples have 3 values, the model takes 4");
  EXPECT_EQ(message(data.x.leftCols(9), data.labels), "9 samples but 10 labels");
  std::vector<int> labels = data.labels;
  labels[7] = 2;
  EXPECT_EQ(message(data.x, labels), "label 2 of sample 7 is not in 0..1");
  Eigen::MatrixXf x = data.x;
  x(2, 5) = NAN;
  EXPECT_EQ(message(x, data.labels), "the samples have non-finite values");
  EXPECT_EQ(message(Eigen::MatrixXf(4, 0), {}), "no training samples");
}

// Glorot-uniform initialisation: limits, zero biases, identity normalisation, seeded.
TEST(Mlp, CreateIsGlorotUniformAndSeeded) {
  const MlpShape shape;
  const Mlp a = Mlp::Create(shape, 5).value();
  const Mlp b = Mlp::Create(shape, 5).value();
  const Mlp c = Mlp::Create(shape, 6).value();
  EXPECT_TRUE(SameParameters(a, b));
  EXPECT_FALSE(SameParameters(a, c));
  const float limit1 = std::sqrt(6.f / (180 + 128));
  const float limit2 = std::sqrt(6.f / (128 + 5));
  EXPECT_LE(a.parameters().w1.cwiseAbs().maxCoeff(), limit1);
  EXPECT_GT(a.parameters().w1.cwiseAbs().maxCoeff(), 0.99f * limit1);
  EXPECT_NEAR(a.parameters().w1.mean(), 0.f, 0.01f);
  EXPECT_LE(a.parameters().w2.cwiseAbs().maxCoeff(), limit2);
  EXPECT_TRUE(a.parameters().b1.isZero(0.f));
  EXPECT_TRUE(a.parameters().b2.isZero(0.f));
  EXPECT_TRUE(a.input_offset().isZero(0.f));
  EXPECT_TRUE(a.input_scale().isOnes(0.f));
}

TEST(Mlp, PredictIsSoftmaxAndMatchesTheBatch) {
  std::mt19937_64 rng(3);
  Mlp model = Mlp::Create(MlpShape(), 2).value();
  model.mutable_parameters()->b1 = RandomMatrix(rng, 128, 1, -0.2, 0.2);
  model.mutable_parameters()->b2 = RandomMatrix(rng, 5, 1, -0.2, 0.2);
  ASSERT_TRUE(
      model.SetNormalization(RandomMatrix(rng, 180, 1, -1, 1), RandomMatrix(rng, 180, 1, 0.5, 2))
          .ok());
  const Eigen::MatrixXf x = RandomMatrix(rng, 180, 7, -3, 3);
  const Eigen::MatrixXf batch = model.PredictBatch(x);
  ASSERT_EQ(batch.rows(), 5);
  ASSERT_EQ(batch.cols(), 7);
  for (int i = 0; i < 7; ++i) {
    const Eigen::VectorXf p = model.Predict(x.col(i));
    ASSERT_EQ(p.size(), 5);
    EXPECT_NEAR(p.sum(), 1.f, 1e-6f);
    EXPECT_GE(p.minCoeff(), 0.f);
    EXPECT_LT((p - batch.col(i)).cwiseAbs().maxCoeff(), 1e-6f);
  }
}

// The reference: the same network in double, written independently of mlp.cc.
struct DoubleNet {
  Eigen::MatrixXd w1;
  Eigen::VectorXd b1;
  Eigen::MatrixXd w2;
  Eigen::VectorXd b2;
  Eigen::VectorXd offset;
  Eigen::VectorXd scale;

  double Loss(const Eigen::MatrixXd& x,
              const std::vector<int>& labels,
              const Eigen::MatrixXd* mask) const {
    double loss = 0.0;
    for (Eigen::Index i = 0; i < x.cols(); ++i) {
      const Eigen::VectorXd normalized = (x.col(i) - offset).cwiseProduct(scale);
      Eigen::VectorXd h = (w1 * normalized + b1).cwiseMax(0.0);
      if (mask != nullptr) h = h.cwiseProduct(mask->col(i));
      const Eigen::VectorXd z = w2 * h + b2;
      const double max = z.maxCoeff();
      loss += std::log((z.array() - max).exp().sum()) + max - z[labels[i]];
    }
    return loss / static_cast<double>(x.cols());
  }
};

// Central differences of the double reference against the analytic float gradient.
double MaxRelativeGradientError(const Mlp& model,
                                const Eigen::MatrixXf& x,
                                const std::vector<int>& labels,
                                const Eigen::MatrixXf* mask) {
  MlpParameters analytic;
  const float loss = LossAndGradient(model, x, labels, &analytic, mask);
  DoubleNet net{model.parameters().w1.cast<double>(), model.parameters().b1.cast<double>(),
                model.parameters().w2.cast<double>(), model.parameters().b2.cast<double>(),
                model.input_offset().cast<double>(),  model.input_scale().cast<double>()};
  const Eigen::MatrixXd xd = x.cast<double>();
  const Eigen::MatrixXd mask_d = mask != nullptr ? mask->cast<double>() : Eigen::MatrixXd();
  const Eigen::MatrixXd* mask_ptr = mask != nullptr ? &mask_d : nullptr;
  EXPECT_NEAR(loss, net.Loss(xd, labels, mask_ptr), 1e-5 * std::abs(loss));

  constexpr double kStep = 1e-5;
  double worst = 0.0;
  const auto check = [&](auto* values, const auto& gradient) {
    for (Eigen::Index k = 0; k < values->size(); ++k) {
      const double saved = values->data()[k];
      values->data()[k] = saved + kStep;
      const double plus = net.Loss(xd, labels, mask_ptr);
      values->data()[k] = saved - kStep;
      const double minus = net.Loss(xd, labels, mask_ptr);
      values->data()[k] = saved;
      const double numeric = (plus - minus) / (2.0 * kStep);
      const double a = gradient.data()[k];
      const double error = std::abs(a - numeric) / std::max({std::abs(a), std::abs(numeric), 1e-4});
      worst = std::max(worst, error);
    }
  };
  check(&net.w1, analytic.w1);
  check(&net.b1, analytic.b1);
  check(&net.w2, analytic.w2);
  check(&net.b2, analytic.b2);
  return worst;
}

TEST(Mlp, BackpropMatchesFiniteDifferences) {
  std::mt19937_64 rng(17);
  const MlpShape shape{6, 5, 3};
  Mlp model = Mlp::Create(shape, 4).value();
  model.mutable_parameters()->b1 = RandomMatrix(rng, 5, 1, -0.3, 0.3);
  model.mutable_parameters()->b2 = RandomMatrix(rng, 3, 1, -0.3, 0.3);
  ASSERT_TRUE(
      model.SetNormalization(RandomMatrix(rng, 6, 1, -1, 1), RandomMatrix(rng, 6, 1, 0.5, 2)).ok());
  const Eigen::MatrixXf x = RandomMatrix(rng, 6, 8, -2, 2);
  const std::vector<int> labels = {0, 2, 1, 2, 0, 1, 1, 2};

  // No pre-activation within the finite-difference step of the ReLU's kink.
  const Eigen::MatrixXf z1 =
      (model.parameters().w1 *
       ((x.colwise() - model.input_offset()).array().colwise() * model.input_scale().array())
           .matrix())
          .colwise() +
      model.parameters().b1;
  ASSERT_GT(z1.cwiseAbs().minCoeff(), 1e-3f);

  const double error = MaxRelativeGradientError(model, x, labels, nullptr);
  EXPECT_LT(error, 1e-3);
  // Inverted dropout at rate 0.5: units kept (x2) or dropped (0).
  Eigen::MatrixXf mask(5, 8);
  for (Eigen::Index k = 0; k < mask.size(); ++k) mask.data()[k] = (rng() & 1) ? 2.f : 0.f;
  const double error_dropout = MaxRelativeGradientError(model, x, labels, &mask);
  EXPECT_LT(error_dropout, 1e-3);
  std::cout << "6-5-3 gradient, max relative error: " << error << ", with dropout " << error_dropout
            << "\n";
}

TEST(Mlp, LearnsStrokeLikeClasses) {
  const Dataset data = StrokeLikeData(200, 11);  // as the paper: 200 windows per stroke type
  int epochs_seen = 0;
  const Result<TrainedMlp> trained =
      Train(MlpShape(), TrainOptions(), data.x, data.labels,
            [&](int epoch, int epochs, double loss, double validation_accuracy) {
              EXPECT_EQ(epoch, ++epochs_seen);
              EXPECT_EQ(epochs, 60);
              EXPECT_TRUE(std::isfinite(loss));
              EXPECT_TRUE(std::isfinite(validation_accuracy));
            });
  ASSERT_TRUE(trained.ok()) << trained.status().ToString();
  const TrainReport& report = trained->report;
  EXPECT_EQ(epochs_seen, 60);
  EXPECT_EQ(report.num_train, 800);
  EXPECT_EQ(report.num_validation, 200);
  ASSERT_EQ(report.train_loss.size(), 60u);
  ASSERT_EQ(report.train_accuracy.size(), 60u);
  ASSERT_EQ(report.validation_accuracy.size(), 60u);
  EXPECT_LT(report.train_loss.back(), 0.5 * report.train_loss.front());
  EXPECT_GE(report.final_validation_accuracy, 0.97);
  EXPECT_GE(report.final_train_accuracy, 0.97);
  EXPECT_EQ(report.validation_confusion.rows(), 5);
  EXPECT_EQ(report.validation_confusion.sum(), 200);
  // Stratified: 40 of each class held out.
  for (int k = 0; k < 5; ++k) EXPECT_EQ(report.validation_confusion.row(k).sum(), 40);
  std::cout << "stroke-like 5 classes, 800 + 200 windows, 60 epochs: " << report.wall_time_s
            << " s, train accuracy " << report.final_train_accuracy << ", validation "
            << report.final_validation_accuracy << "\n";

  // A test set the training never saw.
  const Dataset test = StrokeLikeData(100, 12);
  const Result<Evaluation> evaluation = Evaluate(trained->model, test.x, test.labels);
  ASSERT_TRUE(evaluation.ok());
  EXPECT_GE(evaluation->accuracy, 0.95);
  EXPECT_EQ(evaluation->confusion.sum(), 500);
  EXPECT_DOUBLE_EQ(evaluation->accuracy, evaluation->confusion.trace() / 500.0);
}

TEST(Mlp, HiddenLayerSolvesXor) {
  const Dataset data = XorData(2000, 180, 21);
  const Dataset train = Columns(data, 0, 1000);
  const Dataset test = Columns(data, 1000, 1000);
  TrainOptions options;
  options.epochs = 30;
  const Result<TrainedMlp> trained = Train(MlpShape{180, 128, 2}, options, train.x, train.labels);
  ASSERT_TRUE(trained.ok()) << trained.status().ToString();
  const double linear = LinearAccuracy(train, test);
  const double mlp = Evaluate(trained->model, test.x, test.labels)->accuracy;
  std::cout << "xor in 180 inputs, 1000 training samples: test accuracy linear " << linear
            << ", mlp " << mlp << " (" << trained->report.wall_time_s << " s)\n";
  EXPECT_LT(linear, 0.65);
  EXPECT_GE(mlp, 0.9);
  EXPECT_GE(trained->report.final_validation_accuracy, 0.9);
}

TEST(Mlp, NormalizationComesFromTheTrainingPart) {
  std::mt19937_64 rng(8);
  Eigen::MatrixXf x = RandomMatrix(rng, 3, 40, 0, 10);
  x.row(0).setConstant(3.f);
  std::vector<int> labels(40);
  for (int i = 0; i < 40; ++i) labels[i] = i % 2;
  TrainOptions options;
  options.epochs = 1;
  options.validation_fraction = 0.f;
  const Result<TrainedMlp> trained = Train(MlpShape{3, 4, 2}, options, x, labels);
  ASSERT_TRUE(trained.ok());
  const Mlp& model = trained->model;
  EXPECT_EQ(model.input_offset()[0], 3.f);
  EXPECT_FLOAT_EQ(model.input_scale()[0], 1.f / options.min_input_std);
  const Eigen::VectorXd row = x.row(1).transpose().cast<double>();
  const double mean = row.mean();
  const double std = std::sqrt((row.array() - mean).square().mean());
  EXPECT_FLOAT_EQ(model.input_offset()[1], static_cast<float>(mean));
  EXPECT_FLOAT_EQ(model.input_scale()[1], static_cast<float>(1.0 / std));
  EXPECT_EQ(trained->report.num_validation, 0);
  EXPECT_TRUE(std::isnan(trained->report.final_validation_accuracy));
  EXPECT_TRUE(std::isnan(trained->report.validation_accuracy[0]));
}

TEST(Mlp, TrainingIsDeterministic) {
  const Dataset data = StrokeLikeData(30, 5);
  TrainOptions options;
  options.epochs = 4;
  const MlpShape shape{180, 32, 5};
  const Result<TrainedMlp> a = Train(shape, options, data.x, data.labels);
  const Result<TrainedMlp> b = Train(shape, options, data.x, data.labels);
  options.seed = 2;
  const Result<TrainedMlp> c = Train(shape, options, data.x, data.labels);
  ASSERT_TRUE(a.ok() && b.ok() && c.ok());
  EXPECT_TRUE(SameParameters(a->model, b->model));
  EXPECT_EQ(a->report.train_loss, b->report.train_loss);
  EXPECT_EQ(a->report.validation_accuracy, b->report.validation_accuracy);
  EXPECT_FALSE(SameParameters(a->model, c->model));
  EXPECT_NE(a->model.parameters().w1, c->model.parameters().w1);
}

class TempDir {
 public:
  TempDir() {
    path_ = fs::temp_directory_path() / ("ttv_mlp_test_" + std::to_string(::getpid()));
    fs::create_directories(path_);
  }
  ~TempDir() { fs::remove_all(path_); }
  std::string File(const std::string& name) const { return (path_ / name).string(); }
  size_t NumFiles() const {
    return static_cast<size_t>(
        std::distance(fs::directory_iterator(path_), fs::directory_iterator()));
  }

 private:
  fs::path path_;
};

std::string ReadBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream out;
  out << in.rdbuf();
  return out.str();
}

void WriteBytes(const std::string& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary | std::ios::trunc) << bytes;
}

Mlp RandomModel(std::mt19937_64& rng, const MlpShape& shape) {
  Mlp model = Mlp::Create(shape, rng()).value();
  model.mutable_parameters()->b1 = RandomMatrix(rng, shape.hidden, 1, -1, 1);
  model.mutable_parameters()->b2 = RandomMatrix(rng, shape.classes, 1, -1, 1);
  EXPECT_TRUE(model
                  .SetNormalization(RandomMatrix(rng, shape.inputs, 1, -5, 5),
                                    RandomMatrix(rng, shape.inputs, 1, 0.1, 10))
                  .ok());
  return model;
}

TEST(Mlp, SaveLoadIsIdentical) {
  std::mt19937_64 rng(41);
  TempDir dir;
  const std::string path = dir.File("stroke.ttvmlp");
  for (int trial = 0; trial < 20; ++trial) {
    const MlpShape shape =
        trial == 0 ? MlpShape()
                   : MlpShape{1 + static_cast<int>(rng() % 40), 1 + static_cast<int>(rng() % 20),
                              2 + static_cast<int>(rng() % 6)};
    Mlp model = RandomModel(rng, shape);
    if (trial % 2 == 0) {
      std::vector<std::string> labels;
      for (int k = 0; k < shape.classes; ++k) labels.push_back("STROKE_TYPE_" + std::to_string(k));
      ASSERT_TRUE(model.SetLabels(labels).ok());
      model.set_provenance("ttvision train-stroke --seed 3 --data 'données/été'");
    }
    ASSERT_TRUE(model.Save(path).ok());
    EXPECT_EQ(dir.NumFiles(), 1u);  // no temporary file left
    const Result<Mlp> loaded = Mlp::Load(path, shape);
    ASSERT_TRUE(loaded.ok()) << loaded.status().ToString();
    EXPECT_TRUE(SameParameters(model, *loaded));
    EXPECT_EQ(loaded->labels(), model.labels());
    EXPECT_EQ(loaded->provenance(), model.provenance());
    for (int k = 0; k < 5; ++k) {
      const Eigen::VectorXf x = RandomMatrix(rng, shape.inputs, 1, -5, 5);
      EXPECT_EQ(model.Predict(x), loaded->Predict(x));
    }
    EXPECT_TRUE(Mlp::Load(path).ok());
  }
  // 180-128-5 with no labels and no provenance: the size of the format.
  ASSERT_TRUE(Mlp::Create(MlpShape()).value().Save(path).ok());
  EXPECT_EQ(fs::file_size(path), 40u + 4u * (2 * 180 + 128 * 180 + 128 + 5 * 128 + 5));
}

TEST(Mlp, SetLabelsChecksTheCount) {
  Mlp model = Mlp::Create(MlpShape()).value();
  EXPECT_FALSE(model.SetLabels({"a", "b"}).ok());
  EXPECT_TRUE(model.SetLabels({}).ok());
  EXPECT_EQ(model.SetNormalization(Eigen::VectorXf::Zero(3), Eigen::VectorXf::Ones(3)).message(),
            "normalisation has 3 offsets and 3 scales, the model takes 180");
}

class MlpFileErrors : public ::testing::Test {
 protected:
  void SetUp() override {
    std::mt19937_64 rng(7);
    Mlp model = RandomModel(rng, MlpShape());
    ASSERT_TRUE(
        model
            .SetLabels({"STROKE_TYPE_COUNTER_HIT", "STROKE_TYPE_LEFT_SPIN",
                        "STROKE_TYPE_RIGHT_SPIN", "STROKE_TYPE_TOP_SPIN", "STROKE_TYPE_BACK_SPIN"})
            .ok());
    model.set_provenance("mlp_test");
    ASSERT_TRUE(model.Save(good_).ok());
    bytes_ = ReadBytes(good_);
  }
  // Writes `bytes` to bad_ and returns Load's message ("ok" if it loads).
  std::string LoadMessage(const std::string& bytes, const MlpShape& expected = MlpShape()) {
    WriteBytes(bad_, bytes);
    const Result<Mlp> loaded = Mlp::Load(bad_, expected);
    return loaded.ok() ? "ok" : loaded.status().message();
  }

  TempDir dir_;
  const std::string good_ = dir_.File("good.ttvmlp");
  const std::string bad_ = dir_.File("bad.ttvmlp");
  std::string bytes_;
};

TEST_F(MlpFileErrors, MissingFile) {
  const Result<Mlp> loaded = Mlp::Load(dir_.File("none.ttvmlp"), MlpShape());
  ASSERT_FALSE(loaded.ok());
  EXPECT_EQ(loaded.status().code(), StatusCode::kNotFound);
  EXPECT_NE(loaded.status().message().find("none.ttvmlp"), std::string::npos);
}

TEST_F(MlpFileErrors, BadMagic) {
  std::string bytes = bytes_;
  bytes[3] = 'X';
  EXPECT_EQ(LoadMessage(bytes), bad_ + ": not a ttvision model (bad magic)");
  EXPECT_EQ(LoadMessage("camera_model: pinhole\n"), bad_ + ": not a ttvision model (bad magic)");
}

TEST_F(MlpFileErrors, UnsupportedVersion) {
  std::string bytes = bytes_;
  bytes[8] = 2;
  EXPECT_EQ(LoadMessage(bytes),
            bad_ + ": unsupported format version 2 (this build reads version 1)");
}

TEST_F(MlpFileErrors, Truncated) {
  const size_t size = bytes_.size();
  EXPECT_EQ(LoadMessage(bytes_.substr(0, size - 1)),
            StrCat(bad_, ": truncated: expected ", size, " bytes, found ", size - 1));
  EXPECT_EQ(LoadMessage(bytes_.substr(0, size / 2)),
            StrCat(bad_, ": truncated: expected ", size, " bytes, found ", size / 2));
  EXPECT_EQ(LoadMessage(""), bad_ + ": truncated: expected at least 40 bytes, found 0");
  EXPECT_EQ(LoadMessage(bytes_.substr(0, 6)),
            bad_ + ": truncated: expected at least 40 bytes, found 6");
  EXPECT_EQ(LoadMessage(bytes_.substr(0, 30)),
            bad_ + ": truncated: expected at least 40 bytes, found 30");
  // Inside the first label (4 bytes of count, 4 of length, 23 of text).
  EXPECT_EQ(LoadMessage(bytes_.substr(0, 40)),
            bad_ + ": truncated: expected at least 63 bytes, found 40");
  for (size_t n = 0; n < size; n += size / 25 + 1) {
    const std::string message = LoadMessage(bytes_.substr(0, n));
    EXPECT_EQ(message.rfind(bad_ + ": truncated: expected ", 0), 0u) << n << ": " << message;
  }
}

TEST_F(MlpFileErrors, FlippedByteFailsTheChecksum) {
  std::string bytes = bytes_;
  bytes[bytes.size() / 2] ^= 0x10;
  const std::string message = LoadMessage(bytes);
  EXPECT_EQ(message.rfind(bad_ + ": checksum mismatch (stored 0x", 0), 0u) << message;
  EXPECT_NE(message.find("the file is corrupt"), std::string::npos);
  // In the provenance, and in the checksum itself.
  bytes = bytes_;
  bytes[bytes_.find("mlp_test")] = 'M';
  EXPECT_EQ(LoadMessage(bytes).rfind(bad_ + ": checksum mismatch", 0), 0u);
  bytes = bytes_;
  bytes.back() ^= 1;
  EXPECT_EQ(LoadMessage(bytes).rfind(bad_ + ": checksum mismatch", 0), 0u);
  EXPECT_EQ(LoadMessage(bytes_ + "x").rfind(bad_ + ": checksum mismatch", 0), 0u) << "trailing";
}

// A bit error in any byte of a small model's file is caught; in the floats and the checksum it is
// a checksum mismatch.
TEST(MlpFile, EveryFlippedBitFails) {
  std::mt19937_64 rng(9);
  Mlp model = RandomModel(rng, MlpShape{3, 2, 2});
  ASSERT_TRUE(model.SetLabels({"a", "bc"}).ok());
  model.set_provenance("p");
  TempDir dir;
  const std::string path = dir.File("small.ttvmlp");
  ASSERT_TRUE(model.Save(path).ok());
  const std::string bytes = ReadBytes(path);
  const size_t floats_begin = 8 + 4 + 12 + 4 + (4 + 1) + (4 + 2) + (4 + 1);
  for (size_t i = 0; i < bytes.size(); ++i) {
    const int bit = static_cast<int>(i % 8);
    std::string flipped = bytes;
    flipped[i] ^= static_cast<char>(1 << bit);
    WriteBytes(path, flipped);
    const Result<Mlp> loaded = Mlp::Load(path);
    ASSERT_FALSE(loaded.ok()) << "byte " << i << " bit " << bit;
    if (i >= floats_begin) {
      EXPECT_EQ(loaded.status().message().rfind(path + ": checksum mismatch", 0), 0u)
          << "byte " << i << ": " << loaded.status().message();
    }
  }
}

TEST_F(MlpFileErrors, UnexpectedShape) {
  ASSERT_TRUE(Mlp::Create(MlpShape{180, 64, 5}).value().Save(bad_).ok());
  const Result<Mlp> loaded = Mlp::Load(bad_, MlpShape());
  ASSERT_FALSE(loaded.ok());
  EXPECT_EQ(loaded.status().message(), bad_ + ": model has 180-64-5, expected 180-128-5");
  EXPECT_TRUE(Mlp::Load(bad_, MlpShape{180, 64, 5}).ok());
  EXPECT_EQ(LoadMessage(bytes_), "ok");
}

TEST(Mlp, SaveRefusesNonFiniteWeights) {
  Mlp model = Mlp::Create(MlpShape{3, 2, 2}).value();
  model.mutable_parameters()->w2(1, 0) = NAN;
  TempDir dir;
  const Status status = model.Save(dir.File("nan.ttvmlp"));
  EXPECT_FALSE(status.ok());
  EXPECT_NE(status.message().find("non-finite"), std::string::npos);
  EXPECT_EQ(dir.NumFiles(), 0u);
}

}  // namespace
}  // namespace ttv::stroke
