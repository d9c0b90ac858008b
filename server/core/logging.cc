#include "core/logging.h"

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <mutex>

#if defined(__SANITIZE_THREAD__)
#include <opencv2/core/utility.hpp>
#endif

namespace ttv {

#if defined(__SANITIZE_THREAD__)
namespace {
// ThreadSanitizer builds (scripts/tsan.sh): OpenCV's parallel loops run on Debian's TBB, which is
// not instrumented, so TSan cannot see their joins and reports every result read after a loop.
// There they run in the calling thread; the project's own threads are what the run checks.
const bool kOpenCvSerialUnderTsan = [] {
  cv::setNumThreads(0);
  return true;
}();
}  // namespace
#endif

namespace {

std::atomic<LogLevel> g_level{LogLevel::kInfo};
std::mutex g_mutex;

char LevelLetter(LogLevel level) {
  switch (level) {
    case LogLevel::kTrace: return 'T';
    case LogLevel::kDebug: return 'D';
    case LogLevel::kInfo: return 'I';
    case LogLevel::kWarning: return 'W';
    case LogLevel::kError: return 'E';
    case LogLevel::kOff: break;
  }
  return '?';
}

const char* Basename(const char* path) {
  std::string_view view(path);
  // Keep "module/file.cc" so that log lines name the module.
  size_t last = view.rfind('/');
  if (last == std::string_view::npos || last == 0) return path;
  size_t prev = view.rfind('/', last - 1);
  return prev == std::string_view::npos ? path : path + prev + 1;
}

}  // namespace

void SetLogLevel(LogLevel level) { g_level.store(level); }
LogLevel GetLogLevel() { return g_level.load(); }

bool ParseLogLevel(std::string_view text, LogLevel* level) {
  struct Entry {
    std::string_view name;
    LogLevel level;
  };
  static constexpr Entry kEntries[] = {
      {"trace", LogLevel::kTrace},     {"debug", LogLevel::kDebug}, {"info", LogLevel::kInfo},
      {"warning", LogLevel::kWarning}, {"warn", LogLevel::kWarning}, {"error", LogLevel::kError},
      {"off", LogLevel::kOff},
  };
  for (const Entry& entry : kEntries) {
    if (entry.name == text) {
      *level = entry.level;
      return true;
    }
  }
  return false;
}

namespace internal {

LogMessage::LogMessage(LogLevel level, const char* file, int line, bool fatal)
    : level_(level), file_(file), line_(line), fatal_(fatal) {}

LogMessage::~LogMessage() {
  const auto now = std::chrono::system_clock::now();
  const std::time_t seconds = std::chrono::system_clock::to_time_t(now);
  const int millis = static_cast<int>(
      std::chrono::duration_cast<std::chrono::milliseconds>(now.time_since_epoch()).count() %
      1000);
  std::tm utc{};
  gmtime_r(&seconds, &utc);
  char stamp[32];
  std::strftime(stamp, sizeof(stamp), "%Y-%m-%dT%H:%M:%S", &utc);
  {
    std::lock_guard<std::mutex> lock(g_mutex);
    std::fprintf(stderr, "%s.%03dZ %c %s:%d] %s\n", stamp, millis, LevelLetter(level_),
                 Basename(file_), line_, stream_.str().c_str());
    std::fflush(stderr);
  }
  if (fatal_) std::abort();
}

}  // namespace internal
}  // namespace ttv
