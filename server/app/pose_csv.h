// Racket pose sequences as CSV (CONTRACTS.md, `ttvision classify`): header t,x,y,z,nx,ny,nz;
// t in seconds (since the Unix epoch or any origin), the red face's centre in metres and its
// unit normal, table frame; rows in strictly increasing time.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "core/status.h"
#include "stroke/window.h"

namespace ttv {

// Parses the text; `name` stands for the file in errors, which name the line and the column:
// "poses.csv:7: nx: not a number: \"abc\"". Normals are normalised; one shorter than 0.5 or
// longer than 1.5 is refused.
Result<std::vector<stroke::PoseSample>> ParsePoseCsv(std::string_view text, const std::string& name);
Result<std::vector<stroke::PoseSample>> ReadPoseCsv(const std::string& path);
// The text of a pose CSV (t printed to the nanosecond).
std::string FormatPoseCsv(const std::vector<stroke::PoseSample>& poses);

}  // namespace ttv
