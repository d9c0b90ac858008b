// Envelope <-> JSON the CONTRACTS way: protobuf's canonical JSON mapping with default values
// printed (lowerCamelCase names, 64-bit integers as strings, enums by name, `measured: false`
// kept), one line per message. Protobuf headers stay out of this header.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

#include "core/status.h"

namespace google::protobuf {
class Message;
}  // namespace google::protobuf

namespace ttvision::v1 {
class Envelope;
}  // namespace ttvision::v1

namespace ttv {

// One line, no trailing newline.
std::string EnvelopeToJson(const ttvision::v1::Envelope& envelope);
// Parses one JSON object; unknown fields are an error that names them.
Status EnvelopeFromJson(std::string_view json, ttvision::v1::Envelope* envelope);

// The stream topic of an envelope's payload: "/ball", "/prediction", "/racket", "/stroke",
// "/status", "/calibration", "/recording", "/server_info", "/<camera>/observations",
// "/<camera>/image"; empty when no payload is set.
std::string TopicOf(const ttvision::v1::Envelope& envelope);

// The envelope's payload message (null when none is set) and, in *timestamp_ns, the payload's own
// timestamp_ns field (0 when it has none): what a recording or a Foxglove channel carries.
const google::protobuf::Message* PayloadOf(const ttvision::v1::Envelope& envelope, uint64_t* timestamp_ns);

}  // namespace ttv
