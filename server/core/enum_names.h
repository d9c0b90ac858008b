// One table per enum: its values with the names that config files, the REST API and the CLI use,
// in the order a user reads them. The table gives a value's name, a name's value and the list of
// names for an error message, in place of a hand-written switch and parse loop per enum.
//
//   constexpr auto kCameraRoles = MakeEnumNames<CameraRole>(
//       {{CameraRole::kBall, "ball"}, {CameraRole::kRacket, "racket"}, {CameraRole::kBoth, "both"}});
//   kCameraRoles.Name(CameraRole::kBall) == "ball";  kCameraRoles.List() == "ball | racket | both"
#pragma once

#include <array>
#include <cstddef>
#include <string>
#include <string_view>
#include <utility>

namespace ttv {

template <typename E, size_t N>
class EnumNames {
 public:
  using Entry = std::pair<E, std::string_view>;
  constexpr explicit EnumNames(const std::array<Entry, N>& entries) : entries_(entries) {}

  // The value's name; `unknown` for a value the table lacks (an enum cast from bad data).
  constexpr std::string_view Name(E value, std::string_view unknown = "unknown") const {
    for (const Entry& e : entries_) {
      if (e.first == value) return e.second;
    }
    return unknown;
  }
  // False (and *value untouched) when `text` is not one of the names.
  constexpr bool Parse(std::string_view text, E* value) const {
    for (const Entry& e : entries_) {
      if (e.second == text) {
        *value = e.first;
        return true;
      }
    }
    return false;
  }
  // "a | b | c", for messages that say what is allowed.
  std::string List(std::string_view separator = " | ") const {
    std::string out;
    for (const Entry& e : entries_) {
      if (!out.empty()) out += separator;
      out += e.second;
    }
    return out;
  }
  constexpr const std::array<Entry, N>& entries() const { return entries_; }

 private:
  std::array<Entry, N> entries_;
};

template <typename E, size_t N>
constexpr EnumNames<E, N> MakeEnumNames(const std::pair<E, std::string_view> (&entries)[N]) {
  std::array<std::pair<E, std::string_view>, N> table{};
  for (size_t i = 0; i < N; ++i) table[i] = entries[i];
  return EnumNames<E, N>(table);
}

}  // namespace ttv
