// A Status as the REST error body (CONTRACTS.md): invalid argument 400, not found 404,
// failed precondition 409, unavailable 503, anything else 500.
#pragma once

#include "core/status.h"
#include "net/router.h"

namespace ttv {

inline net::HttpResponse ErrorFrom(const Status& status) {
  int code = 500;
  switch (status.code()) {
    case StatusCode::kInvalidArgument: code = 400; break;
    case StatusCode::kNotFound: code = 404; break;
    case StatusCode::kFailedPrecondition: code = 409; break;
    case StatusCode::kUnavailable: code = 503; break;
    default: code = 500;
  }
  return net::HttpResponse::Error(code, StatusCodeName(status.code()), status.ToString());
}

}  // namespace ttv
