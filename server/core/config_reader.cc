#include "core/config_reader.h"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <set>

#include "core/file_util.h"

namespace ttv {
namespace internal {

struct ConfigNode {
  YAML::Node node;
  YAML::Node key;  // the key this map is the value of (for line numbers); undefined at the root
  std::string path;
  std::set<std::string, std::less<>> used;
};

struct ConfigState {
  std::string file;
  YAML::Node root;
  Status first_error;
  std::vector<std::shared_ptr<ConfigNode>> maps;  // every map handed out, for unknown keys

  void Record(const YAML::Node& near, std::string_view key_path, std::string_view reason) {
    if (!first_error.ok()) return;
    const YAML::Mark mark = near.IsDefined() ? near.Mark() : YAML::Mark::null_mark();
    const std::string where =
        mark.is_null() ? file : StrCat(file, ":", mark.line + 1);
    first_error = Status::Invalid(StrCat(where, ": ", key_path, ": ", reason));
  }
};

}  // namespace internal

namespace {

std::string Describe(const YAML::Node& node) {
  if (node.IsScalar()) return StrCat("\"", node.Scalar(), "\"");
  if (node.IsSequence()) return "a list";
  if (node.IsMap()) return "a map";
  return "null";
}

// The value node of `key`, or an undefined node; marks the key as used.
YAML::Node Lookup(internal::ConfigNode& node, std::string_view key) {
  if (!node.node.IsMap()) return YAML::Node(YAML::NodeType::Undefined);
  node.used.insert(std::string(key));
  for (auto it = node.node.begin(); it != node.node.end(); ++it) {
    if (it->first.IsScalar() && it->first.Scalar() == key) return it->second;
  }
  return YAML::Node(YAML::NodeType::Undefined);
}

// The node of `key` itself (for its line number), or undefined.
YAML::Node KeyNode(const internal::ConfigNode& node, std::string_view key) {
  if (!node.node.IsMap()) return YAML::Node(YAML::NodeType::Undefined);
  for (auto it = node.node.begin(); it != node.node.end(); ++it) {
    if (it->first.IsScalar() && it->first.Scalar() == key) return it->first;
  }
  return YAML::Node(YAML::NodeType::Undefined);
}

template <typename T>
bool Convert(const YAML::Node& value, T* out) {
  try {
    *out = value.as<T>();
    return true;
  } catch (const YAML::Exception&) {
    return false;
  }
}

}  // namespace

ConfigSection::ConfigSection(std::shared_ptr<internal::ConfigState> state,
                             std::shared_ptr<internal::ConfigNode> node,
                             std::string path)
    : state_(std::move(state)), node_(std::move(node)), path_(std::move(path)) {}

std::string ConfigSection::KeyPath(std::string_view key) const {
  return path_.empty() ? std::string(key) : StrCat(path_, ".", key);
}

bool ConfigSection::Has(std::string_view key) const {
  return KeyNode(*node_, key).IsDefined();
}

void ConfigSection::Fail(std::string_view key, std::string_view reason) {
  // Point at the key; an absent key at its section's own key line.
  const YAML::Node near = KeyNode(*node_, key);
  const YAML::Node& fallback = node_->key.IsDefined() ? node_->key : node_->node;
  state_->Record(near.IsDefined() ? near : fallback, KeyPath(key), reason);
}

void ConfigSection::Check(const Status& status) {
  if (status.ok()) return;
  if (status.field().empty()) {
    state_->Record(node_->node, path_.empty() ? "config" : path_, status.message());
  } else {
    Fail(status.field(), status.message());
  }
}

namespace {

// Shared body of the scalar getters.
template <typename T>
void GetScalar(internal::ConfigState& state, internal::ConfigNode& node, std::string_view key,
               const std::string& key_path, const char* expected, T* value) {
  const YAML::Node found = Lookup(node, key);
  if (!found.IsDefined() || found.IsNull()) return;
  T parsed{};
  if (!found.IsScalar() || !Convert(found, &parsed)) {
    state.Record(found, key_path, StrCat("expected ", expected, ", got ", Describe(found)));
    return;
  }
  if constexpr (std::is_floating_point_v<T>) {
    if (!std::isfinite(parsed)) {
      state.Record(found, key_path, "expected a finite number");
      return;
    }
  }
  *value = parsed;
}

template <typename T>
void GetList(internal::ConfigState& state, internal::ConfigNode& node, std::string_view key,
             const std::string& key_path, const char* expected, std::vector<T>* value) {
  const YAML::Node found = Lookup(node, key);
  if (!found.IsDefined() || found.IsNull()) return;
  if (!found.IsSequence()) {
    state.Record(found, key_path, StrCat("expected a list of ", expected, ", got ",
                                         Describe(found)));
    return;
  }
  std::vector<T> parsed;
  for (size_t i = 0; i < found.size(); ++i) {
    T item{};
    if (!found[i].IsScalar() || !Convert(found[i], &item)) {
      state.Record(found[i], StrCat(key_path, "[", i, "]"),
                   StrCat("expected ", expected, ", got ", Describe(found[i])));
      return;
    }
    parsed.push_back(std::move(item));
  }
  *value = std::move(parsed);
}

}  // namespace

void ConfigSection::Get(std::string_view key, bool* value) {
  GetScalar(*state_, *node_, key, KeyPath(key), "true or false", value);
}
void ConfigSection::Get(std::string_view key, int* value) {
  GetScalar(*state_, *node_, key, KeyPath(key), "an integer", value);
}
void ConfigSection::Get(std::string_view key, int64_t* value) {
  GetScalar(*state_, *node_, key, KeyPath(key), "an integer", value);
}
void ConfigSection::Get(std::string_view key, double* value) {
  GetScalar(*state_, *node_, key, KeyPath(key), "a number", value);
}
void ConfigSection::Get(std::string_view key, std::string* value) {
  GetScalar(*state_, *node_, key, KeyPath(key), "a string", value);
}
void ConfigSection::Get(std::string_view key, std::vector<double>* value) {
  GetList(*state_, *node_, key, KeyPath(key), "numbers", value);
}
void ConfigSection::Get(std::string_view key, std::vector<std::string>* value) {
  GetList(*state_, *node_, key, KeyPath(key), "strings", value);
}

bool ConfigSection::GetEnumText(std::string_view key, std::string* text) {
  const YAML::Node found = Lookup(*node_, key);
  if (!found.IsDefined() || found.IsNull()) return false;
  if (!found.IsScalar()) {
    state_->Record(found, KeyPath(key), StrCat("expected a name, got ", Describe(found)));
    return false;
  }
  *text = found.Scalar();
  return true;
}

ConfigSection ConfigSection::Section(std::string_view key) {
  auto child = std::make_shared<internal::ConfigNode>();
  child->path = KeyPath(key);
  const YAML::Node found = Lookup(*node_, key);
  child->key = KeyNode(*node_, key);
  if (found.IsDefined() && !found.IsNull()) {
    if (found.IsMap()) {
      child->node = found;
      state_->maps.push_back(child);
    } else {
      state_->Record(found, child->path, StrCat("expected a map, got ", Describe(found)));
    }
  }
  return ConfigSection(state_, child, child->path);
}

std::vector<ConfigSection> ConfigSection::List(std::string_view key) {
  std::vector<ConfigSection> sections;
  const YAML::Node found = Lookup(*node_, key);
  if (!found.IsDefined() || found.IsNull()) return sections;
  if (!found.IsSequence()) {
    state_->Record(found, KeyPath(key), StrCat("expected a list, got ", Describe(found)));
    return sections;
  }
  for (size_t i = 0; i < found.size(); ++i) {
    auto child = std::make_shared<internal::ConfigNode>();
    child->path = StrCat(KeyPath(key), "[", i, "]");
    if (!found[i].IsMap()) {
      state_->Record(found[i], child->path, StrCat("expected a map, got ", Describe(found[i])));
      continue;
    }
    child->node = found[i];
    state_->maps.push_back(child);
    sections.push_back(ConfigSection(state_, child, child->path));
  }
  return sections;
}

Result<ConfigReader> ConfigReader::FromString(const std::string& text, const std::string& name) {
  auto state = std::make_shared<internal::ConfigState>();
  state->file = name;
  try {
    state->root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    return Status::Invalid(StrCat(name, ":", e.mark.line + 1, ": YAML syntax error: ", e.msg));
  }
  if (state->root.IsNull()) state->root = YAML::Node(YAML::NodeType::Map);
  if (!state->root.IsMap()) {
    return Status::Invalid(StrCat(name, ": expected a map of settings at the top level"));
  }
  return ConfigReader(std::move(state));
}

Result<ConfigReader> ConfigReader::FromFile(const std::string& path) {
  Result<std::string> text = ReadFileToString(path);
  if (!text.ok()) return text.status();
  return FromString(*text, path);
}

ConfigSection ConfigReader::Root() {
  auto root = std::make_shared<internal::ConfigNode>();
  root->node = state_->root;
  state_->maps.push_back(root);
  return ConfigSection(state_, root, "");
}

Status ConfigReader::Finish() const {
  if (!state_->first_error.ok()) return state_->first_error;
  for (const auto& map : state_->maps) {
    for (auto it = map->node.begin(); it != map->node.end(); ++it) {
      const std::string key = it->first.Scalar();
      if (map->used.count(key) == 0) {
        const std::string path = map->path.empty() ? key : StrCat(map->path, ".", key);
        return Status::Invalid(
            StrCat(state_->file, ":", it->first.Mark().line + 1, ": ", path, ": unknown key"));
      }
    }
  }
  return Status::Ok();
}

const std::string& ConfigReader::file() const { return state_->file; }

}  // namespace ttv
