// Small file helpers shared by the writers.
#pragma once

#include <string>

#include "core/status.h"

namespace ttv {

// Reads a whole file.
Result<std::string> ReadFileToString(const std::string& path);
// Writes `contents` to a temporary file beside `path`, flushes it and renames it over `path`,
// so that readers never see a half-written file.
Status WriteFileAtomically(const std::string& path, const std::string& contents);

}  // namespace ttv
