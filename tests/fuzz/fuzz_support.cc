#include <fcntl.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>

#include "fuzz_target.h"
#include "fuzz_registry.h"

namespace ttv::fuzz {

std::map<std::string, TargetFn>& Registry() {
  static std::map<std::string, TargetFn> registry;
  return registry;
}

bool Register(const char* name, TargetFn fn) {
  Registry()[name] = fn;
  return true;
}

std::vector<std::string> SplitInput(const uint8_t* data, size_t size, size_t parts) {
  std::vector<std::string> out;
  std::string_view rest = AsText(data, size);
  while (out.size() + 1 < parts) {
    const size_t at = rest.find(kSeparator);
    if (at == std::string_view::npos) break;
    out.emplace_back(rest.substr(0, at));
    rest.remove_prefix(at + kSeparator.size());
  }
  out.emplace_back(rest);
  out.resize(parts);
  return out;
}

namespace {

struct Scratch {
  std::string dir;
  Scratch() {
    const std::filesystem::path base =
        std::filesystem::is_directory("/dev/shm") ? "/dev/shm" : std::filesystem::temp_directory_path();
    dir = (base / ("ttv-fuzz-" + std::to_string(::getpid()))).string();
    std::filesystem::create_directories(dir);
  }
  ~Scratch() {
    std::error_code ignored;
    std::filesystem::remove_all(dir, ignored);
  }
};

}  // namespace

const std::string& ScratchDir() {
  static const Scratch scratch;
  return scratch.dir;
}

std::string WriteScratch(const std::string& name, std::string_view bytes) {
  const std::string path = (std::filesystem::path(ScratchDir()) / name).string();
  std::filesystem::create_directories(std::filesystem::path(path).parent_path());
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  return path;
}

namespace {
std::vector<std::function<void()>>& Teardowns() {
  static auto* teardowns = new std::vector<std::function<void()>>();  // never destroyed
  return *teardowns;
}
}  // namespace

void AtTeardown(std::function<void()> fn) { Teardowns().push_back(std::move(fn)); }

bool RunTeardowns() {
  static bool done = false;
  if (done || Teardowns().empty()) return false;
  done = true;
  for (auto it = Teardowns().rbegin(); it != Teardowns().rend(); ++it) (*it)();
  return true;
}

void CheckFailed(const char* condition, const char* file, int line) {
  std::fprintf(stderr, "\nfuzz property violated: %s (%s:%d)\n", condition, file, line);
  std::fflush(stderr);
  std::abort();
}

Quiet::Quiet() {
  std::fflush(stdout);
  std::fflush(stderr);
  saved_out_ = ::dup(STDOUT_FILENO);
  saved_err_ = ::dup(STDERR_FILENO);
  const int null = ::open("/dev/null", O_WRONLY);
  if (null >= 0) {
    ::dup2(null, STDOUT_FILENO);
    ::dup2(null, STDERR_FILENO);
    ::close(null);
  }
}

Quiet::~Quiet() {
  std::fflush(stdout);
  std::fflush(stderr);
  if (saved_out_ >= 0) ::dup2(saved_out_, STDOUT_FILENO), ::close(saved_out_);
  if (saved_err_ >= 0) ::dup2(saved_err_, STDERR_FILENO), ::close(saved_err_);
}

}  // namespace ttv::fuzz

#ifdef TTV_LIBFUZZER
// The fuzz_NAME executable: libFuzzer calls this for every input.
extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const ttv::fuzz::TargetFn target = [] {
    const auto found = ttv::fuzz::Registry().find(TTV_FUZZ_NAME);
    if (found == ttv::fuzz::Registry().end()) {
      std::fprintf(stderr, "fuzz: no harness %s\n", TTV_FUZZ_NAME);
      std::abort();
    }
    return found->second;
  }();
  static uint64_t inputs = 0;
  if (inputs++ % 256 == 0) {
    std::atexit([] {
      // Not through the static destructors: see replay_main.cc.
      if (ttv::fuzz::RunTeardowns()) std::_Exit(0);
    });
  }
  return target(data, size);
}
#endif
