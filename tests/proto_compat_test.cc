// Enforces the schema rule written in proto/ttvision/v1/geometry.proto: fields and enum values
// are only ever added, never renumbered, renamed, retyped or removed. Every line of
// tests/fixtures/proto_fields.txt must still describe the schema; new lines are listed so that
// they can be added. Regenerate with TTV_UPDATE_PROTO_FIELDS=1 after adding fields.
#include <google/protobuf/descriptor.h>
#include <gtest/gtest.h>

#include <fstream>
#include <set>

#include "ttvision/v1/envelope.pb.h"
#include "ttvision/v1/rest.pb.h"

namespace {

using google::protobuf::FileDescriptor;

void Collect(const google::protobuf::Descriptor* message, std::set<std::string>* lines) {
  for (int i = 0; i < message->field_count(); ++i) {
    const auto* field = message->field(i);
    std::string type = field->type_name();
    if (field->message_type() != nullptr) type = field->message_type()->full_name();
    if (field->enum_type() != nullptr) type = field->enum_type()->full_name();
    const std::string label = field->is_repeated() ? "repeated " : "";
    const std::string oneof =
        field->containing_oneof() != nullptr ? " oneof " + field->containing_oneof()->name() : "";
    lines->insert("field " + message->full_name() + " " + std::to_string(field->number()) + " " +
                  field->name() + " " + label + type + oneof);
  }
  for (int i = 0; i < message->nested_type_count(); ++i) Collect(message->nested_type(i), lines);
}

void CollectFile(const FileDescriptor* file, std::set<std::string>* lines,
                 std::set<std::string>* seen) {
  if (file->package() != "ttvision.v1" || !seen->insert(file->name()).second) return;
  for (int i = 0; i < file->dependency_count(); ++i) CollectFile(file->dependency(i), lines, seen);
  for (int i = 0; i < file->message_type_count(); ++i) Collect(file->message_type(i), lines);
  for (int i = 0; i < file->enum_type_count(); ++i) {
    const auto* e = file->enum_type(i);
    for (int v = 0; v < e->value_count(); ++v) {
      lines->insert("enum " + e->full_name() + " " + std::to_string(e->value(v)->number()) + " " +
                    e->value(v)->name());
    }
  }
}

TEST(ProtoCompat, FieldsAreOnlyEverAdded) {
  std::set<std::string> current, seen;
  CollectFile(ttvision::v1::Envelope::descriptor()->file(), &current, &seen);
  CollectFile(ttvision::v1::RecordingStartRequest::descriptor()->file(), &current, &seen);  // REST bodies
  ASSERT_GT(current.size(), 50u);
  const std::string path = "tests/fixtures/proto_fields.txt";
  if (std::getenv("TTV_UPDATE_PROTO_FIELDS") != nullptr) {
    std::ofstream out(path);
    for (const std::string& line : current) out << line << "\n";
    GTEST_SKIP() << "rewrote " << path;
  }
  std::ifstream in(path);
  ASSERT_TRUE(in) << path;
  std::set<std::string> committed;
  for (std::string line; std::getline(in, line);) {
    if (!line.empty()) committed.insert(line);
  }
  for (const std::string& line : committed) {
    EXPECT_TRUE(current.count(line) != 0)
        << "a published field or enum value changed or disappeared: " << line;
  }
  for (const std::string& line : current) {
    if (committed.count(line) == 0) {
      ADD_FAILURE() << "new field not yet in " << path
                    << " (run with TTV_UPDATE_PROTO_FIELDS=1): " << line;
    }
  }
}

TEST(ProtoCompat, StrokeProbabilitiesFollowTheEnumOrder) {
  // probabilities[i] belongs to StrokeType value i + 1 (CONTRACTS.md).
  const auto* e = ttvision::v1::StrokeType_descriptor();
  ASSERT_EQ(e->value_count(), 6);
  EXPECT_EQ(e->FindValueByNumber(1)->name(), "STROKE_TYPE_COUNTER_HIT");
  EXPECT_EQ(e->FindValueByNumber(5)->name(), "STROKE_TYPE_BACK_SPIN");
}

}  // namespace
