#include "stroke/mlp.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>
#include <numeric>
#include <random>
#include <string_view>
#include <utility>

#include "core/file_util.h"

namespace ttv::stroke {
namespace {

constexpr char kMagic[8] = {'T', 'T', 'V', 'M', 'L', 'P', '\0', '\1'};
constexpr uint32_t kFormatVersion = 1;
constexpr uint64_t kFnvOffset = 0xcbf29ce484222325ull;
constexpr uint64_t kFnvPrime = 0x100000001b3ull;

// The random streams of one seed.
enum Stream : uint64_t {
  kInitStream = 1,
  kSplitStream = 2,
  kShuffleStream = 3,
  kDropoutStream = 4
};

uint64_t SplitMix64(uint64_t x) {
  x += 0x9e3779b97f4a7c15ull;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
  return x ^ (x >> 31);
}

std::mt19937_64 Rng(uint64_t seed, Stream stream) {
  return std::mt19937_64(SplitMix64(seed ^ SplitMix64(stream)));
}

// Uniform in [0, 1) with 24 bits, exact in float.
float Uniform01(std::mt19937_64& rng) { return static_cast<float>(rng() >> 40) * 0x1p-24f; }

// Uniform in [0, n), n >= 1, without modulo bias.
uint64_t UniformIndex(std::mt19937_64& rng, uint64_t n) {
  constexpr uint64_t kMax = std::numeric_limits<uint64_t>::max();
  const uint64_t limit = kMax - kMax % n;
  uint64_t r = rng();
  while (r >= limit) r = rng();
  return r % n;
}

// Fisher-Yates.
void Shuffle(std::vector<int>* values, std::mt19937_64& rng) {
  for (size_t i = values->size(); i > 1; --i) {
    std::swap((*values)[i - 1], (*values)[UniformIndex(rng, i)]);
  }
}

uint64_t Fnv1a(std::string_view bytes) {
  uint64_t hash = kFnvOffset;
  for (const char c : bytes) {
    hash ^= static_cast<uint8_t>(c);
    hash *= kFnvPrime;
  }
  return hash;
}

std::string Hex(uint64_t value) {
  static constexpr char kDigits[] = "0123456789abcdef";
  std::string out = "0x";
  for (int shift = 60; shift >= 0; shift -= 4) out += kDigits[(value >> shift) & 0xf];
  return out;
}

int ArgMax(const Eigen::Ref<const Eigen::VectorXf>& values) {
  int best = 0;
  for (int i = 1; i < values.size(); ++i) {
    if (values[i] > values[best]) best = i;
  }
  return best;
}

bool AllFinite(const MlpParameters& p) {
  return p.w1.allFinite() && p.b1.allFinite() && p.w2.allFinite() && p.b2.allFinite();
}

bool SameSizes(const MlpParameters& p, const MlpShape& shape) {
  return p.w1.rows() == shape.hidden && p.w1.cols() == shape.inputs &&
         p.b1.size() == shape.hidden && p.w2.rows() == shape.classes &&
         p.w2.cols() == shape.hidden && p.b2.size() == shape.classes;
}

// (x - offset) * scale, per row.
Eigen::MatrixXf Normalize(const Mlp& model, const Eigen::MatrixXf& x) {
  return ((x.colwise() - model.input_offset()).array().colwise() * model.input_scale().array())
      .matrix();
}

// The pre-softmax outputs of normalised inputs, classes x n.
Eigen::MatrixXf Logits(const MlpParameters& p, const Eigen::MatrixXf& normalized) {
  Eigen::MatrixXf hidden = p.w1 * normalized;
  hidden.colwise() += p.b1;
  hidden = hidden.cwiseMax(0.f);
  Eigen::MatrixXf logits = p.w2 * hidden;
  logits.colwise() += p.b2;
  return logits;
}

struct Workspace {
  Eigen::MatrixXf z1;  // hidden x n, pre-activation
  Eigen::MatrixXf h;   // hidden x n, after ReLU and dropout
  Eigen::MatrixXf z2;  // classes x n: logits, then d loss / d logits
  Eigen::MatrixXf dz1;
};

// The forward and backward pass of a normalised batch: returns the mean loss, adds the number
// of samples whose most probable class is the label to `correct`, and fills `gradient` (the
// mean loss's) if not null.
double ForwardBackward(const MlpParameters& p,
                       const Eigen::MatrixXf& normalized,
                       const int* labels,
                       const Eigen::MatrixXf* dropout_mask,
                       MlpParameters* gradient,
                       int* correct,
                       Workspace* ws) {
  const Eigen::Index n = normalized.cols();
  ws->z1.noalias() = p.w1 * normalized;
  ws->z1.colwise() += p.b1;
  ws->h = ws->z1.cwiseMax(0.f);
  if (dropout_mask != nullptr) ws->h.array() *= dropout_mask->array();
  ws->z2.noalias() = p.w2 * ws->h;
  ws->z2.colwise() += p.b2;

  const float inv_n = 1.f / static_cast<float>(n);
  double loss = 0.0;
  for (Eigen::Index i = 0; i < n; ++i) {
    auto z = ws->z2.col(i);
    const int label = labels[i];
    if (ArgMax(z) == label) ++*correct;
    const float max = z.maxCoeff();
    const float label_logit = z[label] - max;
    z = (z.array() - max).exp().matrix();
    const float sum = z.sum();
    loss += static_cast<double>(std::log(sum) - label_logit);
    z *= inv_n / sum;
    z[label] -= inv_n;
  }
  if (gradient != nullptr) {
    const Eigen::MatrixXf& dz2 = ws->z2;
    gradient->w2.noalias() = dz2 * ws->h.transpose();
    gradient->b2 = dz2.rowwise().sum();
    ws->dz1.noalias() = p.w2.transpose() * dz2;
    if (dropout_mask != nullptr) ws->dz1.array() *= dropout_mask->array();
    ws->dz1 = (ws->z1.array() > 0.f).select(ws->dz1.array(), 0.f).matrix();
    gradient->w1.noalias() = ws->dz1 * normalized.transpose();
    gradient->b1 = ws->dz1.rowwise().sum();
  }
  return loss / static_cast<double>(n);
}

template <typename T>
void AdamStep(const TrainOptions& o, float step_size, const T& gradient, T* m, T* v, T* w) {
  m->array() = o.beta1 * m->array() + (1.f - o.beta1) * gradient.array();
  v->array() = o.beta2 * v->array() + (1.f - o.beta2) * gradient.array().square();
  w->array() -= step_size * m->array() / (v->array().sqrt() + o.epsilon);
}

Status CheckData(const MlpShape& shape, const Eigen::MatrixXf& x, const std::vector<int>& labels) {
  if (x.rows() != shape.inputs) {
    return Status::Invalid(
        StrCat("samples have ", x.rows(), " values, the model takes ", shape.inputs));
  }
  if (static_cast<size_t>(x.cols()) != labels.size()) {
    return Status::Invalid(StrCat(x.cols(), " samples but ", labels.size(), " labels"));
  }
  for (size_t i = 0; i < labels.size(); ++i) {
    if (labels[i] < 0 || labels[i] >= shape.classes) {
      return Status::Invalid(
          StrCat("label ", labels[i], " of sample ", i, " is not in 0..", shape.classes - 1));
    }
  }
  return Status::Ok();
}

Eigen::MatrixXi Confusion(const Eigen::MatrixXf& logits,
                          const std::vector<int>& labels,
                          int classes) {
  Eigen::MatrixXi confusion = Eigen::MatrixXi::Zero(classes, classes);
  for (Eigen::Index i = 0; i < logits.cols(); ++i) ++confusion(labels[i], ArgMax(logits.col(i)));
  return confusion;
}

double Accuracy(const Eigen::MatrixXi& confusion) {
  const int total = confusion.sum();
  if (total == 0) return std::numeric_limits<double>::quiet_NaN();
  return static_cast<double>(confusion.trace()) / total;
}

// Little-endian serialisation.
class Writer {
 public:
  void U32(uint32_t value) {
    for (int i = 0; i < 4; ++i) out_ += static_cast<char>((value >> (8 * i)) & 0xff);
  }
  void U64(uint64_t value) {
    for (int i = 0; i < 8; ++i) out_ += static_cast<char>((value >> (8 * i)) & 0xff);
  }
  void F32(float value) {
    uint32_t bits;
    std::memcpy(&bits, &value, sizeof(bits));
    U32(bits);
  }
  void String(const std::string& value) {
    U32(static_cast<uint32_t>(value.size()));
    out_ += value;
  }
  void Raw(std::string_view bytes) { out_.append(bytes); }
  // Row-major.
  void Matrix(const Eigen::MatrixXf& m) {
    for (Eigen::Index r = 0; r < m.rows(); ++r) {
      for (Eigen::Index c = 0; c < m.cols(); ++c) F32(m(r, c));
    }
  }
  void Vector(const Eigen::VectorXf& v) {
    for (Eigen::Index i = 0; i < v.size(); ++i) F32(v[i]);
  }
  std::string& out() { return out_; }

 private:
  std::string out_;
};

// Reads from a buffer whose size was checked by the caller (Has) before each read.
class Reader {
 public:
  explicit Reader(std::string_view data) : data_(data) {}
  bool Has(size_t bytes) const { return data_.size() - pos_ >= bytes; }
  size_t pos() const { return pos_; }
  uint32_t U32() {
    uint32_t value = 0;
    for (int i = 0; i < 4; ++i) value |= static_cast<uint32_t>(Byte(pos_ + i)) << (8 * i);
    pos_ += 4;
    return value;
  }
  uint64_t U64At(size_t pos) const {
    uint64_t value = 0;
    for (int i = 0; i < 8; ++i) value |= static_cast<uint64_t>(Byte(pos + i)) << (8 * i);
    return value;
  }
  float F32() {
    const uint32_t bits = U32();
    float value;
    std::memcpy(&value, &bits, sizeof(value));
    return value;
  }
  std::string Bytes(size_t n) {
    std::string value(data_.substr(pos_, n));
    pos_ += n;
    return value;
  }
  void Matrix(Eigen::MatrixXf* m) {
    for (Eigen::Index r = 0; r < m->rows(); ++r) {
      for (Eigen::Index c = 0; c < m->cols(); ++c) (*m)(r, c) = F32();
    }
  }
  void Vector(Eigen::VectorXf* v) {
    for (Eigen::Index i = 0; i < v->size(); ++i) (*v)[i] = F32();
  }

 private:
  uint8_t Byte(size_t pos) const { return static_cast<uint8_t>(data_[pos]); }

  std::string_view data_;
  size_t pos_ = 0;
};

}  // namespace

std::string MlpShape::ToString() const { return StrCat(inputs, "-", hidden, "-", classes); }

Status MlpShape::Check() const {
  TTV_OPTION_GE(inputs, 1);
  TTV_OPTION_LE(inputs, 1 << 20);
  TTV_OPTION_GE(hidden, 1);
  TTV_OPTION_LE(hidden, 1 << 20);
  TTV_OPTION_GE(classes, 2);
  TTV_OPTION_LE(classes, 1 << 16);
  return Status::Ok();
}

MlpParameters MlpParameters::Zero(const MlpShape& shape) {
  MlpParameters p;
  p.w1 = Eigen::MatrixXf::Zero(shape.hidden, shape.inputs);
  p.b1 = Eigen::VectorXf::Zero(shape.hidden);
  p.w2 = Eigen::MatrixXf::Zero(shape.classes, shape.hidden);
  p.b2 = Eigen::VectorXf::Zero(shape.classes);
  return p;
}

Mlp::Mlp(const MlpShape& shape)
    : shape_(shape),
      parameters_(MlpParameters::Zero(shape)),
      input_offset_(Eigen::VectorXf::Zero(shape.inputs)),
      input_scale_(Eigen::VectorXf::Ones(shape.inputs)) {}

Result<Mlp> Mlp::Create(const MlpShape& shape, uint64_t seed) {
  TTV_RETURN_IF_ERROR(shape.Check());
  Mlp mlp(shape);
  std::mt19937_64 rng = Rng(seed, kInitStream);
  // Glorot uniform: U(-limit, limit), limit = sqrt(6 / (fan_in + fan_out)); row-major order.
  const auto glorot = [&rng](Eigen::MatrixXf* w) {
    const float limit = std::sqrt(6.f / static_cast<float>(w->rows() + w->cols()));
    for (Eigen::Index r = 0; r < w->rows(); ++r) {
      for (Eigen::Index c = 0; c < w->cols(); ++c) {
        (*w)(r, c) = (2.f * Uniform01(rng) - 1.f) * limit;
      }
    }
  };
  glorot(&mlp.parameters_.w1);
  glorot(&mlp.parameters_.w2);
  return mlp;
}

Eigen::VectorXf Mlp::Predict(const Eigen::VectorXf& x) const {
  TTV_CHECK(x.size() == shape_.inputs)
      << "Predict: " << x.size() << " values, the model takes " << shape_.inputs;
  const Eigen::VectorXf normalized = (x - input_offset_).cwiseProduct(input_scale_);
  Eigen::VectorXf hidden = parameters_.b1;
  hidden.noalias() += parameters_.w1 * normalized;
  hidden = hidden.cwiseMax(0.f);
  Eigen::VectorXf p = parameters_.b2;
  p.noalias() += parameters_.w2 * hidden;
  p = (p.array() - p.maxCoeff()).exp().matrix();
  p /= p.sum();
  return p;
}

Eigen::MatrixXf Mlp::PredictBatch(const Eigen::MatrixXf& x) const {
  TTV_CHECK(x.rows() == shape_.inputs)
      << "PredictBatch: " << x.rows() << " values a sample, the model takes " << shape_.inputs;
  Eigen::MatrixXf p = Logits(parameters_, Normalize(*this, x));
  for (Eigen::Index i = 0; i < p.cols(); ++i) {
    auto column = p.col(i);
    column = (column.array() - column.maxCoeff()).exp().matrix();
    column /= column.sum();
  }
  return p;
}

Status Mlp::SetNormalization(const Eigen::VectorXf& offset, const Eigen::VectorXf& scale) {
  if (offset.size() != shape_.inputs || scale.size() != shape_.inputs) {
    return Status::Invalid(StrCat("normalisation has ", offset.size(), " offsets and ",
                                  scale.size(), " scales, the model takes ", shape_.inputs));
  }
  if (!offset.allFinite() || !scale.allFinite()) {
    return Status::Invalid("normalisation has non-finite values");
  }
  input_offset_ = offset;
  input_scale_ = scale;
  return Status::Ok();
}

Status Mlp::SetLabels(std::vector<std::string> labels) {
  if (!labels.empty() && labels.size() != static_cast<size_t>(shape_.classes)) {
    return Status::Invalid(StrCat(labels.size(), " labels for ", shape_.classes, " classes"));
  }
  labels_ = std::move(labels);
  return Status::Ok();
}

Status Mlp::Save(const std::string& path) const {
  TTV_CHECK(SameSizes(parameters_, shape_)) << "Mlp parameters do not match " << shape_.ToString();
  if (!AllFinite(parameters_)) {
    return Status::Invalid(StrCat(path, ": not saved: the model has non-finite weights"));
  }
  Writer w;
  w.Raw(std::string_view(kMagic, sizeof(kMagic)));
  w.U32(kFormatVersion);
  w.U32(static_cast<uint32_t>(shape_.inputs));
  w.U32(static_cast<uint32_t>(shape_.hidden));
  w.U32(static_cast<uint32_t>(shape_.classes));
  w.U32(static_cast<uint32_t>(labels_.size()));
  for (const std::string& label : labels_) w.String(label);
  w.String(provenance_);
  w.Vector(input_offset_);
  w.Vector(input_scale_);
  w.Matrix(parameters_.w1);
  w.Vector(parameters_.b1);
  w.Matrix(parameters_.w2);
  w.Vector(parameters_.b2);
  w.U64(Fnv1a(w.out()));
  return WriteFileAtomically(path, w.out());
}

Result<Mlp> Mlp::Load(const std::string& path, const MlpShape& expected) {
  Result<std::string> data = ReadFileToString(path);
  if (!data.ok()) return data.status();
  return Parse(path, *data, &expected);
}

Result<Mlp> Mlp::Load(const std::string& path) {
  Result<std::string> data = ReadFileToString(path);
  if (!data.ok()) return data.status();
  return Parse(path, *data, nullptr);
}

// Order of the checks: magic, version, the structure (truncation), the checksum, then what the
// (intact) contents say. An inconsistent header in a file whose checksum fails is reported as
// a checksum mismatch, unless the file is shorter than its header says (truncated).
Result<Mlp> Mlp::Parse(const std::string& path, std::string_view data, const MlpShape* expected) {
  const auto invalid = [&path](const auto&... parts) {
    return Status::Invalid(StrCat(path, ": ", parts...));
  };
  const auto truncated = [&](size_t needed, bool at_least) {
    return invalid("truncated: expected ", at_least ? "at least " : "", needed, " bytes, found ",
                   data.size());
  };
  constexpr size_t kChecksumBytes = 8;
  const size_t magic_bytes = std::min(data.size(), sizeof(kMagic));
  if (data.substr(0, magic_bytes) != std::string_view(kMagic, magic_bytes)) {
    return invalid("not a ttvision model (bad magic)");
  }
  Reader reader(data);
  // Magic, version, shape, label count, provenance length and checksum.
  constexpr size_t kMinBytes = 8 + 4 + 12 + 4 + 4 + kChecksumBytes;
  if (!reader.Has(12)) return truncated(kMinBytes, true);
  reader.Bytes(sizeof(kMagic));
  const uint32_t version = reader.U32();
  if (version != kFormatVersion) {
    return invalid("unsupported format version ", version, " (this build reads version ",
                   kFormatVersion, ")");
  }
  if (!reader.Has(12 + kChecksumBytes)) return truncated(kMinBytes, true);
  const uint64_t stored_checksum = reader.U64At(data.size() - kChecksumBytes);
  const uint64_t computed_checksum = Fnv1a(data.substr(0, data.size() - kChecksumBytes));
  const bool checksum_ok = stored_checksum == computed_checksum;
  const auto checksum_mismatch = [&] {
    return invalid("checksum mismatch (stored ", Hex(stored_checksum), ", computed ",
                   Hex(computed_checksum), "): the file is corrupt");
  };

  const uint32_t dims[3] = {reader.U32(), reader.U32(), reader.U32()};
  constexpr uint32_t kMaxDim = 1u << 20;
  if (dims[0] > kMaxDim || dims[1] > kMaxDim || dims[2] > kMaxDim) {
    if (!checksum_ok) return checksum_mismatch();
    return invalid("invalid shape ", dims[0], "-", dims[1], "-", dims[2]);
  }
  const MlpShape shape{static_cast<int>(dims[0]), static_cast<int>(dims[1]),
                       static_cast<int>(dims[2])};
  if (const Status status = shape.Check(); !status.ok()) {
    if (!checksum_ok) return checksum_mismatch();
    return invalid("invalid shape ", shape.ToString(), ": ", status.ToString());
  }

  const auto read_string = [&](std::string* value) -> Status {
    if (!reader.Has(4 + kChecksumBytes)) return truncated(reader.pos() + 4 + kChecksumBytes, true);
    const uint32_t length = reader.U32();
    if (!reader.Has(size_t{length} + kChecksumBytes)) {
      return truncated(reader.pos() + length + kChecksumBytes, true);
    }
    *value = reader.Bytes(length);
    return Status::Ok();
  };
  if (!reader.Has(4 + kChecksumBytes)) return truncated(reader.pos() + 4 + kChecksumBytes, true);
  const uint32_t num_labels = reader.U32();
  if (num_labels != 0 && num_labels != dims[2]) {
    if (!checksum_ok) return checksum_mismatch();
    return invalid(num_labels, " labels for ", dims[2], " classes");
  }
  std::vector<std::string> labels(num_labels);
  for (std::string& label : labels) TTV_RETURN_IF_ERROR(read_string(&label));
  std::string provenance;
  TTV_RETURN_IF_ERROR(read_string(&provenance));

  const uint64_t num_floats = 2 * uint64_t{dims[0]} + uint64_t{dims[1]} * dims[0] + dims[1] +
                              uint64_t{dims[2]} * dims[1] + dims[2];
  const uint64_t total = reader.pos() + 4 * num_floats + kChecksumBytes;
  if (data.size() < total) return truncated(total, false);
  if (!checksum_ok) return checksum_mismatch();
  if (data.size() > total) {
    return invalid("expected ", total, " bytes, found ", data.size(), " (trailing data)");
  }

  Mlp mlp(shape);
  Eigen::VectorXf offset(shape.inputs);
  Eigen::VectorXf scale(shape.inputs);
  reader.Vector(&offset);
  reader.Vector(&scale);
  MlpParameters* p = mlp.mutable_parameters();
  reader.Matrix(&p->w1);
  reader.Vector(&p->b1);
  reader.Matrix(&p->w2);
  reader.Vector(&p->b2);
  if (!AllFinite(*p)) return invalid("the model has non-finite weights");
  if (const Status status = mlp.SetNormalization(offset, scale); !status.ok()) {
    return status.WithPrefix(path);
  }
  TTV_CHECK(mlp.SetLabels(std::move(labels)).ok());
  mlp.set_provenance(std::move(provenance));
  if (expected != nullptr && !(shape == *expected)) {
    return invalid("model has ", shape.ToString(), ", expected ", expected->ToString());
  }
  return mlp;
}

float LossAndGradient(const Mlp& model,
                      const Eigen::MatrixXf& x,
                      const std::vector<int>& labels,
                      MlpParameters* gradient,
                      const Eigen::MatrixXf* dropout_mask) {
  const MlpShape& shape = model.shape();
  const Status data = CheckData(shape, x, labels);
  TTV_CHECK(data.ok()) << "LossAndGradient: " << data.ToString();
  TTV_CHECK(x.cols() > 0) << "LossAndGradient: empty batch";
  TTV_CHECK(dropout_mask == nullptr ||
            (dropout_mask->rows() == shape.hidden && dropout_mask->cols() == x.cols()))
      << "LossAndGradient: the dropout mask must be hidden x n";
  Workspace ws;
  int correct = 0;
  return static_cast<float>(ForwardBackward(model.parameters(), Normalize(model, x), labels.data(),
                                            dropout_mask, gradient, &correct, &ws));
}

Status TrainOptions::Check() const {
  TTV_OPTION_GE(epochs, 1);
  TTV_OPTION_GE(batch_size, 1);
  TTV_OPTION_GT(learning_rate, 0.f);
  TTV_OPTION_GE(beta1, 0.f);
  TTV_OPTION_LT(beta1, 1.f);
  TTV_OPTION_GE(beta2, 0.f);
  TTV_OPTION_LT(beta2, 1.f);
  TTV_OPTION_GT(epsilon, 0.f);
  TTV_OPTION_GE(dropout, 0.f);
  TTV_OPTION_LT(dropout, 1.f);
  TTV_OPTION_GE(validation_fraction, 0.f);
  TTV_OPTION_LT(validation_fraction, 1.f);
  TTV_OPTION_GT(min_input_std, 0.f);
  return Status::Ok();
}

Result<TrainedMlp> Train(const MlpShape& shape,
                         const TrainOptions& options,
                         const Eigen::MatrixXf& x,
                         const std::vector<int>& labels,
                         const TrainProgress& progress) {
  const auto start_time = std::chrono::steady_clock::now();
  TTV_RETURN_IF_ERROR(shape.Check());
  TTV_RETURN_IF_ERROR(options.Check());
  TTV_RETURN_IF_ERROR(CheckData(shape, x, labels));
  if (x.cols() == 0) return Status::Invalid("no training samples");
  if (!x.allFinite()) return Status::Invalid("the samples have non-finite values");

  // The split, stratified per class.
  std::vector<std::vector<int>> by_class(shape.classes);
  for (int i = 0; i < static_cast<int>(labels.size()); ++i) by_class[labels[i]].push_back(i);
  std::vector<int> train_index;
  std::vector<int> validation_index;
  std::mt19937_64 split_rng = Rng(options.seed, kSplitStream);
  for (std::vector<int>& members : by_class) {
    if (members.empty()) continue;
    Shuffle(&members, split_rng);
    const int n = static_cast<int>(members.size());
    const int num_validation = std::min(
        n - 1, static_cast<int>(std::lround(static_cast<double>(options.validation_fraction) * n)));
    validation_index.insert(validation_index.end(), members.begin(),
                            members.begin() + num_validation);
    train_index.insert(train_index.end(), members.begin() + num_validation, members.end());
  }
  std::sort(train_index.begin(), train_index.end());
  std::sort(validation_index.begin(), validation_index.end());
  const int num_train = static_cast<int>(train_index.size());
  const int num_validation = static_cast<int>(validation_index.size());

  Mlp model = Mlp::Create(shape, options.seed).value();

  // The normalisation from the training part.
  Eigen::VectorXd mean = Eigen::VectorXd::Zero(shape.inputs);
  for (const int i : train_index) mean += x.col(i).cast<double>();
  mean /= num_train;
  Eigen::VectorXd variance = Eigen::VectorXd::Zero(shape.inputs);
  for (const int i : train_index) {
    variance += (x.col(i).cast<double>() - mean).array().square().matrix();
  }
  variance /= num_train;
  const Eigen::VectorXd scale =
      variance.cwiseSqrt().cwiseMax(static_cast<double>(options.min_input_std)).cwiseInverse();
  TTV_RETURN_IF_ERROR(model.SetNormalization(mean.cast<float>(), scale.cast<float>()));

  const auto gather = [&](const std::vector<int>& index, std::vector<int>* part_labels) {
    Eigen::MatrixXf part(shape.inputs, static_cast<Eigen::Index>(index.size()));
    part_labels->resize(index.size());
    for (size_t j = 0; j < index.size(); ++j) {
      part.col(static_cast<Eigen::Index>(j)) = x.col(index[j]);
      (*part_labels)[j] = labels[index[j]];
    }
    return Normalize(model, part);
  };
  std::vector<int> train_labels;
  std::vector<int> validation_labels;
  const Eigen::MatrixXf train_x = gather(train_index, &train_labels);
  const Eigen::MatrixXf validation_x = gather(validation_index, &validation_labels);

  MlpParameters* p = model.mutable_parameters();
  MlpParameters m = MlpParameters::Zero(shape);
  MlpParameters v = MlpParameters::Zero(shape);
  MlpParameters gradient = MlpParameters::Zero(shape);
  Workspace ws;
  Eigen::MatrixXf batch_x;
  Eigen::MatrixXf mask;
  std::vector<int> batch_labels;
  std::vector<int> order(num_train);
  std::iota(order.begin(), order.end(), 0);
  std::mt19937_64 shuffle_rng = Rng(options.seed, kShuffleStream);
  std::mt19937_64 dropout_rng = Rng(options.seed, kDropoutStream);
  const float keep_scale = 1.f / (1.f - options.dropout);
  int64_t step = 0;

  TrainReport report;
  report.num_train = num_train;
  report.num_validation = num_validation;
  for (int epoch = 1; epoch <= options.epochs; ++epoch) {
    Shuffle(&order, shuffle_rng);
    double loss_sum = 0.0;
    int correct = 0;
    for (int begin = 0; begin < num_train; begin += options.batch_size) {
      const int n = std::min(options.batch_size, num_train - begin);
      batch_x.resize(shape.inputs, n);
      batch_labels.resize(n);
      for (int j = 0; j < n; ++j) {
        batch_x.col(j) = train_x.col(order[begin + j]);
        batch_labels[j] = train_labels[order[begin + j]];
      }
      const Eigen::MatrixXf* batch_mask = nullptr;
      if (options.dropout > 0.f) {
        mask.resize(shape.hidden, n);
        for (Eigen::Index k = 0; k < mask.size(); ++k) {
          mask.data()[k] = Uniform01(dropout_rng) >= options.dropout ? keep_scale : 0.f;
        }
        batch_mask = &mask;
      }
      loss_sum += n * ForwardBackward(*p, batch_x, batch_labels.data(), batch_mask, &gradient,
                                      &correct, &ws);
      ++step;
      const double t = static_cast<double>(step);
      const float step_size =
          static_cast<float>(options.learning_rate * std::sqrt(1.0 - std::pow(options.beta2, t)) /
                             (1.0 - std::pow(options.beta1, t)));
      AdamStep(options, step_size, gradient.w1, &m.w1, &v.w1, &p->w1);
      AdamStep(options, step_size, gradient.b1, &m.b1, &v.b1, &p->b1);
      AdamStep(options, step_size, gradient.w2, &m.w2, &v.w2, &p->w2);
      AdamStep(options, step_size, gradient.b2, &m.b2, &v.b2, &p->b2);
    }
    report.train_loss.push_back(loss_sum / num_train);
    report.train_accuracy.push_back(static_cast<double>(correct) / num_train);
    const double validation_accuracy =
        Accuracy(Confusion(Logits(*p, validation_x), validation_labels, shape.classes));
    report.validation_accuracy.push_back(validation_accuracy);
    if (progress) progress(epoch, options.epochs, report.train_loss.back(), validation_accuracy);
  }

  report.final_train_accuracy =
      Accuracy(Confusion(Logits(*p, train_x), train_labels, shape.classes));
  report.validation_confusion =
      Confusion(Logits(*p, validation_x), validation_labels, shape.classes);
  report.final_validation_accuracy = Accuracy(report.validation_confusion);
  report.wall_time_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start_time).count();
  return TrainedMlp{std::move(model), std::move(report)};
}

Result<Evaluation> Evaluate(const Mlp& model,
                            const Eigen::MatrixXf& x,
                            const std::vector<int>& labels) {
  TTV_RETURN_IF_ERROR(CheckData(model.shape(), x, labels));
  Evaluation evaluation;
  evaluation.confusion =
      Confusion(Logits(model.parameters(), Normalize(model, x)), labels, model.shape().classes);
  evaluation.accuracy = Accuracy(evaluation.confusion);
  return evaluation;
}

}  // namespace ttv::stroke
