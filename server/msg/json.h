// Envelope <-> JSON the CONTRACTS way: protobuf's canonical JSON mapping with default values
// printed (lowerCamelCase names, 64-bit integers as strings, enums by name, `measured: false`
// kept), one line per message. Protobuf headers stay out of this header.
#pragma once

#include <string>
#include <string_view>

#include "core/status.h"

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

}  // namespace ttv
