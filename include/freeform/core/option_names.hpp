#pragma once
// Settings that take one of a few named values are enums; each lists its names once, in an
// OptionNames specialisation next to the enum, and every reader (build config, scene, CLI),
// writer (mode file record) and message parses and prints it through the functions here.
#include <array>
#include <string>
#include <string_view>
#include <utility>

#include "freeform/core/error.hpp"

namespace freeform {

/// Specialise with `static constexpr std::array<std::pair<E, const char*>, N> names`.
template <class E>
struct OptionNames;

/// The choices of E as prose: "auto, fitted, grid or full".
template <class E>
std::string option_choices() {
  const auto& names = OptionNames<E>::names;
  std::string out;
  for (size_t i = 0; i < names.size(); ++i) {
    if (i > 0) out += i + 1 == names.size() ? " or " : ", ";
    out += names[i].second;
  }
  return out;
}

/// The enum named `text`; otherwise an Error naming `setting` and the choices.
template <class E>
E parse_option(std::string_view text, std::string_view setting) {
  for (const auto& [value, name] : OptionNames<E>::names)
    if (text == name) return value;
  throw Error(std::string(setting) + " must be " + option_choices<E>() + " (got \"" + std::string(text) + "\")");
}

template <class E>
const char* option_name(E value) {
  for (const auto& [v, name] : OptionNames<E>::names)
    if (v == value) return name;
  return "?";
}

}  // namespace freeform
