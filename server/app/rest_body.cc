#include "app/rest_body.h"

#include <cmath>

#include <google/protobuf/descriptor.h>
#include <google/protobuf/message.h>
#include <google/protobuf/util/json_util.h>
#include <nlohmann/json.hpp>

namespace ttv {
namespace {

using json = nlohmann::json;

// Non-finite or out-of-range numbers (1e400 parses as infinity), named by their path.
Status CheckNumbers(const json& value, const std::string& path) {
  if (value.is_number_float() && !std::isfinite(value.get<double>())) {
    return Status::BadField(path, "must be a finite number");
  }
  if (value.is_null()) return Status::BadField(path.empty() ? "the body" : path, "must be a value, not null");
  if (value.is_object()) {
    for (auto it = value.begin(); it != value.end(); ++it) {
      TTV_RETURN_IF_ERROR(CheckNumbers(it.value(), path.empty() ? it.key() : path + "." + it.key()));
    }
  } else if (value.is_array()) {
    for (size_t i = 0; i < value.size(); ++i) TTV_RETURN_IF_ERROR(CheckNumbers(value[i], StrCat(path, "[", i, "]")));
  }
  return Status::Ok();
}

// protobuf 3.21's JSON parser is lenient (a string for a list, "yes" for a bool): each value is
// checked against the message's fields first.
Status CheckTypes(const json& object, const google::protobuf::Descriptor* d, const std::string& prefix) {
  using FD = google::protobuf::FieldDescriptor;
  for (auto it = object.begin(); it != object.end(); ++it) {
    const std::string path = prefix.empty() ? it.key() : prefix + "." + it.key();
    const FD* f = d->FindFieldByName(it.key());
    for (int i = 0; f == nullptr && i < d->field_count(); ++i) {
      if (d->field(i)->json_name() == it.key()) f = d->field(i);
    }
    if (f == nullptr) {
      std::string known;
      for (int i = 0; i < d->field_count(); ++i) known += (i ? ", " : "") + d->field(i)->name();
      return Status::BadField(path, StrCat("unknown field (", known, ")"));
    }
    const auto check_one = [&](const json& v, const std::string& where) -> Status {
      switch (f->cpp_type()) {
        case FD::CPPTYPE_STRING:
          if (!v.is_string()) return Status::BadField(where, "must be a string");
          break;
        case FD::CPPTYPE_BOOL:
          if (!v.is_boolean()) return Status::BadField(where, "must be true or false");
          break;
        case FD::CPPTYPE_INT32: case FD::CPPTYPE_INT64: case FD::CPPTYPE_UINT32: case FD::CPPTYPE_UINT64:
          if (!v.is_number_integer()) return Status::BadField(where, "must be an integer");
          if (f->cpp_type() == FD::CPPTYPE_INT32 &&
              (v.is_number_unsigned() ? v.get<uint64_t>() > 2147483647ull
                                      : v.get<int64_t>() < -2147483648ll || v.get<int64_t>() > 2147483647ll)) {
            return Status::BadField(where, "out of range");
          }
          break;
        case FD::CPPTYPE_DOUBLE: case FD::CPPTYPE_FLOAT:
          if (!v.is_number()) return Status::BadField(where, "must be a number");
          break;
        case FD::CPPTYPE_MESSAGE:
          if (!v.is_object()) return Status::BadField(where, "must be an object");
          return CheckTypes(v, f->message_type(), where);
        default:
          break;
      }
      return Status::Ok();
    };
    if (f->is_repeated()) {
      if (!it.value().is_array()) return Status::BadField(path, "must be a list");
      for (size_t i = 0; i < it.value().size(); ++i) TTV_RETURN_IF_ERROR(check_one(it.value()[i], StrCat(path, "[", i, "]")));
    } else {
      TTV_RETURN_IF_ERROR(check_one(it.value(), path));
    }
  }
  return Status::Ok();
}

// Protobuf's message without its code prefix ("INVALID_ARGUMENT:").
std::string Clean(std::string message) {
  const size_t colon = message.find(':');
  if (colon != std::string::npos && message.substr(0, colon) == "INVALID_ARGUMENT") message = message.substr(colon + 1);
  while (!message.empty() && message.front() == ' ') message.erase(0, 1);
  return message;
}

}  // namespace

Status ParseJsonObject(const std::string& text, json* out) {
  *out = json::object();
  if (text.find_first_not_of(" \t\r\n") == std::string::npos) return Status::Ok();
  json parsed;
  try {
    parsed = json::parse(text);
  } catch (const json::out_of_range& e) {
    // "number overflow parsing '1e400'": named by the key just before that number.
    const std::string what = e.what();
    const size_t q = what.find('\'');
    const std::string number = q == std::string::npos ? "" : what.substr(q + 1, what.rfind('\'') - q - 1);
    std::string field = "a number";
    const size_t at = number.empty() ? std::string::npos : text.find(number);
    if (at != std::string::npos) {
      const size_t close = text.rfind('"', at);
      const size_t open = close == std::string::npos || close == 0 ? std::string::npos : text.rfind('"', close - 1);
      if (open != std::string::npos) field = text.substr(open + 1, close - open - 1);
    }
    return Status::BadField(field, StrCat("out of range (", number, ")"));
  } catch (const json::parse_error& e) {
    // nlohmann's text: "[json.exception.parse_error.101] parse error at line 1, column 5: ...".
    std::string what = e.what();
    const size_t at = what.find("] ");
    if (at != std::string::npos) what = what.substr(at + 2);
    return Status::Invalid(StrCat("the body is not valid JSON (", what, ")"));
  } catch (const json::exception& e) {
    return Status::Invalid(StrCat("the body cannot be read: ", e.what()));
  }
  if (!parsed.is_object()) return Status::Invalid("the body must be a JSON object");
  TTV_RETURN_IF_ERROR(CheckNumbers(parsed, ""));
  *out = std::move(parsed);
  return Status::Ok();
}

Status JsonToMessage(const json& object, google::protobuf::Message* message) {
  message->Clear();
  TTV_RETURN_IF_ERROR(CheckTypes(object, message->GetDescriptor(), ""));
  google::protobuf::util::JsonParseOptions options;
  options.ignore_unknown_fields = false;
  const auto status = google::protobuf::util::JsonStringToMessage(object.dump(), message, options);
  if (!status.ok()) return Status::Invalid(StrCat("the body: ", Clean(std::string(status.message()))));
  return Status::Ok();
}

Status ParseRequestBody(const net::HttpRequest& request, google::protobuf::Message* message) {
  json object;
  TTV_RETURN_IF_ERROR(ParseJsonObject(request.body, &object));
  return JsonToMessage(object, message);
}


net::HttpResponse BodyError(const Status& status) {
  const std::string& m = status.message();
  const bool shape = m.starts_with("the body is not valid JSON") || m.starts_with("the body must be a JSON object") ||
                     m.starts_with("the body cannot be read");
  return net::HttpResponse::Error(400, shape ? "bad_json" : "invalid_argument", status.ToString());
}

std::string ProtoJson(const google::protobuf::Message& message) {
  std::string out;
  google::protobuf::util::JsonPrintOptions options;
  options.always_print_primitive_fields = true;
  options.always_print_enums_as_ints = false;
  (void)google::protobuf::util::MessageToJsonString(message, &out, options);
  return out;
}

}  // namespace ttv
