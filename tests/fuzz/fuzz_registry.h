// fuzz_replay's table of harnesses by name (fuzz_support.cc).
#pragma once

#include <map>
#include <string>

#include "fuzz_target.h"

namespace ttv::fuzz {
std::map<std::string, TargetFn>& Registry();
}  // namespace ttv::fuzz
