// Levelled logging to stderr and CHECK-style aborts for broken invariants.
//   TTV_LOG(INFO) << "opened " << name;
//   TTV_CHECK(rotation.allFinite()) << "camera " << name;
#pragma once

#include <sstream>
#include <string_view>

namespace ttv {

enum class LogLevel { kTrace = 0, kDebug, kInfo, kWarning, kError, kOff };

// Messages below the level are dropped. Thread-safe. Default: kInfo.
void SetLogLevel(LogLevel level);
LogLevel GetLogLevel();
// Parses "trace", "debug", "info", "warning"/"warn", "error", "off". False if unknown.
bool ParseLogLevel(std::string_view text, LogLevel* level);

namespace internal {

class LogMessage {
 public:
  LogMessage(LogLevel level, const char* file, int line, bool fatal = false);
  ~LogMessage();
  LogMessage(const LogMessage&) = delete;
  LogMessage& operator=(const LogMessage&) = delete;
  std::ostream& stream() { return stream_; }

 private:
  LogLevel level_;
  const char* file_;
  int line_;
  bool fatal_;
  std::ostringstream stream_;
};

// Swallows the stream of a disabled log statement.
struct LogVoidify {
  void operator&(std::ostream&) {}
};

}  // namespace internal
}  // namespace ttv

#define TTV_LOG_LEVEL_TRACE ::ttv::LogLevel::kTrace
#define TTV_LOG_LEVEL_DEBUG ::ttv::LogLevel::kDebug
#define TTV_LOG_LEVEL_INFO ::ttv::LogLevel::kInfo
#define TTV_LOG_LEVEL_WARNING ::ttv::LogLevel::kWarning
#define TTV_LOG_LEVEL_ERROR ::ttv::LogLevel::kError

#define TTV_LOG(severity)                                                    \
  (TTV_LOG_LEVEL_##severity < ::ttv::GetLogLevel())                          \
      ? (void)0                                                              \
      : ::ttv::internal::LogVoidify() &                                      \
            ::ttv::internal::LogMessage(TTV_LOG_LEVEL_##severity, __FILE__, __LINE__).stream()

#define TTV_CHECK(condition)                                                               \
  (condition) ? (void)0                                                                    \
              : ::ttv::internal::LogVoidify() &                                            \
                    ::ttv::internal::LogMessage(::ttv::LogLevel::kError, __FILE__, __LINE__, \
                                                true)                                      \
                            .stream()                                                      \
                        << "Check failed: " #condition " "
