// Maps YAML config files onto Options structs. Every error is one line naming the file, the
// line, the key and the reason: "config/ttvision.yaml:7: server.port: must be <= 65535, got 70000".
//
//   Result<ConfigReader> reader = ConfigReader::FromFile(path);
//   ConfigSection server = reader->Root().Section("server");
//   server.Get("port", &options.port);
//   server.Check(options.Check());   // Options::Check() errors get this section's path
//   Status status = reader->Finish(); // first error, or the first unknown key
//
// Keys that are absent keep the Options' defaults. yaml-cpp stays out of this header.
#pragma once

#include <memory>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "core/enum_names.h"
#include "core/status.h"

namespace ttv {

namespace internal {
struct ConfigState;
struct ConfigNode;
}  // namespace internal

class ConfigSection {
 public:
  bool Has(std::string_view key) const;

  void Get(std::string_view key, bool* value);
  void Get(std::string_view key, int* value);
  void Get(std::string_view key, int64_t* value);
  void Get(std::string_view key, double* value);
  void Get(std::string_view key, std::string* value);
  void Get(std::string_view key, std::vector<double>* value);
  void Get(std::string_view key, std::vector<std::string>* value);

  // Reads a string that must be one of `names`; stores the matching value.
  template <typename Enum, size_t N>
  void GetEnum(std::string_view key, const EnumNames<Enum, N>& names, Enum* value) {
    std::string text;
    if (!GetEnumText(key, &text)) return;
    if (!names.Parse(text, value)) Fail(key, StrCat("unknown value \"", text, "\" (", names.List(), ")"));
  }
  template <typename Enum>
  void GetEnum(std::string_view key,
               std::initializer_list<std::pair<std::string_view, Enum>> names,
               Enum* value) {
    std::string text;
    if (!GetEnumText(key, &text)) return;
    std::string choices;
    for (const auto& [name, option] : names) {
      if (name == text) {
        *value = option;
        return;
      }
      choices += choices.empty() ? std::string(name) : " | " + std::string(name);
    }
    Fail(key, StrCat("unknown value \"", text, "\" (", choices, ")"));
  }

  // A nested map; an absent key gives an empty section (all defaults).
  ConfigSection Section(std::string_view key);
  // A list of maps; absent gives an empty list.
  std::vector<ConfigSection> List(std::string_view key);

  // Records a failed Options::Check(): the error's field is resolved against this section.
  void Check(const Status& status);
  // Records an error about `key` of this section.
  void Fail(std::string_view key, std::string_view reason);

  // "server" or "cameras[1]" (empty for the root).
  const std::string& path() const { return path_; }

 private:
  friend class ConfigReader;
  ConfigSection(std::shared_ptr<internal::ConfigState> state,
                std::shared_ptr<internal::ConfigNode> node,
                std::string path);
  bool GetEnumText(std::string_view key, std::string* text);
  std::string KeyPath(std::string_view key) const;

  std::shared_ptr<internal::ConfigState> state_;
  std::shared_ptr<internal::ConfigNode> node_;
  std::string path_;
};

class ConfigReader {
 public:
  static Result<ConfigReader> FromFile(const std::string& path);
  // `name` stands for the file in messages.
  static Result<ConfigReader> FromString(const std::string& text, const std::string& name);

  ConfigSection Root();
  // The first error recorded, else the first key that nothing read, else OK.
  Status Finish() const;
  const std::string& file() const;

 private:
  explicit ConfigReader(std::shared_ptr<internal::ConfigState> state) : state_(std::move(state)) {}
  std::shared_ptr<internal::ConfigState> state_;
};

}  // namespace ttv
