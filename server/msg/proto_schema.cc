#include "msg/proto_schema.h"

#include <google/protobuf/descriptor.h>
#include <google/protobuf/descriptor.pb.h>

#include <set>

namespace ttv {
namespace {

using google::protobuf::FileDescriptor;

// The schema data Foxglove's protobuf convention asks for: a FileDescriptorSet with the message's
// file and all it imports, dependencies first.
void AddFileWithDependencies(const FileDescriptor* file,
                             std::set<std::string>* seen,
                             google::protobuf::FileDescriptorSet* set) {
  if (!seen->insert(std::string(file->name())).second) return;
  for (int i = 0; i < file->dependency_count(); ++i) {
    AddFileWithDependencies(file->dependency(i), seen, set);
  }
  google::protobuf::FileDescriptorProto* proto = set->add_file();
  file->CopyTo(proto);
  file->CopyJsonNameTo(proto);  // as protoc hands descriptors to plugins; JSON decoders want it
}

}  // namespace

std::string ProtobufSchemaData(const google::protobuf::Descriptor* descriptor) {
  google::protobuf::FileDescriptorSet set;
  std::set<std::string> seen;
  AddFileWithDependencies(descriptor->file(), &seen, &set);
  return set.SerializeAsString();
}

}  // namespace ttv
