// The schema data of a protobuf message in MCAP as Foxglove's protobuf convention asks for it.
#pragma once

#include <string>

namespace google::protobuf {
class Descriptor;
}  // namespace google::protobuf

namespace ttv {

// A serialized google.protobuf.FileDescriptorSet with the message's file and every file it
// imports, dependencies first, JSON names filled in.
std::string ProtobufSchemaData(const google::protobuf::Descriptor* descriptor);

}  // namespace ttv
