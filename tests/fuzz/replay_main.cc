// fuzz_replay NAME PATH...: runs every file of each PATH (a file or a folder, recursively)
// through the harness NAME once, as libFuzzer would run a corpus: a crash, a sanitizer report
// or a broken TTV_FUZZ_CHECK aborts with the file's name printed first. `fuzz_replay --list`
// names the harnesses. ctest runs it over tests/fuzz/corpus/NAME (tests/fuzz/CMakeLists.txt).
#include <algorithm>
#include <cstdlib>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "fuzz_registry.h"

int main(int argc, char** argv) {
  namespace fs = std::filesystem;
  auto& registry = ttv::fuzz::Registry();
  if (argc == 2 && std::string(argv[1]) == "--list") {
    for (const auto& [name, fn] : registry) std::printf("%s\n", name.c_str());
    return 0;
  }
  if (argc < 3) {
    std::fprintf(stderr, "usage: fuzz_replay NAME PATH... | fuzz_replay --list\n");
    return 2;
  }
  const auto target = registry.find(argv[1]);
  if (target == registry.end()) {
    std::fprintf(stderr, "fuzz_replay: no harness %s (fuzz_replay --list)\n", argv[1]);
    return 2;
  }
  std::vector<fs::path> files;
  for (int i = 2; i < argc; ++i) {
    const fs::path path = argv[i];
    if (fs::is_directory(path)) {
      for (const auto& entry : fs::recursive_directory_iterator(path)) {
        if (entry.is_regular_file()) files.push_back(entry.path());
      }
    } else if (fs::is_regular_file(path)) {
      files.push_back(path);
    } else {
      std::fprintf(stderr, "fuzz_replay: %s: not found\n", argv[i]);
      return 2;
    }
  }
  if (files.empty()) {
    std::fprintf(stderr, "fuzz_replay: no inputs for %s\n", argv[1]);
    return 2;
  }
  std::sort(files.begin(), files.end());
  for (const fs::path& file : files) {
    std::ifstream in(file, std::ios::binary);
    const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    std::fprintf(stderr, "%s\n", file.string().c_str());
    target->second(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size());
  }
  const bool torn_down = ttv::fuzz::RunTeardowns();
  std::printf("%s: %zu inputs replayed\n", argv[1], files.size());
  std::fflush(stdout);
  // A harness that started a server leaves without running static destructors: some of the
  // server's threads outlive ServerApp::Stop() and would use OpenCV's statics while they are
  // destroyed (tests/fuzz/README.md, "Not resolved").
  if (torn_down) std::_Exit(0);
  return 0;
}
