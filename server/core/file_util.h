// Small file helpers shared by the writers.
#pragma once

#include <functional>
#include <string>
#include <string_view>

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

}  // namespace ttv
