// The `ttvision` command line: subcommands with their own options. Every command prints
// --help, exits 2 with one line on bad input and 1 on failure (CONTRACTS.md).
#pragma once

#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace ttv {

constexpr int kExitOk = 0;
constexpr int kExitFailure = 1;
constexpr int kExitBadInput = 2;

// Options of one command: declared, then parsed from argv.
class ArgParser {
 public:
  ArgParser(std::string command, std::string summary);

  // --name VALUE (or --name=VALUE); `value_name` appears in the usage.
  void Option(const std::string& name, const std::string& value_name, const std::string& help,
              std::string default_value = {});
  // --name, no value.
  void Flag(const std::string& name, const std::string& help);
  // Positional arguments, in order; required unless `optional`.
  void Positional(const std::string& name, const std::string& help, bool optional = false);

  // Parses; on --help prints the usage and returns kExitOk, on error prints one line and
  // returns kExitBadInput. Returns nullopt when the command should go on.
  std::optional<int> Parse(const std::vector<std::string>& args);

  const std::string& Get(const std::string& name) const;  // option or positional
  bool Has(const std::string& name) const;               // given on the command line
  bool IsSet(const std::string& flag) const;
  std::string Usage() const;
  // Prints "ttvision <command>: message" to stderr and returns kExitBadInput.
  int BadInput(const std::string& message) const;
  // Prints "ttvision <command>: message" to stderr and returns kExitFailure.
  int Failure(const std::string& message) const;

 private:
  struct Spec {
    std::string name, value_name, help, default_value;
    bool is_flag = false;
    bool optional = false;
  };
  std::string command_, summary_;
  std::vector<Spec> options_;
  std::vector<Spec> positionals_;
  std::map<std::string, std::string> values_;
  std::map<std::string, bool> given_;
};

struct Command {
  std::string name;
  std::string summary;
  std::function<int(const std::vector<std::string>& args)> run;
};

// All subcommands, in the order --help lists them.
const std::vector<Command>& Commands();

// Entry point shared by main() and tests.
int RunCli(int argc, char** argv);

}  // namespace ttv
