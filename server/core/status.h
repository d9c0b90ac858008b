// Status and Result<T>: errors as values for bad input (config, files, client requests).
// Broken invariants use TTV_CHECK (core/logging.h) instead.
#pragma once

#include <optional>
#include <sstream>
#include <string>
#include <string_view>
#include <utility>
#include <variant>

#include "core/logging.h"

namespace ttv {

// Concatenates anything that has an operator<< into one string.
template <typename... Args>
std::string StrCat(const Args&... args) {
  std::ostringstream out;
  out.precision(17);
  (out << ... << args);
  return out.str();
}

enum class StatusCode {
  kOk = 0,
  kInvalidArgument,  // bad input: config, file contents, request body
  kNotFound,
  kFailedPrecondition,
  kUnavailable,
  kInternal,
};

// The snake_case name of a code, as used in REST error bodies.
std::string_view StatusCodeName(StatusCode code);

class [[nodiscard]] Status {
 public:
  Status() = default;
  Status(StatusCode code, std::string message, std::string field = {})
      : code_(code), message_(std::move(message)), field_(std::move(field)) {}

  static Status Ok() { return {}; }
  static Status Invalid(std::string message) {
    return {StatusCode::kInvalidArgument, std::move(message)};
  }
  // An Options field that Check() rejects; `field` is the key as written in config files.
  static Status BadField(std::string field, std::string message) {
    return {StatusCode::kInvalidArgument, std::move(message), std::move(field)};
  }
  static Status NotFound(std::string message) { return {StatusCode::kNotFound, std::move(message)}; }
  static Status Internal(std::string message) { return {StatusCode::kInternal, std::move(message)}; }

  bool ok() const { return code_ == StatusCode::kOk; }
  StatusCode code() const { return code_; }
  const std::string& message() const { return message_; }
  // The option or key the error is about (may be empty).
  const std::string& field() const { return field_; }
  // "field: message", or just the message when there is no field.
  std::string ToString() const;

  // Returns this status with "prefix: " in front of the message.
  Status WithPrefix(std::string_view prefix) const;

 private:
  StatusCode code_ = StatusCode::kOk;
  std::string message_;
  std::string field_;
};

// A value or the Status that explains why there is none.
template <typename T>
class [[nodiscard]] Result {
 public:
  Result(T value) : data_(std::move(value)) {}  // NOLINT: implicit on purpose
  Result(Status status) : data_(std::move(status)) {  // NOLINT
    TTV_CHECK(!std::get<Status>(data_).ok()) << "Result constructed from an OK status";
  }

  bool ok() const { return std::holds_alternative<T>(data_); }
  const Status& status() const {
    static const Status kOk;
    return ok() ? kOk : std::get<Status>(data_);
  }
  const T& value() const& {
    TTV_CHECK(ok()) << "Result::value() on error: " << status().ToString();
    return std::get<T>(data_);
  }
  T& value() & {
    TTV_CHECK(ok()) << "Result::value() on error: " << status().ToString();
    return std::get<T>(data_);
  }
  T&& value() && {
    TTV_CHECK(ok()) << "Result::value() on error: " << status().ToString();
    return std::get<T>(std::move(data_));
  }
  const T* operator->() const { return &value(); }
  T* operator->() { return &value(); }
  const T& operator*() const& { return value(); }
  T& operator*() & { return value(); }

 private:
  std::variant<T, Status> data_;
};

}  // namespace ttv

// Returns from the enclosing function when `expr` (a Status) is not OK.
#define TTV_RETURN_IF_ERROR(expr)              \
  do {                                         \
    ::ttv::Status ttv_status_ = (expr);        \
    if (!ttv_status_.ok()) return ttv_status_; \
  } while (0)

// Options::Check() helpers in the style of Ceres' OPTION_GE: the field name is the config key.
#define TTV_OPTION_GT(field, bound)                                                      \
  do {                                                                                   \
    if (!((field) > (bound)))                                                            \
      return ::ttv::Status::BadField(#field, ::ttv::StrCat("must be > ", (bound), ", got ", \
                                                           (field)));                    \
  } while (0)
#define TTV_OPTION_GE(field, bound)                                                       \
  do {                                                                                    \
    if (!((field) >= (bound)))                                                            \
      return ::ttv::Status::BadField(#field, ::ttv::StrCat("must be >= ", (bound), ", got ", \
                                                           (field)));                     \
  } while (0)
#define TTV_OPTION_LE(field, bound)                                                       \
  do {                                                                                    \
    if (!((field) <= (bound)))                                                            \
      return ::ttv::Status::BadField(#field, ::ttv::StrCat("must be <= ", (bound), ", got ", \
                                                           (field)));                     \
  } while (0)
#define TTV_OPTION_LT(field, bound)                                                      \
  do {                                                                                   \
    if (!((field) < (bound)))                                                            \
      return ::ttv::Status::BadField(#field, ::ttv::StrCat("must be < ", (bound), ", got ", \
                                                           (field)));                    \
  } while (0)
