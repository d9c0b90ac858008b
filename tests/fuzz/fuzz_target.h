// One libFuzzer harness per parser that takes outside input (tests/fuzz/README.md). A harness
// is written once and builds two ways (tests/fuzz/CMakeLists.txt):
// - FUZZ_ENABLED (clang, -fsanitize=fuzzer,address,undefined): the executable fuzz_NAME, whose
//   LLVMFuzzerTestOneInput runs the harness;
// - otherwise: registered by name in fuzz_replay, which ctest runs over the committed corpus
//   (tests/fuzz/corpus/NAME), in the plain and the sanitizer builds.
//
//   TTV_FUZZ_TARGET(rig_yaml) {
//     const Result<Rig> rig = ParseRig(std::string(AsText(data, size)));
//     TTV_FUZZ_CHECK(rig.ok() || !rig.status().message().empty());
//     return 0;
//   }
//
// TTV_FUZZ_CHECK states a property every input must keep (an error names its problem, a parsed
// value passes its own checks, ...); a violation aborts, which both builds report as a finding.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace ttv::fuzz {

using TargetFn = int (*)(const uint8_t* data, size_t size);

// The registry of harnesses by name (fuzz_registry.h).
bool Register(const char* name, TargetFn fn);

inline std::string_view AsText(const uint8_t* data, size_t size) {
  return {reinterpret_cast<const char*>(data), size};
}

// Splits an input into at most `parts` pieces at the separator line "\n--8<--\n" (a harness that
// needs several files takes them from one input); missing pieces are empty.
std::vector<std::string> SplitInput(const uint8_t* data, size_t size, size_t parts);
inline constexpr std::string_view kSeparator = "\n--8<--\n";

// A per-process scratch folder (in RAM under /dev/shm where it exists), made on first use and
// removed at exit; WriteScratch puts `bytes` in the file `name` there and returns its path.
const std::string& ScratchDir();
std::string WriteScratch(const std::string& name, std::string_view bytes);

[[noreturn]] void CheckFailed(const char* condition, const char* file, int line);

// Work to do before the process exits (a server to stop before static destructors run under its
// threads). fuzz_replay runs it after the last input; a fuzz_NAME executable from an atexit
// handler registered again every 256 inputs, so that it runs before the destructors of whatever
// static objects the inputs made.
void AtTeardown(std::function<void()> fn);
// True when there was something to tear down.
bool RunTeardowns();

// Sends the process's stdout and stderr to /dev/null while alive (a command run in-process
// prints for every input).
class Quiet {
 public:
  Quiet();
  ~Quiet();
  Quiet(const Quiet&) = delete;
  Quiet& operator=(const Quiet&) = delete;

 private:
  int saved_out_ = -1, saved_err_ = -1;
};

}  // namespace ttv::fuzz

#define TTV_FUZZ_CHECK(condition) \
  ((condition) ? (void)0 : ::ttv::fuzz::CheckFailed(#condition, __FILE__, __LINE__))

// Registers the harness by name: fuzz_replay runs it by name, and a fuzz_NAME executable's
// LLVMFuzzerTestOneInput (fuzz_support.cc) runs the one its TTV_FUZZ_NAME names.
#define TTV_FUZZ_TARGET(name)                                                        \
  static int TtvFuzz_##name(const uint8_t* data, size_t size);                       \
  [[maybe_unused]] static const bool kTtvFuzzRegistered_##name =                     \
      ::ttv::fuzz::Register(#name, &TtvFuzz_##name);                                 \
  static int TtvFuzz_##name(const uint8_t* data, size_t size)
