#include "app/cli.h"

#include <cstdio>
#include <iostream>

#include "app/commands.h"
#include "core/logging.h"

namespace ttv {

ArgParser::ArgParser(std::string command, std::string summary)
    : command_(std::move(command)), summary_(std::move(summary)) {}

void ArgParser::Option(const std::string& name, const std::string& value_name,
                       const std::string& help, std::string default_value) {
  options_.push_back({name, value_name, help, default_value, false, true});
  values_[name] = std::move(default_value);
}

void ArgParser::Flag(const std::string& name, const std::string& help) {
  options_.push_back({name, "", help, "", true, true});
}

void ArgParser::Positional(const std::string& name, const std::string& help, bool optional) {
  positionals_.push_back({name, "", help, "", false, optional});
}

std::string ArgParser::Usage() const {
  std::string usage = "usage: ttvision " + command_;
  if (!options_.empty()) usage += " [options]";
  for (const Spec& p : positionals_) usage += p.optional ? " [" + p.name + "]" : " " + p.name;
  usage += "\n\n" + summary_ + "\n";
  if (!positionals_.empty()) {
    usage += "\narguments:\n";
    for (const Spec& p : positionals_) usage += "  " + p.name + "\n      " + p.help + "\n";
  }
  usage += "\noptions:\n";
  for (const Spec& o : options_) {
    usage += "  --" + o.name + (o.is_flag ? "" : " " + o.value_name) + "\n      " + o.help;
    if (!o.default_value.empty()) usage += " (default: " + o.default_value + ")";
    usage += "\n";
  }
  usage += "  --help\n      show this help\n";
  return usage;
}

int ArgParser::BadInput(const std::string& message) const {
  std::cerr << "ttvision " << command_ << ": " << message << "\n";
  return kExitBadInput;
}

int ArgParser::Failure(const std::string& message) const {
  std::cerr << "ttvision " << command_ << ": " << message << "\n";
  return kExitFailure;
}

std::optional<int> ArgParser::Parse(const std::vector<std::string>& args) {
  size_t next_positional = 0;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& arg = args[i];
    if (arg == "--help" || arg == "-h") {
      std::cout << Usage();
      return kExitOk;
    }
    if (arg.rfind("--", 0) == 0 && arg.size() > 2) {
      std::string name = arg.substr(2);
      std::optional<std::string> inline_value;
      if (const size_t eq = name.find('='); eq != std::string::npos) {
        inline_value = name.substr(eq + 1);
        name = name.substr(0, eq);
      }
      const Spec* spec = nullptr;
      for (const Spec& o : options_) {
        if (o.name == name) spec = &o;
      }
      if (spec == nullptr) return BadInput("unknown option --" + name + " (see --help)");
      if (spec->is_flag) {
        if (inline_value) return BadInput("--" + name + " takes no value");
        given_[name] = true;
        continue;
      }
      if (!inline_value) {
        if (i + 1 >= args.size()) return BadInput("--" + name + " needs a value");
        inline_value = args[++i];
      }
      values_[name] = *inline_value;
      given_[name] = true;
      continue;
    }
    if (next_positional >= positionals_.size()) {
      return BadInput("unexpected argument \"" + arg + "\" (see --help)");
    }
    values_[positionals_[next_positional].name] = arg;
    given_[positionals_[next_positional].name] = true;
    ++next_positional;
  }
  for (size_t i = next_positional; i < positionals_.size(); ++i) {
    if (!positionals_[i].optional) {
      return BadInput("missing argument " + positionals_[i].name + " (see --help)");
    }
  }
  return std::nullopt;
}

const std::string& ArgParser::Get(const std::string& name) const {
  static const std::string kEmpty;
  const auto it = values_.find(name);
  return it == values_.end() ? kEmpty : it->second;
}

bool ArgParser::Has(const std::string& name) const { return given_.count(name) != 0; }
bool ArgParser::IsSet(const std::string& flag) const { return Has(flag); }

const std::vector<Command>& Commands() {
  static const std::vector<Command> kCommands = {
      {"serve", "run the live server (cameras, pipeline, dashboard, WebSocket, REST)", RunServe},
      {"simulate", "render a simulated scenario into a dataset with ground truth", RunSimulate},
      {"process", "run the pipeline over a dataset; one Envelope per line (JSONL)", RunProcess},
      {"recording", "what an MCAP recording holds; its messages as Envelope JSONL", RunRecording},
      {"config", "check or print a configuration file", RunConfig},
      {"calibrate", "calibrate a rig from image sets: intrinsics, joint extrinsics, table registration", RunCalibrate},
      {"rig", "show a rig, import OpenCV stereo_calib output, export ROS camera_info", RunRig},
      {"eval", "score results against a dataset's truth.jsonl; prints JSON", RunEval},
      {"predict", "ball tracking and prediction from 3D observations (CSV t,x,y,z)", RunPredict},
      {"fit-bounce", "fit the linear bounce coefficients to observed bounces", RunFitBounce},
      {"fit-flight", "fit the flight model to recorded flights by cross-validation", RunFitFlight},
      {"strokes", "stroke classifier: labelled windows from rendered strokes, training, test", RunStrokes},
      {"classify", "stroke classification from a racket pose sequence (CSV t,x,y,z,nx,ny,nz)", RunClassify},
      {"version", "print the version and the schema version", RunVersion},
  };
  return kCommands;
}

namespace {

std::string TopUsage() {
  std::string usage =
      "usage: ttvision [--log-level LEVEL] <command> [options]\n\n"
      "ttvision: real-time stereo vision for table tennis (ball, racket, strokes).\n\n"
      "commands:\n";
  for (const Command& command : Commands()) {
    usage += "  " + command.name + std::string(12 - std::min<size_t>(command.name.size(), 11), ' ') +
             command.summary + "\n";
  }
  usage +=
      "\nglobal options:\n"
      "  --log-level LEVEL   trace | debug | info | warning | error | off (default: info)\n"
      "  --version           print the version\n"
      "  --help              show this help\n\n"
      "Run 'ttvision <command> --help' for a command's options.\n";
  return usage;
}

}  // namespace

int RunCli(int argc, char** argv) {
  std::vector<std::string> args(argv + 1, argv + argc);
  size_t i = 0;
  for (; i < args.size(); ++i) {
    const std::string& arg = args[i];
    if (arg == "--help" || arg == "-h") {
      std::cout << TopUsage();
      return kExitOk;
    }
    if (arg == "--version") return RunVersion({});
    if (arg == "--log-level" || arg.rfind("--log-level=", 0) == 0) {
      std::string value;
      if (arg == "--log-level") {
        if (i + 1 >= args.size()) {
          std::cerr << "ttvision: --log-level needs a value\n";
          return kExitBadInput;
        }
        value = args[++i];
      } else {
        value = arg.substr(12);
      }
      LogLevel level;
      if (!ParseLogLevel(value, &level)) {
        std::cerr << "ttvision: --log-level: unknown level \"" << value
                  << "\" (trace | debug | info | warning | error | off)\n";
        return kExitBadInput;
      }
      SetLogLevel(level);
      continue;
    }
    break;
  }
  if (i >= args.size()) {
    std::cerr << TopUsage();
    return kExitBadInput;
  }
  const std::string name = args[i];
  if (name == "help") {
    std::cout << TopUsage();
    return kExitOk;
  }
  for (const Command& command : Commands()) {
    if (command.name == name) {
      return command.run(std::vector<std::string>(args.begin() + static_cast<long>(i) + 1,
                                                   args.end()));
    }
  }
  std::cerr << "ttvision: unknown command \"" << name << "\" (see ttvision --help)\n";
  return kExitBadInput;
}

}  // namespace ttv
