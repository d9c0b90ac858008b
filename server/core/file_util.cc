#include "core/file_util.h"

#include <fcntl.h>
#include <unistd.h>

#include <cctype>
#include <cmath>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace ttv {

Result<std::string> ReadFileToString(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return Status::NotFound(StrCat(path, ": cannot open: ", std::strerror(errno)));
  std::ostringstream contents;
  contents << in.rdbuf();
  if (in.bad()) return Status::Internal(StrCat(path, ": read failed"));
  return contents.str();
}

Status WriteFileAtomically(const std::string& path, const std::string& contents) {
  const std::string temporary = StrCat(path, ".tmp.", ::getpid());
  const int fd = ::open(temporary.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) {
    return Status::Internal(StrCat(path, ": cannot create: ", std::strerror(errno)));
  }
  size_t written = 0;
  while (written < contents.size()) {
    const ssize_t n = ::write(fd, contents.data() + written, contents.size() - written);
    if (n < 0) {
      if (errno == EINTR) continue;
      const int error = errno;
      ::close(fd);
      ::unlink(temporary.c_str());
      return Status::Internal(StrCat(path, ": write failed: ", std::strerror(error)));
    }
    written += static_cast<size_t>(n);
  }
  const bool synced = ::fsync(fd) == 0;
  const int sync_error = errno;
  if (::close(fd) != 0 || !synced) {
    const int error = synced ? errno : sync_error;
    ::unlink(temporary.c_str());
    return Status::Internal(StrCat(path, ": flush failed: ", std::strerror(error)));
  }
  if (std::rename(temporary.c_str(), path.c_str()) != 0) {
    const int error = errno;
    ::unlink(temporary.c_str());
    return Status::Internal(StrCat(path, ": rename failed: ", std::strerror(error)));
  }
  return Status::Ok();
}

Status ForEachLine(std::string_view text,
                   const std::function<Status(int line_number, std::string_view line)>& visit) {
  int line_number = 0;
  size_t start = 0;
  while (start < text.size()) {
    size_t end = text.find('\n', start);
    if (end == std::string_view::npos) end = text.size();
    const std::string_view line = text.substr(start, end - start);
    start = end + 1;
    ++line_number;
    if (line.find_first_not_of(" \t\r") == std::string_view::npos) continue;
    TTV_RETURN_IF_ERROR(visit(line_number, line));
  }
  return Status::Ok();
}

bool IsPlainName(std::string_view name, size_t max_size) {
  if (name.empty() || name.size() > max_size) return false;
  for (const char c : name) {
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '-' && c != '_') return false;
  }
  return true;
}

std::string_view TrimSpace(std::string_view text) {
  while (!text.empty() && std::isspace(static_cast<unsigned char>(text.front()))) text.remove_prefix(1);
  while (!text.empty() && std::isspace(static_cast<unsigned char>(text.back()))) text.remove_suffix(1);
  return text;
}

bool ParseDouble(const std::string& text, double* value) {
  char* end = nullptr;
  *value = std::strtod(text.c_str(), &end);
  return !text.empty() && end != text.c_str() && *end == '\0' && std::isfinite(*value);
}

std::vector<std::string> SplitCsvLine(std::string_view line) {
  std::vector<std::string> cells;
  size_t start = 0;
  while (true) {
    const size_t comma = line.find(',', start);
    cells.emplace_back(TrimSpace(line.substr(start, comma == std::string_view::npos ? std::string_view::npos : comma - start)));
    if (comma == std::string_view::npos) return cells;
    start = comma + 1;
  }
}

std::string PathRelativeTo(const std::string& base_dir, const std::string& path) {
  const std::filesystem::path p(path);
  if (p.is_absolute() || base_dir.empty()) return path;
  return (std::filesystem::path(base_dir) / p).string();
}

std::string ResolveConfigPath(const std::string& path) {
  std::error_code error;
  if (path.rfind("config/", 0) != 0 || std::filesystem::exists(path, error)) return path;
  // An installed copy (the Docker image: TTVISION_CONFIG_DIR=/etc/ttvision), then the source tree.
  if (const char* installed = std::getenv("TTVISION_CONFIG_DIR"); installed && *installed) {
    const std::string candidate = std::string(installed) + path.substr(6);
    if (std::filesystem::exists(candidate, error)) return candidate;
  }
#ifdef TTV_CONFIG_DIR
  const std::string built = std::string(TTV_CONFIG_DIR) + path.substr(6);
  if (std::filesystem::exists(built, error)) return built;
#endif
  return path;
}

}  // namespace ttv
