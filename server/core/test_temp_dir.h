// For tests: this process's own temporary folder, removed when the test program exits.
#pragma once

#include <unistd.h>

#include <filesystem>
#include <map>
#include <string>

namespace ttv::testing {

// <tmp>/<prefix>_<pid>, created on first use.
inline std::filesystem::path ProcessTempDir(const std::string& prefix) {
  struct Remover {
    std::filesystem::path dir;
    ~Remover() {
      std::error_code error;
      std::filesystem::remove_all(dir, error);
    }
  };
  static std::map<std::string, Remover> dirs;
  auto it = dirs.find(prefix);
  if (it == dirs.end()) {
    it = dirs.emplace(prefix, Remover{std::filesystem::temp_directory_path() /
                                      (prefix + "_" + std::to_string(::getpid()))})
             .first;
  }
  std::filesystem::create_directories(it->second.dir);
  return it->second.dir;
}

}  // namespace ttv::testing
