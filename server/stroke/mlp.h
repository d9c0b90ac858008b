// The stroke classifier's neural network, racket seed paper section 3.4: a 30-frame window of
// racket poses, 6 values a frame (x, y, z, a, b, c), flattened frame-major into 180 inputs
// (input i = frame (i / 6), value (i % 6)), then
//   Dense 128, ReLU (eq. 19) -> Dropout 0.2 (training only) -> Dense 5, softmax
// over the five stroke types. Shapes other than 180-128-5 are allowed (MlpShape).
//
// - Model: an input normalisation x' = (x - input_offset) * input_scale, per input, then
//   h = ReLU(W1 x' + b1) and p = softmax(W2 h + b2); W1 is hidden x inputs (row j: hidden unit
//   j's weights, the transpose of a Keras kernel), W2 classes x hidden. float32, Eigen.
//   Untrained (Mlp::Create): Glorot-uniform weights, zero biases, offset 0 and scale 1.
// - Data: a batch is an inputs x n matrix, one sample per column; labels are class indices
//   0..classes-1, one per column.
// - Training (Train): the samples are split into a training and a validation part, stratified
//   per class and deterministic from the seed; the normalisation is set from the training
//   part (offset = its mean, scale = 1 / max(std, min_input_std), population std); then Adam
//   (the Keras form: lr_t = lr sqrt(1 - beta2^t) / (1 - beta1^t),
//   w -= lr_t m / (sqrt(v) + epsilon)) on the mean sparse categorical cross-entropy of
//   mini-batches, the training part shuffled every epoch, with inverted dropout on the hidden
//   layer (kept units are scaled by 1 / (1 - dropout)). The model after the last epoch is
//   returned. Deterministic: the same data, shape and options give bit-identical weights on
//   the same build; single-threaded (Eigen without OpenMP); random numbers come from
//   std::mt19937_64 with this file's own mappings, so they do not depend on the standard
//   library.
// - File (Mlp::Save, Mlp::Load), all integers and floats little-endian:
//     magic "TTVMLP\0\1" (8 bytes), uint32 format version (1),
//     uint32 inputs, hidden, classes,
//     uint32 label count (0 or classes), each label: uint32 byte length + UTF-8 bytes,
//     uint32 provenance byte length + UTF-8 bytes,
//     float32 input_offset[inputs], input_scale[inputs],
//     float32 W1[hidden][inputs] (row-major), b1[hidden], W2[classes][hidden], b2[classes],
//     uint64 FNV-1a (64-bit) checksum of all the bytes before it.
//   Save writes a temporary file beside the target and renames it over it. Load's errors name
//   the file and the problem (not a ttvision model, unsupported version, truncated with the
//   byte counts, checksum mismatch, unexpected shape).
//
// An Mlp is a value; Predict is const and may run on many threads at once.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include "core/status.h"

namespace ttv::stroke {

struct MlpShape {
  int inputs = 180;  // 30 frames x (x, y, z, a, b, c)
  int hidden = 128;
  int classes = 5;  // counter hit, left spin, right spin, top spin, back spin

  bool operator==(const MlpShape&) const = default;
  // "180-128-5".
  std::string ToString() const;
  // inputs and hidden in [1, 2^20], classes in [2, 2^16].
  Status Check() const;
};

// The trainable parameters, or a gradient or Adam moment of the same shapes.
struct MlpParameters {
  Eigen::MatrixXf w1;  // hidden x inputs
  Eigen::VectorXf b1;  // hidden
  Eigen::MatrixXf w2;  // classes x hidden
  Eigen::VectorXf b2;  // classes

  // All four with the sizes of `shape`, filled with zeros.
  static MlpParameters Zero(const MlpShape& shape);
};

class Mlp {
 public:
  // An untrained model (header comment): Glorot-uniform weights drawn from `seed`.
  static Result<Mlp> Create(const MlpShape& shape, uint64_t seed = 1);

  // Class probabilities (classes values, summing to 1) of one sample of `inputs` values; no
  // dropout. Aborts if x.size() != inputs.
  Eigen::VectorXf Predict(const Eigen::VectorXf& x) const;
  // The same for an inputs x n batch: classes x n, one column per sample. Matches Predict to
  // float rounding (a matrix product instead of n matrix-vector products).
  Eigen::MatrixXf PredictBatch(const Eigen::MatrixXf& x) const;

  const MlpShape& shape() const { return shape_; }
  const MlpParameters& parameters() const { return parameters_; }
  // The sizes must stay those of shape().
  MlpParameters* mutable_parameters() { return &parameters_; }

  const Eigen::VectorXf& input_offset() const { return input_offset_; }
  const Eigen::VectorXf& input_scale() const { return input_scale_; }
  // Both of `inputs` finite values.
  Status SetNormalization(const Eigen::VectorXf& offset, const Eigen::VectorXf& scale);

  // Class names, e.g. "STROKE_TYPE_COUNTER_HIT"; empty or one per class.
  const std::vector<std::string>& labels() const { return labels_; }
  Status SetLabels(std::vector<std::string> labels);
  // Free text, e.g. the command line that made the model; may be empty.
  const std::string& provenance() const { return provenance_; }
  void set_provenance(std::string provenance) { provenance_ = std::move(provenance); }

  // Writes the file format of the header comment atomically.
  Status Save(const std::string& path) const;
  // Reads a model and refuses one whose shape is not `expected`
  // ("<path>: model has 180-64-5, expected 180-128-5").
  static Result<Mlp> Load(const std::string& path, const MlpShape& expected);
  // Reads a model of any (valid) shape.
  static Result<Mlp> Load(const std::string& path);

 private:
  explicit Mlp(const MlpShape& shape);
  // The file's contents; `path` only names it in errors. `expected` may be null.
  static Result<Mlp> Parse(const std::string& path,
                           std::string_view data,
                           const MlpShape* expected);

  MlpShape shape_;
  MlpParameters parameters_;
  Eigen::VectorXf input_offset_;
  Eigen::VectorXf input_scale_;
  std::vector<std::string> labels_;
  std::string provenance_;
};

// The mean sparse categorical cross-entropy of a batch (x: inputs x n, normalised by the
// model; labels: n class indices) and, if `gradient` is not null, its gradient with respect to
// every parameter (resized as needed). `dropout_mask`, if not null, is hidden x n and multiplies
// the hidden activations (0 or 1 / (1 - rate) in training); null: no dropout. Train's backward
// pass; exposed for finite-difference checks. The batch must be valid (aborts otherwise).
float LossAndGradient(const Mlp& model,
                      const Eigen::MatrixXf& x,
                      const std::vector<int>& labels,
                      MlpParameters* gradient,
                      const Eigen::MatrixXf* dropout_mask = nullptr);

struct TrainOptions {
  int epochs = 60;
  int batch_size = 32;  // the last batch of an epoch may be smaller
  float learning_rate = 1e-3f;
  float beta1 = 0.9f;
  float beta2 = 0.999f;
  float epsilon = 1e-7f;
  float dropout = 0.2f;  // the rate of hidden units set to zero in training, in [0, 1)
  // The share of each class held out for validation (rounded per class, at least one sample of
  // a class stays in training); 0: no validation part.
  float validation_fraction = 0.2f;
  uint64_t seed = 1;  // initial weights, split, shuffles and dropout masks
  // The floor of the std in the input normalisation's scale = 1 / max(std, min_input_std), in
  // input units; inputs that are (near) constant in the training part are centred, not blown up.
  float min_input_std = 1e-3f;

  Status Check() const;
};

struct TrainReport {
  // Per epoch: the mean loss and the accuracy over the epoch's mini-batches (with dropout, as
  // the weights changed during the epoch, as Keras reports them), and the validation accuracy
  // after the epoch (NaN without a validation part).
  std::vector<double> train_loss;
  std::vector<double> train_accuracy;
  std::vector<double> validation_accuracy;
  // The returned model on each part, no dropout (validation: NaN without a validation part).
  double final_train_accuracy = 0.0;
  double final_validation_accuracy = 0.0;
  // On the validation part: rows the true class, columns the predicted one (classes x classes).
  Eigen::MatrixXi validation_confusion;
  int num_train = 0;
  int num_validation = 0;
  double wall_time_s = 0.0;
};

struct TrainedMlp {
  Mlp model;  // labels and provenance empty: the caller sets them
  TrainReport report;
};

// Called after each epoch (epoch from 1 to epochs) with its mean training loss and the
// validation accuracy (NaN without a validation part).
using TrainProgress =
    std::function<void(int epoch, int epochs, double train_loss, double validation_accuracy)>;

// Trains a new model of `shape` on x (inputs x n) and labels (n values in 0..classes-1) as the
// header comment. Errors: bad shape or options (the field), sizes that do not match, a label out
// of range, a non-finite input, no sample.
Result<TrainedMlp> Train(const MlpShape& shape,
                         const TrainOptions& options,
                         const Eigen::MatrixXf& x,
                         const std::vector<int>& labels,
                         const TrainProgress& progress = nullptr);

struct Evaluation {
  double accuracy = 0.0;      // NaN for an empty set
  Eigen::MatrixXi confusion;  // classes x classes: rows the true class, columns the predicted
};

// The model's accuracy and confusion matrix on x (inputs x n) and labels (n values); the
// predicted class is the most probable one (the lowest index on a tie). Errors: sizes that do
// not match, a label out of range.
Result<Evaluation> Evaluate(const Mlp& model,
                            const Eigen::MatrixXf& x,
                            const std::vector<int>& labels);

}  // namespace ttv::stroke
