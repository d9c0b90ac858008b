// Running the real ttvision binary (TTV_BINARY, set by CMake) from end-to-end tests: exit code,
// stdout and stderr of one command line.
#pragma once

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace ttv::testing {

struct RunResult {
  int exit_code = -1;
  std::string out, err;
};

inline std::string Slurp(const std::filesystem::path& path) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

inline size_t Lines(const std::string& text) {
  return static_cast<size_t>(std::count(text.begin(), text.end(), '\n'));
}

// Runs `ttvision ARGS` with stdin closed; its output goes through files in `dir`.
inline RunResult RunTtvision(const std::filesystem::path& dir, const std::string& args) {
  const std::filesystem::path out = dir / "stdout", err = dir / "stderr";
  const std::string command = std::string(TTV_BINARY) + " " + args + " >" + out.string() + " 2>" +
                              err.string() + " </dev/null";
  const int status = std::system(command.c_str());
  RunResult run;
  run.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  run.out = Slurp(out);
  run.err = Slurp(err);
  return run;
}

// Inputs that a suite's tests share and only read (a simulated dataset, say) made once for all
// of them: ctest runs every test of a suite as a process of its own, and each would otherwise
// make them again. `make(dir)` fills `dir`; it is called at most once per ttvision binary and
// `key` (the command that makes them), under a lock, so that tests run side by side wait for
// the first one. The folder lives under TTV_FIXTURE_ROOT (the build tree, set by CMake).
// Returns the folder, or an empty path if `make` failed.
template <typename Make>
std::filesystem::path SharedFixture(const std::string& name, const std::string& key, Make make) {
  namespace fs = std::filesystem;
  const fs::path root = TTV_FIXTURE_ROOT;
  fs::create_directories(root);
  const fs::path dir = root / name, stamp_file = root / (name + ".stamp");
  struct stat binary {};
  ::stat(TTV_BINARY, &binary);
  const std::string stamp = key + "\n" + std::to_string(binary.st_size) + " " + std::to_string(binary.st_mtim.tv_sec) +
                            "." + std::to_string(binary.st_mtim.tv_nsec) + "\n";
  const int lock = ::open((root / (name + ".lock")).c_str(), O_CREAT | O_RDWR, 0644);
  if (lock >= 0) ::flock(lock, LOCK_EX);
  fs::path made = dir;
  if (Slurp(stamp_file) != stamp) {
    std::error_code ec;
    fs::remove(stamp_file, ec);
    fs::remove_all(dir, ec);
    fs::create_directories(dir);
    if (make(dir)) {
      std::ofstream(stamp_file) << stamp;
    } else {
      made.clear();
    }
  }
  if (lock >= 0) ::close(lock);  // releases the lock
  return made;
}

}  // namespace ttv::testing
