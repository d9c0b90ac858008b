// REST request bodies as proto messages (proto/ttvision/v1/rest.proto), parsed strictly: the body
// must be one JSON object; an unknown field or a value of the wrong type is an error that names
// it; numbers must be finite. Protobuf headers stay out: the message is forward-declared.
#pragma once

#include <string>

#include <nlohmann/json_fwd.hpp>

#include "core/status.h"
#include "net/router.h"

namespace google::protobuf {
class Message;
}

namespace ttv {

// An empty body is {}. Errors are kInvalidArgument, their message naming the field.
Status ParseRequestBody(const net::HttpRequest& request, google::protobuf::Message* message);
// Only the shape: one JSON object (nothing: {}) with finite numbers and no nulls.
Status ParseJsonObject(const std::string& text, nlohmann::json* out);
// A parsed object into a message, strictly (ParseRequestBody's second half).
Status JsonToMessage(const nlohmann::json& object, google::protobuf::Message* message);
// A ParseRequestBody (or a later check's) error as the 400: code bad_json when the body is not
// one JSON object, else invalid_argument.
net::HttpResponse BodyError(const Status& status);
// protobuf's JSON mapping with default values printed.
std::string ProtoJson(const google::protobuf::Message& message);

}  // namespace ttv
