// ttvision strokes dataset|train|test: the stroke classifier's labelled windows, its training
// and its test (racket seed paper, section 3.4).
#include <unistd.h>

#include <array>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <limits>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <optional>
#include <sstream>

#include "app/app_config.h"
#include "app/pose_csv.h"
#include "app/cli.h"
#include "app/commands.h"
#include "app/scenario_args.h"
#include "core/file_util.h"
#include "core/time.h"
#include "eval/plots.h"
#include "eval/scoring.h"
#include "pipeline/pipeline.h"
#include "sim/simulator.h"
#include "stroke/mlp.h"
#include "stroke/online.h"
#include "stroke/window.h"

namespace ttv {
namespace {

constexpr int kTypes = stroke::kNumStrokeTypes;
// "STROKE_TYPE_TOP_SPIN" for class index 3 (type 4); `short_name`: "TOP_SPIN".
const char* TypeLabel(int index, bool short_name = true) {
  return stroke::StrokeTypeLabel(index + 1) + (short_name ? 12 : 0);
}

// "3" or "1-5".
bool ParseSeeds(const std::string& text, uint64_t* first, uint64_t* last) {
  const size_t dash = text.find('-');
  const std::string a = text.substr(0, dash), b = dash == std::string::npos ? a : text.substr(dash + 1);
  const auto parse = [](const std::string& s, uint64_t* v) {
    const auto [end, error] = std::from_chars(s.data(), s.data() + s.size(), *v);
    return error == std::errc() && end == s.data() + s.size() && !s.empty();
  };
  return parse(a, first) && parse(b, last) && *first <= *last;
}

// One labelled window per stroke of each seed's scenario, from the racket pipeline's poses on
// the rendered frames (not the truth).
int RunDataset(const std::vector<std::string>& args) {
  ArgParser parser("strokes dataset",
                   "Render a stroke scenario for each seed, run the racket pipeline on it and write one labelled "
                   "30-sample pose window per stroke ending at its contact (the swing's peak speed), kind "
                   "`contact`, and for the gate one at every swing peak the online segmenter finds, kind `peak` "
                   "(type 0 when no contact lies within 3 frames); as CSV: seed,stroke,type,player,kind,v0..v179 "
                   "(type 1..5 as ttvision.v1.StrokeType).");
  parser.Option("out", "FILE.csv", "windows to write (replaced atomically)");
  parser.Option("scenario", "NAME|FILE", "a stroke scenario", "strokes");
  parser.Option("seeds", "N|A-B", "the scenario seeds to render", "1");
  parser.Option("player", "club|pro", "override the scenario's player profile");
  parser.Option("config", "FILE", "server config whose `racket` section sets the pipeline");
  parser.Option("poses-in", "DIR",
                "instead of rendering, read each seed's poses from DIR/seed_N.csv (written by --poses-out)");
  parser.Option("poses-out", "DIR",
                "also write each seed's tracked racket poses as DIR/seed_N.csv (t,x,y,z,nx,ny,nz: the input of "
                "`ttvision classify`)");
  AddScenarioOverrides(&parser);
  if (auto exit = parser.Parse(args)) return *exit;
  if (!parser.Has("out")) return parser.BadInput("--out FILE.csv is required");
  if (parser.Has("seed")) return parser.BadInput("use --seeds N|A-B, not --seed");
  uint64_t first = 0, last = 0;
  if (!ParseSeeds(parser.Get("seeds"), &first, &last)) {
    return parser.BadInput("--seeds: expected N or A-B (A <= B), got '" + parser.Get("seeds") + "'");
  }
  PipelineOptions options;
  if (parser.Has("config")) {
    Result<AppConfig> config = LoadAppConfig(parser.Get("config"));
    if (!config.ok()) return parser.BadInput(config.status().ToString());
    options = config->pipeline;
  }
  options.stroke.enabled = false;  // the windows come from the racket's track alone
  const stroke::WindowOptions window;
  const bool tty = ::isatty(STDERR_FILENO) != 0;
  std::ostringstream out;
  out << "seed,stroke,type,player,kind";
  for (int i = 0; i < window.size(); ++i) out << ",v" << i;
  out << "\n";
  size_t written = 0, skipped = 0, peaks = 0, peaks_at_contact = 0;
  std::array<size_t, kTypes> per_type{};
  const auto write_row = [&](uint64_t seed, long stroke_index, int type, const std::string& player, const char* kind,
                             const Eigen::VectorXf& w) {
    out << seed << "," << stroke_index << "," << type << "," << player << "," << kind;
    char buffer[32];
    for (Eigen::Index v = 0; v < w.size(); ++v) {
      std::snprintf(buffer, sizeof(buffer), ",%.6g", static_cast<double>(w[v]));
      out << buffer;
    }
    out << "\n";
  };
  Result<sim::SimulatorOptions> loaded = sim::LoadScenario(parser.Get("scenario"));
  if (!loaded.ok()) return parser.BadInput(loaded.status().message());
  if (auto exit = ApplyScenarioOverrides(parser, &*loaded)) return *exit;
  if (parser.Has("player")) loaded->scene.player = parser.Get("player");
  for (uint64_t seed = first; seed <= last; ++seed) {
    sim::SimulatorOptions scenario = *loaded;
    scenario.scene.seed = seed;
    Result<std::unique_ptr<sim::Simulator>> simulator = sim::Simulator::Create(scenario);
    if (!simulator.ok()) return parser.BadInput(simulator.status().ToString());
    const sim::Simulator& sim = **simulator;
    if (sim.scene().strokes().empty()) return parser.BadInput("scenario '" + parser.Get("scenario") + "' has no strokes");
    std::vector<stroke::PoseSample> poses;
    if (parser.Has("poses-in")) {
      Result<std::vector<stroke::PoseSample>> read = ReadPoseCsv(StrCat(parser.Get("poses-in"), "/seed_", seed, ".csv"));
      if (!read.ok()) return parser.BadInput(read.status().ToString());
      poses = std::move(*read);
    }
    std::unique_ptr<Pipeline> pipeline;
    if (!parser.Has("poses-in")) {
      Result<std::unique_ptr<Pipeline>> created = Pipeline::Create(options, sim.rig());
      if (!created.ok()) return parser.BadInput(created.status().ToString());
      pipeline = std::move(*created);
    }
    sim::FrameSet set;
    const uint64_t frames = pipeline ? sim.num_frames() : 0;
    for (uint64_t k = 0; k < frames; ++k) {
      sim.Render(k, &set);
      PipelineInput input;
      input.frame = set.frame;
      input.timestamps_ns = set.timestamps_ns;
      for (const cv::Mat& image : set.images) input.images.push_back(&image);
      Result<PipelineResult> result = pipeline->Process(input);
      if (!result.ok()) return parser.Failure(result.status().ToString());
      if (result->racket && result->racket->track_id != 0 &&
          (poses.empty() || result->racket->timestamp_ns > poses.back().timestamp_ns)) {
        poses.push_back({result->racket->timestamp_ns, result->racket->position, result->racket->normal});
      }
      if (tty && (k % 50 == 49 || k + 1 == frames)) {
        std::fprintf(stderr, "\rstrokes dataset: seed %llu (%llu of %llu), frame %llu/%llu   ",
                     static_cast<unsigned long long>(seed), static_cast<unsigned long long>(seed - first + 1),
                     static_cast<unsigned long long>(last - first + 1), static_cast<unsigned long long>(k + 1),
                     static_cast<unsigned long long>(frames));
      }
    }
    if (parser.Has("poses-out")) {
      const std::string csv = FormatPoseCsv(poses);
      const std::string path = StrCat(parser.Get("poses-out"), "/seed_", seed, ".csv");
      std::error_code ignored;
      std::filesystem::create_directories(parser.Get("poses-out"), ignored);
      const Status saved = WriteFileAtomically(path, csv);
      if (!saved.ok()) return parser.Failure(saved.ToString());
    }
    const std::vector<sim::Stroke>& strokes = sim.scene().strokes();
    std::vector<int64_t> contacts_ns;
    for (const sim::Stroke& s : strokes) contacts_ns.push_back(scenario.start_time_ns + SecondsToNanos(s.contact_time_s));
    for (size_t i = 0; i < strokes.size(); ++i) {
      const std::optional<Eigen::VectorXf> w = stroke::MakeWindow(window, poses, contacts_ns[i]);
      if (!w) {
        ++skipped;
        continue;
      }
      const int type = static_cast<int>(strokes[i].type);
      write_row(seed, static_cast<long>(i), type, scenario.scene.player, "contact", *w);
      ++written;
      ++per_type[static_cast<size_t>(type - 1)];
    }
    // The swing peaks the online classifier would see, matched to the contacts within 3 frames.
    // (A peak's window ends before the pose that confirms it, so the whole sequence gives the
    // same window as the poses seen so far.)
    const double tolerance_ns = 3.0e9 / sim.rig().frame_rate;
    stroke::SwingSegmenter segmenter{options.stroke.classifier.swing};
    for (const stroke::PoseSample& pose : poses) {
      const std::optional<stroke::SwingPeak> peak = segmenter.Add(pose);
      if (!peak) continue;
      const std::optional<Eigen::VectorXf> w = stroke::MakeWindow(window, poses, peak->timestamp_ns);
      if (!w) continue;
      long matched = -1;
      for (size_t i = 0; i < strokes.size(); ++i) {
        if (std::abs(static_cast<double>(peak->timestamp_ns - contacts_ns[i])) <= tolerance_ns) matched = static_cast<long>(i);
      }
      const int type = matched >= 0 ? static_cast<int>(strokes[static_cast<size_t>(matched)].type) : 0;
      write_row(seed, matched, type, scenario.scene.player, "peak", *w);
      ++peaks;
      if (matched >= 0) ++peaks_at_contact;
    }
  }
  if (tty) std::fprintf(stderr, "\n");
  const Status saved = WriteFileAtomically(parser.Get("out"), out.str());
  if (!saved.ok()) return parser.Failure(saved.ToString());
  std::printf("wrote %zu contact windows to %s (%zu strokes without a full window); per type:", written,
              parser.Get("out").c_str(), skipped);
  for (int t = 0; t < kTypes; ++t) std::printf(" %s %zu", TypeLabel(t), per_type[static_cast<size_t>(t)]);
  std::printf("\nand %zu swing-peak windows, %zu of them within 3 frames of a contact\n", peaks, peaks_at_contact);
  return kExitOk;
}

struct Windows {
  Eigen::MatrixXf x;  // inputs x n
  std::vector<int> labels;  // 0..4
  std::vector<std::string> names;  // per window: "FILE:LINE (seed S, stroke K)"
};

// Reads the CSVs of `strokes dataset`, keeping the values of `features`: the contact windows
// labelled by type (0..4), or with `gate` the swing-peak windows labelled 1 at a contact, else 0.
// Errors name the file and line.
Result<Windows> ReadWindows(const std::vector<std::string>& paths, stroke::WindowFeatures features, bool gate) {
  const stroke::WindowOptions full;  // the file holds the 6D window
  stroke::WindowOptions chosen = full;
  chosen.features = features;
  std::vector<std::vector<float>> rows;
  std::vector<int> labels;
  std::vector<std::string> names;
  for (const std::string& path : paths) {
    Result<std::string> text = ReadFileToString(path);
    if (!text.ok()) return text.status();
    std::istringstream in(*text);
    std::string line;
    int number = 0;
    size_t lead = 5;  // seed,stroke,type,player,kind; files before the kind column have 4
    while (std::getline(in, line)) {
      ++number;
      if (number == 1) {
        if (line.rfind("seed,stroke,type,player,kind,v0", 0) == 0) {
          lead = 5;
        } else if (line.rfind("seed,stroke,type,player,v0", 0) == 0) {
          lead = 4;
        } else {
          return Status::Invalid(StrCat(path, ":1: not a strokes dataset (header seed,stroke,type,player,kind,v0..)"));
        }
        continue;
      }
      if (line.empty()) continue;
      const std::vector<std::string> cells = SplitCsvLine(line);
      if (cells.size() != lead + static_cast<size_t>(full.size())) {
        return Status::Invalid(StrCat(path, ":", number, ": ", cells.size(), " columns, expected ", lead + full.size()));
      }
      const std::string kind = lead == 5 ? cells[4] : "contact";
      if (kind != "contact" && kind != "peak") {
        return Status::Invalid(StrCat(path, ":", number, ": kind '", kind, "' is not contact or peak"));
      }
      int type = 0;
      const auto [end, error] = std::from_chars(cells[2].data(), cells[2].data() + cells[2].size(), type);
      if (error != std::errc() || end != cells[2].data() + cells[2].size() || type < (kind == "contact" ? 1 : 0) ||
          type > kTypes) {
        return Status::Invalid(StrCat(path, ":", number, ": type '", cells[2], "' is not ", kind == "contact" ? "1" : "0",
                                      "..5"));
      }
      if ((kind != "contact") != gate) continue;
      std::vector<float> values(static_cast<size_t>(chosen.size()));
      const int k = stroke::ValuesPerSample(features);
      for (int i = 0; i < full.size(); ++i) {
        char* stop = nullptr;
        const std::string& c = cells[lead + static_cast<size_t>(i)];
        const float v = std::strtof(c.c_str(), &stop);
        if (c.empty() || *stop != '\0' || !std::isfinite(v)) {
          return Status::Invalid(StrCat(path, ":", number, ": v", i, " '", c, "' is not a number"));
        }
        const int sample = i / 6, component = i % 6;
        if (features == stroke::WindowFeatures::kPose) values[static_cast<size_t>(i)] = v;
        else if (features == stroke::WindowFeatures::kPosition && component < 3) values[static_cast<size_t>(sample * k + component)] = v;
        else if (features == stroke::WindowFeatures::kOrientation && component >= 3) values[static_cast<size_t>(sample * k + component - 3)] = v;
      }
      rows.push_back(std::move(values));
      names.push_back(StrCat(path, ":", number, " (seed ", cells[0], ", stroke ", cells[1], ")"));
      labels.push_back(gate ? (type > 0 ? 1 : 0) : type - 1);
    }
  }
  if (rows.empty()) return Status::Invalid(gate ? "no swing-peak windows (kind peak) in the data" : "no contact windows in the data");
  Windows w;
  w.x.resize(chosen.size(), static_cast<Eigen::Index>(rows.size()));
  for (size_t j = 0; j < rows.size(); ++j) {
    w.x.col(static_cast<Eigen::Index>(j)) = Eigen::Map<const Eigen::VectorXf>(rows[j].data(), chosen.size());
  }
  w.labels = std::move(labels);
  w.names = std::move(names);
  return w;
}

// --features; the exit code on a bad value.
std::optional<int> FeaturesArg(const ArgParser& parser, stroke::WindowFeatures* features) {
  if (stroke::ParseWindowFeatures(parser.Get("features"), features)) return std::nullopt;
  return parser.BadInput("--features: expected pose | position | orientation, got '" + parser.Get("features") + "'");
}

const char* const kGateLabels[2] = {"NO_STROKE", "STROKE"};

void PrintConfusion(const Eigen::MatrixXi& confusion) {
  const bool gate = confusion.rows() == 2;
  const auto label = [&](int i) { return gate ? kGateLabels[i] : TypeLabel(i); };
  std::printf("confusion (rows true, columns predicted):\n%-12s", "");
  for (int c = 0; c < confusion.cols(); ++c) std::printf(" %11s", label(c));
  std::printf("\n");
  for (int r = 0; r < confusion.rows(); ++r) {
    std::printf("%-12s", label(r));
    for (int c = 0; c < confusion.cols(); ++c) std::printf(" %11d", confusion(r, c));
    std::printf("\n");
  }
}

std::vector<std::string> Split(const std::string& text) {
  std::vector<std::string> out;
  std::stringstream s(text);
  std::string item;
  while (std::getline(s, item, ',')) {
    if (!item.empty()) out.push_back(item);
  }
  return out;
}

int RunTrain(const std::vector<std::string>& args) {
  ArgParser parser("strokes train",
                   "Train the stroke classifier (MLP inputs-128-5, Adam, dropout 0.2, 80/20 split) on windows "
                   "from `strokes dataset`; deterministic for a seed. Prints the accuracies and the validation "
                   "confusion matrix and writes the model file. With --gate: the online classifier's gate "
                   "(MLP inputs-32-2) on the swing-peak windows, stroke or not (stroke/online.h).");
  parser.Flag("gate", "train the gate instead of the classifier");
  parser.Option("data", "FILE.csv[,FILE.csv...]", "windows to train on");
  parser.Option("out", "MODEL", "model file to write (replaced atomically)");
  parser.Option("features", "pose|position|orientation", "the window's values (Table 2)", "pose");
  parser.Option("epochs", "N", "training epochs", "60");
  parser.Option("hidden", "N", "hidden units (default: 128, the gate 32)");
  parser.Option("seed", "N", "split, initialisation, shuffling and dropout seed", "1");
  if (auto exit = parser.Parse(args)) return *exit;
  if (!parser.Has("data") || !parser.Has("out")) return parser.BadInput("--data and --out are required");
  stroke::WindowFeatures features;
  if (auto exit = FeaturesArg(parser, &features)) return *exit;
  stroke::TrainOptions options;
  char* end = nullptr;
  options.epochs = static_cast<int>(std::strtol(parser.Get("epochs").c_str(), &end, 10));
  if (*end != '\0' || options.epochs < 1) return parser.BadInput("--epochs: expected a positive integer");
  options.seed = std::strtoull(parser.Get("seed").c_str(), &end, 10);
  if (*end != '\0') return parser.BadInput("--seed: expected an integer >= 0");
  const bool gate = parser.IsSet("gate");
  Result<Windows> data = ReadWindows(Split(parser.Get("data")), features, gate);
  if (!data.ok()) return parser.BadInput(data.status().ToString());
  stroke::MlpShape shape;
  shape.inputs = static_cast<int>(data->x.rows());
  if (gate) {
    shape.hidden = 32;
    shape.classes = 2;
  }
  if (parser.Has("hidden")) {
    shape.hidden = static_cast<int>(std::strtol(parser.Get("hidden").c_str(), &end, 10));
    if (*end != '\0' || shape.hidden < 1) return parser.BadInput("--hidden: expected a positive integer");
  }
  const bool tty = ::isatty(STDERR_FILENO) != 0;
  Result<stroke::TrainedMlp> trained =
      stroke::Train(shape, options, data->x, data->labels, [&](int epoch, int epochs, double loss, double accuracy) {
        if (tty) std::fprintf(stderr, "\rstrokes train: epoch %d/%d, loss %.4f, validation %.1f %%   ", epoch, epochs, loss, 100.0 * accuracy);
      });
  if (tty) std::fprintf(stderr, "\n");
  if (!trained.ok()) return parser.BadInput(trained.status().ToString());
  std::string command = "ttvision strokes train";
  for (const std::string& a : args) command += " " + a;
  trained->model.set_provenance(command);
  std::vector<std::string> labels;
  for (int c = 0; c < shape.classes; ++c) labels.push_back(gate ? kGateLabels[c] : TypeLabel(c, false));
  const Status labelled = trained->model.SetLabels(labels);
  if (!labelled.ok()) return parser.Failure(labelled.ToString());
  const Status saved = trained->model.Save(parser.Get("out"));
  if (!saved.ok()) return parser.Failure(saved.ToString());
  const stroke::TrainReport& r = trained->report;
  std::printf("trained %s on %d windows (%d validation) in %.1f s: train accuracy %.2f %%, validation %.2f %%; wrote %s\n",
              shape.ToString().c_str(), r.num_train, r.num_validation, r.wall_time_s, 100.0 * r.final_train_accuracy,
              100.0 * r.final_validation_accuracy, parser.Get("out").c_str());
  PrintConfusion(r.validation_confusion);
  return kExitOk;
}

int RunTest(const std::vector<std::string>& args) {
  ArgParser parser("strokes test", "The accuracy and confusion matrix of a model on windows from `strokes dataset`.");
  parser.Option("data", "FILE.csv[,FILE.csv...]", "windows to test on");
  parser.Option("model", "MODEL", "model file from `strokes train`");
  parser.Flag("gate", "test a gate (from `strokes train --gate`) on the swing-peak windows");
  parser.Flag("errors", "also list the windows classified wrongly, with the probabilities");
  parser.Option("plot", "FILE.png", "also draw the confusion matrix (the classifier's five types)");
  parser.Option("features", "pose|position|orientation", "the window's values the model was trained on", "pose");
  if (auto exit = parser.Parse(args)) return *exit;
  if (!parser.Has("data") || !parser.Has("model")) return parser.BadInput("--data and --model are required");
  stroke::WindowFeatures features;
  if (auto exit = FeaturesArg(parser, &features)) return *exit;
  const bool gate = parser.IsSet("gate");
  Result<Windows> data = ReadWindows(Split(parser.Get("data")), features, gate);
  if (!data.ok()) return parser.BadInput(data.status().ToString());
  Result<stroke::Mlp> model = stroke::Mlp::Load(parser.Get("model"));
  if (!model.ok()) return parser.BadInput(model.status().ToString());
  const int classes = gate ? 2 : kTypes;
  if (model->shape().inputs != data->x.rows() || model->shape().classes != classes) {
    return parser.BadInput(StrCat(parser.Get("model"), ": model has ", model->shape().ToString(), ", expected ",
                                  data->x.rows(), "-*-", classes, gate ? " (a gate)" : ""));
  }
  Result<stroke::Evaluation> e = stroke::Evaluate(*model, data->x, data->labels);
  if (!e.ok()) return parser.BadInput(e.status().ToString());
  std::printf("accuracy %.2f %% on %lld windows\n", 100.0 * e->accuracy, static_cast<long long>(data->x.cols()));
  PrintConfusion(e->confusion);
  if (parser.Has("plot") && !gate) {
    StrokeScore score;
    for (int r = 0; r < kTypes; ++r) {
      for (int c = 0; c < kTypes; ++c) score.confusion[static_cast<size_t>(r)][static_cast<size_t>(c)] = static_cast<size_t>(e->confusion(r, c));
    }
    score.truth = score.detected = score.matched = static_cast<size_t>(data->x.cols());
    score.accuracy = e->accuracy;
    const Status plotted = WriteConfusionPlot(score, parser.Get("plot"));
    if (!plotted.ok()) return parser.Failure(plotted.ToString());
  }
  if (parser.IsSet("errors")) {
    const Eigen::MatrixXf p = model->PredictBatch(data->x);
    for (Eigen::Index j = 0; j < p.cols(); ++j) {
      Eigen::Index best = 0;
      p.col(j).maxCoeff(&best);
      if (static_cast<int>(best) == data->labels[static_cast<size_t>(j)]) continue;
      const auto label = [&](Eigen::Index i) { return gate ? kGateLabels[i] : TypeLabel(i); };
      std::printf("%s: %s taken for %s (p %.3f, true class p %.3f)\n", data->names[static_cast<size_t>(j)].c_str(),
                  label(data->labels[static_cast<size_t>(j)]), label(best), p(best, j), p(data->labels[static_cast<size_t>(j)], j));
    }
  }
  return kExitOk;
}

}  // namespace

int RunStrokes(const std::vector<std::string>& args) {
  static const char* kUsage =
      "usage: ttvision strokes dataset|train|test [options]   (each prints --help)\n"
      "  dataset  labelled pose windows from rendered strokes through the racket pipeline\n"
      "  train    train the stroke classifier on them\n"
      "  test     a model's accuracy and confusion matrix on them\n";
  if (args.empty() || args[0] == "--help" || args[0] == "-h") {
    std::cout << kUsage;
    return args.empty() ? kExitBadInput : kExitOk;
  }
  const std::vector<std::string> rest(args.begin() + 1, args.end());
  if (args[0] == "dataset") return RunDataset(rest);
  if (args[0] == "train") return RunTrain(rest);
  if (args[0] == "test") return RunTest(rest);
  std::cerr << "ttvision strokes: unknown subcommand '" << args[0] << "' (dataset | train | test)\n";
  return kExitBadInput;
}

}  // namespace ttv
