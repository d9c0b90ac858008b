#include "msg/json.h"

#include <google/protobuf/util/json_util.h>

#include "ttvision/v1/envelope.pb.h"

namespace ttv {

std::string EnvelopeToJson(const ttvision::v1::Envelope& envelope) {
  google::protobuf::util::JsonPrintOptions options;
  options.add_whitespace = false;
  options.always_print_primitive_fields = true;
  options.always_print_enums_as_ints = false;
  options.preserve_proto_field_names = false;
  std::string json;
  const auto status = google::protobuf::util::MessageToJsonString(envelope, &json, options);
  TTV_CHECK(status.ok()) << "Envelope to JSON: " << status.ToString();
  return json;
}

Status EnvelopeFromJson(std::string_view json, ttvision::v1::Envelope* envelope) {
  google::protobuf::util::JsonParseOptions options;
  options.ignore_unknown_fields = false;
  const auto status = google::protobuf::util::JsonStringToMessage(
      google::protobuf::StringPiece(json.data(), json.size()), envelope, options);
  if (!status.ok()) {
    return Status::Invalid(StrCat("not a ttvision.v1.Envelope: ", status.message()));
  }
  return Status::Ok();
}

std::string TopicOf(const ttvision::v1::Envelope& envelope) {
  using ttvision::v1::Envelope;
  switch (envelope.payload_case()) {
    case Envelope::kServerInfo: return "/server_info";
    case Envelope::kBall: return "/ball";
    case Envelope::kPrediction: return "/prediction";
    case Envelope::kRacket: return "/racket";
    case Envelope::kStroke: return "/stroke";
    case Envelope::kStatus: return "/status";
    case Envelope::kObservations: return "/" + envelope.observations().camera() + "/observations";
    case Envelope::kImage: return "/" + envelope.image().camera() + "/image";
    case Envelope::kCalibration: return "/calibration";
    case Envelope::kRecording: return "/recording";
    case Envelope::kBounce: return "/bounce";
    case Envelope::PAYLOAD_NOT_SET: break;
  }
  return {};
}

const google::protobuf::Message* PayloadOf(const ttvision::v1::Envelope& envelope, uint64_t* timestamp_ns) {
  namespace pb = google::protobuf;
  *timestamp_ns = 0;
  const pb::Reflection* reflection = envelope.GetReflection();
  const pb::FieldDescriptor* field = reflection->GetOneofFieldDescriptor(
      envelope, ttvision::v1::Envelope::descriptor()->FindOneofByName("payload"));
  if (field == nullptr) return nullptr;
  const pb::Message& payload = reflection->GetMessage(envelope, field);
  if (const pb::FieldDescriptor* stamp = payload.GetDescriptor()->FindFieldByName("timestamp_ns");
      stamp != nullptr && stamp->cpp_type() == pb::FieldDescriptor::CPPTYPE_UINT64 && !stamp->is_repeated()) {
    *timestamp_ns = payload.GetReflection()->GetUInt64(payload, stamp);
  }
  return &payload;
}

}  // namespace ttv
