// Small file helpers shared by the writers.
#pragma once

#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include "core/status.h"

namespace ttv {

// Reads a whole file.
Result<std::string> ReadFileToString(const std::string& path);
// Writes `contents` to a temporary file beside `path`, flushes it and renames it over `path`,
// so that readers never see a half-written file.
Status WriteFileAtomically(const std::string& path, const std::string& contents);

// Calls `visit(line_number, line)` for every line of `text` that is not blank (numbers from 1),
// for JSONL and CSV readers; stops at and returns the first error.
Status ForEachLine(std::string_view text,
                   const std::function<Status(int line_number, std::string_view line)>& visit);

// `text` without leading and trailing whitespace (spaces, tabs, \r, \n).
std::string_view TrimSpace(std::string_view text);
// The comma-separated cells of one CSV line, each trimmed (no quoting); "" gives one empty cell.
std::vector<std::string> SplitCsvLine(std::string_view line);
// A whole cell or argument as a finite number ("1.5", "-2e-3"); false for "", "1.5x", "inf".
bool ParseDouble(const std::string& text, double* value);

// A name that is safe as a file or folder name and in a URL path: 1 to `max_size` ASCII letters,
// digits, '-' or '_' (recording ids, calibration slots, scenario names).
bool IsPlainName(std::string_view name, size_t max_size = 64);

// `path` when it is absolute or `base_dir` is empty; else `base_dir`/`path`.
// (Files a config file names are relative to that file's folder.)
std::string PathRelativeTo(const std::string& base_dir, const std::string& path);
// `path`, or, when it does not exist as given and starts with "config/", the same file in the
// folder TTVISION_CONFIG_DIR names (an installed copy, e.g. /etc/ttvision in the Docker image),
// else in the source tree's config folder the build came from (for runs outside the tree).
std::string ResolveConfigPath(const std::string& path);

}  // namespace ttv
