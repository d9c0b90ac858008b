#include "core/status.h"

#include "core/enum_names.h"

namespace ttv {

std::string_view StatusCodeName(StatusCode code) {
  static constexpr auto kCodes = MakeEnumNames<StatusCode>(
      {{StatusCode::kOk, "ok"}, {StatusCode::kInvalidArgument, "invalid_argument"}, {StatusCode::kNotFound, "not_found"},
       {StatusCode::kFailedPrecondition, "failed_precondition"}, {StatusCode::kUnavailable, "unavailable"},
       {StatusCode::kInternal, "internal"}});
  return kCodes.Name(code);
}

std::string Status::ToString() const {
  if (ok()) return "ok";
  return field_.empty() ? message_ : field_ + ": " + message_;
}

Status Status::WithPrefix(std::string_view prefix) const {
  if (ok()) return *this;
  return Status(code_, StrCat(prefix, ": ", ToString()));
}

}  // namespace ttv
