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
#include <map>
#include <numbers>
#include <random>
#include <set>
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
#include "sim/stroke.h"
#include "stroke/contact.h"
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

// "a,b,,c" -> a, b, c.
std::vector<std::string> Split(const std::string& text) {
  std::vector<std::string> out;
  std::stringstream s(text);
  std::string item;
  while (std::getline(s, item, ',')) {
    if (!item.empty()) out.push_back(item);
  }
  return out;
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
  parser.Option("player", "STYLE[,STYLE..]|all",
                "override the scenario's player profile: one style, a list (each seed rendered for each), or all of "
                "them (club, pro, junior, tall, penhold, lefty, looper, compact, veteran)");
  parser.Flag("truth",
              "instead of rendering, take the scene's true racket poses at the frame times, with noise "
              "(--pose-noise-mm, --pose-noise-deg): fast, for many styles");
  parser.Option("pose-noise-mm", "MM", "with --truth: the position noise's sigma per pose", "1.0");
  parser.Option("pose-noise-deg", "DEG", "with --truth: the normal's noise sigma per pose", "0.5");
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
  // The 6D window and the contact's quantities (stroke/contact.h), so that every feature set
  // can be trained from one file.
  stroke::WindowOptions window;
  window.features = stroke::WindowFeatures::kPoseContact;
  const int pose_values = window.samples * stroke::ValuesPerSample(window.features);
  const bool tty = ::isatty(STDERR_FILENO) != 0;
  std::ostringstream out;
  out << "seed,stroke,type,player,kind";
  for (int i = 0; i < pose_values; ++i) out << ",v" << i;
  for (int i = 0; i < stroke::kContactFeatures; ++i) out << ",c" << i;
  out << "\n";
  size_t written = 0, skipped = 0, peaks = 0, peaks_at_contact = 0;
  // Per type, the contact's quantities (the README's "what a stroke type is, in numbers").
  using QuantityLists = std::array<std::vector<double>, 6>;
  std::array<QuantityLists, kTypes> quantities;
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
  std::vector<std::string> players;
  if (!parser.Has("player")) {
    players.push_back(loaded->scene.player);
  } else if (parser.Get("player") == "all") {
    players = sim::PlayerStyleNames();
  } else {
    for (const std::string& name : Split(parser.Get("player"))) {
      if (const Result<sim::PlayerProfile> profile = sim::MakePlayerProfile(name); !profile.ok()) {
        return parser.BadInput(profile.status().message());
      }
      players.push_back(name);
    }
  }
  const bool truth = parser.IsSet("truth");
  double noise_mm = 0.0, noise_deg = 0.0;
  if (!ParseDouble(parser.Get("pose-noise-mm"), &noise_mm) || noise_mm < 0.0) {
    return parser.BadInput("--pose-noise-mm: expected a number >= 0, got '" + parser.Get("pose-noise-mm") + "'");
  }
  if (!ParseDouble(parser.Get("pose-noise-deg"), &noise_deg) || noise_deg < 0.0) {
    return parser.BadInput("--pose-noise-deg: expected a number >= 0, got '" + parser.Get("pose-noise-deg") + "'");
  }
  if (truth && parser.Has("poses-in")) return parser.BadInput("--truth and --poses-in exclude each other");
  const uint64_t runs = (last - first + 1) * players.size();
  for (uint64_t run = 0; run < runs; ++run) {
    const uint64_t seed = first + run / players.size();
    sim::SimulatorOptions scenario = *loaded;
    scenario.scene.seed = seed;
    scenario.scene.player = players[run % players.size()];
    Result<std::unique_ptr<sim::Simulator>> simulator = sim::Simulator::Create(scenario);
    if (!simulator.ok()) return parser.BadInput(simulator.status().ToString());
    const sim::Simulator& sim = **simulator;
    if (sim.scene().strokes().empty()) return parser.BadInput("scenario '" + parser.Get("scenario") + "' has no strokes");
    // DIR/seed_N.csv, or DIR/STYLE_seed_N.csv for several styles.
    const auto pose_file = [&](const std::string& dir) {
      return players.size() > 1 ? StrCat(dir, "/", scenario.scene.player, "_seed_", seed, ".csv")
                                : StrCat(dir, "/seed_", seed, ".csv");
    };
    std::vector<stroke::PoseSample> poses;
    if (parser.Has("poses-in")) {
      Result<std::vector<stroke::PoseSample>> read = ReadPoseCsv(pose_file(parser.Get("poses-in")));
      if (!read.ok()) return parser.BadInput(read.status().ToString());
      poses = std::move(*read);
    }
    if (truth) {
      // The true poses at mid-exposure of cam0's frames, with white noise.
      std::mt19937_64 rng(seed * 7919 + run);
      std::normal_distribution<double> noise(0.0, 1.0);
      const double half_exposure = 0.5 * sim.rig().cameras.front().exposure_s;
      for (uint64_t k = 0; k < sim.num_frames(); ++k) {
        const std::optional<double> end = sim.ExposureEnd(0, k);
        if (!end) continue;
        const double t = *end - half_exposure;
        const sim::SceneSample sample = sim.scene().At(t);
        if (!sample.racket) continue;
        stroke::PoseSample pose;
        pose.timestamp_ns = scenario.start_time_ns + SecondsToNanos(t);
        pose.position = sample.racket->position +
                        1e-3 * noise_mm * Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
        const Eigen::Vector3d tilt = noise_deg * std::numbers::pi / 180.0 *
                                     Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
        pose.normal = (sample.racket->normal() + tilt.cross(sample.racket->normal())).normalized();
        if (poses.empty() || pose.timestamp_ns > poses.back().timestamp_ns) poses.push_back(pose);
      }
    }
    std::unique_ptr<Pipeline> pipeline;
    if (!parser.Has("poses-in") && !truth) {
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
        std::fprintf(stderr, "\rstrokes dataset: %s seed %llu (%llu of %llu), frame %llu/%llu   ",
                     scenario.scene.player.c_str(), static_cast<unsigned long long>(seed), static_cast<unsigned long long>(run + 1),
                     static_cast<unsigned long long>(runs), static_cast<unsigned long long>(k + 1),
                     static_cast<unsigned long long>(frames));
      }
    }
    if (parser.Has("poses-out")) {
      const std::string csv = FormatPoseCsv(poses);
      const std::string path = pose_file(parser.Get("poses-out"));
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
      if (const auto q = stroke::MeasureContact(stroke::ContactOptions{}, poses, contacts_ns[i])) {
        QuantityLists& lists = quantities[static_cast<size_t>(type - 1)];
        lists[0].push_back(q->speed_mps);
        lists[1].push_back(q->direction_azimuth_deg);
        lists[2].push_back(q->direction_elevation_deg);
        lists[3].push_back(q->face_angle_deg);
        lists[4].push_back(q->face_turn_rate_dps);
        lists[5].push_back(q->roll_rate_dps);
      }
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
  std::printf("\nthe contact's quantities per type, 5th-95th percentile (stroke/contact.h):\n%-12s %12s %14s %14s %14s %14s %14s\n",
              "type", "speed m/s", "azimuth deg", "elevation deg", "face deg", "turn deg/s", "roll deg/s");
  for (int t = 0; t < kTypes; ++t) {
    std::printf("%-12s", TypeLabel(t));
    for (size_t q = 0; q < 6; ++q) {
      std::vector<double> v = quantities[static_cast<size_t>(t)][q];
      if (v.empty()) {
        std::printf(" %14s", "-");
        continue;
      }
      std::sort(v.begin(), v.end());
      const auto at = [&](double f) { return v[static_cast<size_t>(std::lround(f * static_cast<double>(v.size() - 1)))]; };
      char cell[32];
      std::snprintf(cell, sizeof(cell), q == 0 ? "%.1f..%.1f" : "%.0f..%.0f", at(0.05), at(0.95));
      std::printf(" %*s", q == 0 ? 12 : 14, cell);
    }
    std::printf("\n");
  }
  return kExitOk;
}

struct Windows {
  Eigen::MatrixXf x;  // inputs x n
  std::vector<int> labels;  // 0..4
  std::vector<std::string> names;  // per window: "FILE:LINE (STYLE seed S, stroke K)"
  std::vector<std::string> players;  // per window: the player's style
};

// Reads the CSVs of `strokes dataset`, keeping the values of `features`: the contact windows
// labelled by type (0..4), or with `gate` the swing-peak windows labelled 1 at a contact, else 0.
// Errors name the file and line.
Result<Windows> ReadWindows(const std::vector<std::string>& paths, stroke::WindowFeatures features, bool gate) {
  const stroke::WindowOptions full;  // the file holds the 6D window, and since issue 27 the contact's
  stroke::WindowOptions chosen = full;
  chosen.features = features;
  const bool wants_contact = features == stroke::WindowFeatures::kPoseContact || features == stroke::WindowFeatures::kContact;
  std::vector<std::vector<float>> rows;
  std::vector<int> labels;
  std::vector<std::string> names, players;
  for (const std::string& path : paths) {
    Result<std::string> text = ReadFileToString(path);
    if (!text.ok()) return text.status();
    std::istringstream in(*text);
    std::string line;
    int number = 0;
    size_t lead = 5;  // seed,stroke,type,player,kind; files before the kind column have 4
    size_t contact_columns = 0;  // c0..c9 after the window, since issue 27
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
        if (line.find(",c0") != std::string::npos) contact_columns = stroke::kContactFeatures;
        if (wants_contact && contact_columns == 0) {
          return Status::Invalid(StrCat(path, ":1: no contact columns (c0..c9): written before `strokes dataset` had "
                                              "them; --features ", stroke::WindowFeaturesName(features), " needs them"));
        }
        continue;
      }
      if (line.empty()) continue;
      const std::vector<std::string> cells = SplitCsvLine(line);
      if (cells.size() != lead + static_cast<size_t>(full.size()) + contact_columns) {
        return Status::Invalid(StrCat(path, ":", number, ": ", cells.size(), " columns, expected ",
                                      lead + full.size() + contact_columns));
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
        if (features == stroke::WindowFeatures::kPose || features == stroke::WindowFeatures::kPoseContact) values[static_cast<size_t>(i)] = v;
        else if (features == stroke::WindowFeatures::kPosition && component < 3) values[static_cast<size_t>(sample * k + component)] = v;
        else if (features == stroke::WindowFeatures::kOrientation && component >= 3) values[static_cast<size_t>(sample * k + component - 3)] = v;
      }
      if (wants_contact) {
        const size_t base = static_cast<size_t>(chosen.size() - stroke::kContactFeatures);
        for (int i = 0; i < stroke::kContactFeatures; ++i) {
          char* stop = nullptr;
          const std::string& c = cells[lead + static_cast<size_t>(full.size() + i)];
          const float v = std::strtof(c.c_str(), &stop);
          if (c.empty() || *stop != '\0' || !std::isfinite(v)) {
            return Status::Invalid(StrCat(path, ":", number, ": c", i, " '", c, "' is not a number"));
          }
          values[base + static_cast<size_t>(i)] = v;
        }
      }
      rows.push_back(std::move(values));
      names.push_back(StrCat(path, ":", number, " (", cells[3], " seed ", cells[0], ", stroke ", cells[1], ")"));
      players.push_back(cells[3]);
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
  w.players = std::move(players);
  return w;
}

// --features; the exit code on a bad value.
std::optional<int> FeaturesArg(const ArgParser& parser, stroke::WindowFeatures* features) {
  if (stroke::ParseWindowFeatures(parser.Get("features"), features)) return std::nullopt;
  return parser.BadInput("--features: expected pose | position | orientation | pose+contact | contact, got '" +
                         parser.Get("features") + "'");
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

// Per style (the dataset's player column): windows, accuracy of the decided ones, abstentions
// (top probability under `abstain_below`), correct of all, and the confusion with a column for
// the abstained.
struct StyleScore {
  int windows = 0, decided = 0, correct = 0, abstained = 0;
  Eigen::MatrixXi confusion;  // classes x (classes + 1): the last column abstained
};

std::map<std::string, StyleScore> ScoreByStyle(const stroke::Mlp& model, const Windows& data, double abstain_below,
                                               const std::vector<size_t>* only = nullptr) {
  const int classes = model.shape().classes;
  std::map<std::string, StyleScore> out;
  const Eigen::MatrixXf p = model.PredictBatch(data.x);
  const auto score = [&](size_t j) {
    StyleScore& s = out[data.players[j]];
    if (s.confusion.size() == 0) s.confusion = Eigen::MatrixXi::Zero(classes, classes + 1);
    Eigen::Index best = 0;
    const float top = p.col(static_cast<Eigen::Index>(j)).maxCoeff(&best);
    const int truth = data.labels[j];
    ++s.windows;
    if (top < abstain_below) {
      ++s.abstained;
      ++s.confusion(truth, classes);
      return;
    }
    ++s.decided;
    ++s.confusion(truth, best);
    if (best == truth) ++s.correct;
  };
  if (only) {
    for (size_t j : *only) score(j);
  } else {
    for (size_t j = 0; j < data.labels.size(); ++j) score(j);
  }
  return out;
}

void PrintStyleRow(const std::string& style, const StyleScore& s) {
  std::printf("%-10s %7d %9.2f %% %8.2f %% %9.2f %%\n", style.c_str(), s.windows,
              s.decided > 0 ? 100.0 * s.correct / s.decided : 0.0, 100.0 * s.abstained / std::max(1, s.windows),
              100.0 * s.correct / std::max(1, s.windows));
}

void PrintByStyle(const stroke::Mlp& model, const Windows& data, double abstain_below, bool gate) {
  const std::map<std::string, StyleScore> styles = ScoreByStyle(model, data, abstain_below);
  std::printf("\nby style (abstaining below p %.2f):\n%-10s %7s %11s %10s %11s\n", abstain_below, "style", "windows",
              "accuracy", "abstained", "correct");
  for (const auto& [style, s] : styles) PrintStyleRow(style, s);
  if (gate || styles.size() < 2) return;
  for (const auto& [style, s] : styles) {
    std::printf("\n%s (rows true; columns predicted, then abstained):\n", style.c_str());
    for (int r = 0; r < s.confusion.rows(); ++r) {
      std::printf("  %-12s", TypeLabel(r));
      for (int c = 0; c < s.confusion.cols(); ++c) std::printf(" %5d", s.confusion(r, c));
      std::printf("\n");
    }
  }
}

// --epochs, --hidden and --seed, shared by `strokes train` and `strokes loso`.
void AddTrainingOptions(ArgParser* parser) {
  parser->Option("epochs", "N", "training epochs", "60");
  parser->Option("hidden", "N", "hidden units (default: 128, the gate 32)");
  parser->Option("seed", "N", "split, initialisation, shuffling and dropout seed", "1");
}

// What `strokes train` and `strokes loso` train: the gate or the classifier, on which features
// (default: contact for the classifier, pose for the gate, as shipped), how and with how many
// hidden units.
struct Training {
  bool gate = false;
  stroke::WindowFeatures features = stroke::WindowFeatures::kContact;
  stroke::TrainOptions options;
  std::optional<int> hidden;

  // The network for `inputs` inputs: inputs-128-5, the gate inputs-32-2, or --hidden units.
  stroke::MlpShape Shape(int inputs) const {
    stroke::MlpShape shape;
    shape.inputs = inputs;
    if (gate) {
      shape.hidden = 32;
      shape.classes = 2;
    }
    if (hidden) shape.hidden = *hidden;
    return shape;
  }
};

// The exit code on a bad value.
std::optional<int> ParseTraining(const ArgParser& parser, Training* t) {
  t->gate = parser.IsSet("gate");
  t->features = t->gate ? stroke::WindowFeatures::kPose : stroke::WindowFeatures::kContact;
  if (parser.Has("features")) {
    if (auto exit = FeaturesArg(parser, &t->features)) return exit;
  }
  char* end = nullptr;
  t->options.epochs = static_cast<int>(std::strtol(parser.Get("epochs").c_str(), &end, 10));
  if (*end != '\0' || t->options.epochs < 1) return parser.BadInput("--epochs: expected a positive integer");
  t->options.seed = std::strtoull(parser.Get("seed").c_str(), &end, 10);
  if (*end != '\0') return parser.BadInput("--seed: expected an integer >= 0");
  if (parser.Has("hidden")) {
    t->hidden = static_cast<int>(std::strtol(parser.Get("hidden").c_str(), &end, 10));
    if (*end != '\0' || *t->hidden < 1) return parser.BadInput("--hidden: expected a positive integer");
  }
  return std::nullopt;
}

// --abstain-below (0 for a gate, which does not abstain); the exit code on a bad value.
std::optional<int> AbstainArg(const ArgParser& parser, bool gate, double* abstain_below) {
  if (!ParseDouble(parser.Get("abstain-below"), abstain_below) || *abstain_below < 0.0 || *abstain_below > 1.0) {
    return parser.BadInput("--abstain-below: expected a probability in [0, 1], got '" + parser.Get("abstain-below") + "'");
  }
  if (gate) *abstain_below = 0.0;
  return std::nullopt;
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
  parser.Option("features", "pose|position|orientation|pose+contact|contact",
                "the window's values (Table 2), with or without the contact's quantities (stroke/contact.h); "
                "default: contact for the classifier, pose for the gate (as shipped)");
  AddTrainingOptions(&parser);
  if (auto exit = parser.Parse(args)) return *exit;
  if (!parser.Has("data") || !parser.Has("out")) return parser.BadInput("--data and --out are required");
  Training training;
  if (auto exit = ParseTraining(parser, &training)) return *exit;
  const bool gate = training.gate;
  Result<Windows> data = ReadWindows(Split(parser.Get("data")), training.features, gate);
  if (!data.ok()) return parser.BadInput(data.status().ToString());
  const stroke::MlpShape shape = training.Shape(static_cast<int>(data->x.rows()));
  const bool tty = ::isatty(STDERR_FILENO) != 0;
  Result<stroke::TrainedMlp> trained =
      stroke::Train(shape, training.options, data->x, data->labels, [&](int epoch, int epochs, double loss, double accuracy) {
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
  parser.Option("features", "pose|position|orientation|pose+contact|contact",
                "the window's values the model was trained on (default: from the model's inputs)");
  parser.Option("abstain-below", "P", "the classifier abstains below this top probability (stroke.abstain_below)", "0.6");
  if (auto exit = parser.Parse(args)) return *exit;
  if (!parser.Has("data") || !parser.Has("model")) return parser.BadInput("--data and --model are required");
  Result<stroke::Mlp> model = stroke::Mlp::Load(parser.Get("model"));
  if (!model.ok()) return parser.BadInput(model.status().ToString());
  stroke::WindowFeatures features = stroke::WindowFeatures::kPose;
  if (parser.Has("features")) {
    if (auto exit = FeaturesArg(parser, &features)) return *exit;
  } else if (const auto inferred = stroke::WindowOptions{}.FeaturesFor(model->shape().inputs)) {
    features = *inferred;
  }
  const bool gate = parser.IsSet("gate");
  double abstain_below = 0.0;
  if (auto exit = AbstainArg(parser, gate, &abstain_below)) return *exit;
  Result<Windows> data = ReadWindows(Split(parser.Get("data")), features, gate);
  if (!data.ok()) return parser.BadInput(data.status().ToString());
  const int classes = gate ? 2 : kTypes;
  if (model->shape().inputs != data->x.rows() || model->shape().classes != classes) {
    return parser.BadInput(StrCat(parser.Get("model"), ": model has ", model->shape().ToString(), ", expected ",
                                  data->x.rows(), "-*-", classes, gate ? " (a gate)" : ""));
  }
  Result<stroke::Evaluation> e = stroke::Evaluate(*model, data->x, data->labels);
  if (!e.ok()) return parser.BadInput(e.status().ToString());
  std::printf("accuracy %.2f %% on %lld windows\n", 100.0 * e->accuracy, static_cast<long long>(data->x.cols()));
  PrintConfusion(e->confusion);
  PrintByStyle(*model, *data, abstain_below, gate);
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

// Leave one style out: for each style in the data, train on the others' windows and score the
// held-out one.
int RunLoso(const std::vector<std::string>& args) {
  ArgParser parser("strokes loso",
                   "Leave-one-style-out validation: for each player style in the windows of `strokes dataset`, "
                   "train the classifier (or with --gate the gate) on the other styles and score the held-out "
                   "one; prints a table (accuracy of the decided windows, abstentions, correct of all).");
  parser.Flag("gate", "the gate instead of the classifier");
  parser.Option("data", "FILE.csv[,FILE.csv...]", "windows of several styles");
  parser.Option("features", "pose|position|orientation|pose+contact|contact",
                "the inputs (default: contact for the classifier, pose for the gate, as shipped)");
  AddTrainingOptions(&parser);
  parser.Option("abstain-below", "P", "the classifier abstains below this top probability", "0.6");
  if (auto exit = parser.Parse(args)) return *exit;
  if (!parser.Has("data")) return parser.BadInput("--data is required");
  Training training;
  if (auto exit = ParseTraining(parser, &training)) return *exit;
  const bool gate = training.gate;
  const stroke::WindowFeatures features = training.features;
  double abstain_below = 0.0;
  if (auto exit = AbstainArg(parser, gate, &abstain_below)) return *exit;
  Result<Windows> data = ReadWindows(Split(parser.Get("data")), features, gate);
  if (!data.ok()) return parser.BadInput(data.status().ToString());
  const std::set<std::string> styles(data->players.begin(), data->players.end());
  if (styles.size() < 2) return parser.BadInput("the data has one style only: nothing to leave out");
  const stroke::MlpShape shape = training.Shape(static_cast<int>(data->x.rows()));
  const bool tty = ::isatty(STDERR_FILENO) != 0;
  std::printf("leave one style out (%s, %s, abstaining below p %.2f):\n%-10s %7s %11s %10s %11s\n",
              gate ? "the gate" : "the classifier", stroke::WindowFeaturesName(features), abstain_below, "held out",
              "windows", "accuracy", "abstained", "correct");
  StyleScore total;
  for (const std::string& style : styles) {
    std::vector<size_t> train, test;
    for (size_t j = 0; j < data->players.size(); ++j) (data->players[j] == style ? test : train).push_back(j);
    Eigen::MatrixXf x(data->x.rows(), static_cast<Eigen::Index>(train.size()));
    std::vector<int> labels;
    for (size_t i = 0; i < train.size(); ++i) {
      x.col(static_cast<Eigen::Index>(i)) = data->x.col(static_cast<Eigen::Index>(train[i]));
      labels.push_back(data->labels[train[i]]);
    }
    Result<stroke::TrainedMlp> trained = stroke::Train(shape, training.options, x, labels, [&](int epoch, int epochs, double, double) {
      if (tty) std::fprintf(stderr, "\rstrokes loso: without %s, epoch %d/%d   ", style.c_str(), epoch, epochs);
    });
    if (tty) std::fprintf(stderr, "\r%60s\r", "");
    if (!trained.ok()) return parser.BadInput(StrCat("without ", style, ": ", trained.status().ToString()));
    const StyleScore s = ScoreByStyle(trained->model, *data, abstain_below, &test).at(style);
    PrintStyleRow(style, s);
    total.windows += s.windows;
    total.decided += s.decided;
    total.correct += s.correct;
    total.abstained += s.abstained;
  }
  PrintStyleRow("all", total);
  return kExitOk;
}

}  // namespace

int RunStrokes(const std::vector<std::string>& args) {
  static const char* kUsage =
      "usage: ttvision strokes dataset|train|test|loso [options]   (each prints --help)\n"
      "  dataset  labelled pose windows from rendered strokes through the racket pipeline\n"
      "  train    train the stroke classifier on them\n"
      "  test     a model's accuracy and confusion matrix on them, per style\n"
      "  loso     leave-one-style-out validation\n";
  if (args.empty() || args[0] == "--help" || args[0] == "-h") {
    std::cout << kUsage;
    return args.empty() ? kExitBadInput : kExitOk;
  }
  const std::vector<std::string> rest(args.begin() + 1, args.end());
  if (args[0] == "dataset") return RunDataset(rest);
  if (args[0] == "train") return RunTrain(rest);
  if (args[0] == "test") return RunTest(rest);
  if (args[0] == "loso") return RunLoso(rest);
  std::cerr << "ttvision strokes: unknown subcommand '" << args[0] << "' (dataset | train | test | loso)\n";
  return kExitBadInput;
}

}  // namespace ttv
