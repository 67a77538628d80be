#pragma once
// One table per settings struct: each field's key (its path in the JSON file), command-line
// flag, type, default, allowed range and one-line doc. The config and scene readers read and
// check through it, the mode file's record is written through it, the CLI registers its flags
// from it and prints it (--list-settings), and a test holds docs/config.md and docs/scene.md to
// it. Library errors name a setting by its key; the CLI adds the flag (flag_hint).
#include <Eigen/Core>

#include <cctype>
#include <functional>
#include <limits>
#include <string>
#include <type_traits>
#include <variant>
#include <vector>

#include "freeform/core/option_names.hpp"

namespace freeform {

enum class FieldType { Number, Integer, Boolean, Text, Choice, Vector3, Custom };

/// A setting's value as the readers hand it over.
using SettingValue = std::variant<double, long, bool, std::string, Eigen::Vector3d>;

/// Allowed values of a number or an integer: lo <= v <= hi (strict where open); 0 is also
/// allowed when it means "automatic".
struct FieldRange {
  double lo = -std::numeric_limits<double>::infinity();
  double hi = std::numeric_limits<double>::infinity();
  bool lo_open = false, hi_open = false;
  bool zero_is_auto = false;
  bool contains(double v) const;
  /// "> 0", ">= 1", "in [0, 1)", "in 0..4" (integers); "" for any finite value.
  std::string describe(bool integer) const;
};
inline FieldRange positive() { return {0, std::numeric_limits<double>::infinity(), true}; }
inline FieldRange positive_or_auto() { FieldRange r = positive(); r.zero_is_auto = true; return r; }
inline FieldRange at_least(double lo) { return {lo}; }
inline FieldRange between(double lo, double hi, bool hi_open = false) { return {lo, hi, false, hi_open}; }
inline FieldRange any_value() { return {}; }

template <class S>
struct SettingField {
  std::string key;           ///< JSON path, e.g. "kernel.spacing"; "objects[].cubature" for list items
  std::string flag;          ///< command-line flag, "" when none; "--no-x" for a boolean the flag turns off
  FieldType type = FieldType::Custom;
  std::string default_text;  ///< as docs print it
  FieldRange range;
  std::string doc;           ///< one line
  std::vector<std::string> choices;                     ///< Choice: the names
  std::function<SettingValue(const S&)> get;            ///< empty for Custom
  std::function<void(S&, const SettingValue&)> set;     ///< checks the range; empty for Custom

  std::string type_text() const;  ///< "number > 0", "integer in 1..64", "auto, mesh or alpha_wrap", ...
};

/// Throws an Error naming `key` (and what it is, `doc`) when `value` is not finite or out of `range`.
void check_setting(const std::string& key, double value, const FieldRange& range, bool integer, const std::string& doc);

/// The table as a Markdown table (key, type, default, meaning), for docs and --list-settings.
template <class S>
std::string settings_markdown(const std::vector<SettingField<S>>& fields, bool with_flags = false);

/// "; on the command line, --kernel-spacing" for every table key quoted in `message`.
template <class S>
std::string flag_hint(const std::vector<SettingField<S>>& fields, const std::string& message);

namespace detail {
template <class T, class = void>
struct is_option_enum : std::false_type {};
template <class T>
struct is_option_enum<T, std::void_t<decltype(OptionNames<T>::names)>> : std::true_type {};
}  // namespace detail

/// A table row for the member `ref(s)` returns; its type picks the field type.
template <class S, class Ref>
SettingField<S> setting(std::string key, std::string flag, Ref ref, std::string default_text, FieldRange range,
                        std::string doc) {
  using T = std::decay_t<decltype(ref(std::declval<S&>()))>;
  SettingField<S> f;
  f.key = std::move(key);
  f.flag = std::move(flag);
  f.default_text = std::move(default_text);
  f.range = range;
  f.doc = std::move(doc);
  const std::string k = f.key, doc_line = f.doc;
  f.get = [ref](const S& s) -> SettingValue {
    const T& v = ref(const_cast<S&>(s));
    if constexpr (std::is_same_v<T, double>) return v;
    else if constexpr (std::is_same_v<T, bool>) return v;
    else if constexpr (std::is_integral_v<T>) return long(v);
    else if constexpr (std::is_same_v<T, std::string>) return v;
    else if constexpr (std::is_same_v<T, Eigen::Vector3d>) return v;
    else return std::string(option_name(v));
  };
  if constexpr (std::is_same_v<T, double>) {
    f.type = FieldType::Number;
    f.set = [ref, k, range, doc_line](S& s, const SettingValue& v) {
      const double x = std::holds_alternative<long>(v) ? double(std::get<long>(v)) : std::get<double>(v);
      check_setting(k, x, range, false, doc_line);
      ref(s) = x;
    };
  } else if constexpr (std::is_same_v<T, bool>) {
    f.type = FieldType::Boolean;
    f.set = [ref](S& s, const SettingValue& v) { ref(s) = std::get<bool>(v); };
  } else if constexpr (std::is_integral_v<T>) {
    f.type = FieldType::Integer;
    f.set = [ref, k, range, doc_line](S& s, const SettingValue& v) {
      const long x = std::get<long>(v);
      check_setting(k, double(x), range, true, doc_line);
      if (x < long(std::numeric_limits<T>::min()) || x > long(std::numeric_limits<T>::max()))
        throw Error(k + " is out of range (got " + std::to_string(x) + ")");
      ref(s) = T(x);
    };
  } else if constexpr (std::is_same_v<T, std::string>) {
    f.type = FieldType::Text;
    f.set = [ref](S& s, const SettingValue& v) { ref(s) = std::get<std::string>(v); };
  } else if constexpr (std::is_same_v<T, Eigen::Vector3d>) {
    f.type = FieldType::Vector3;
    f.set = [ref](S& s, const SettingValue& v) { ref(s) = std::get<Eigen::Vector3d>(v); };
  } else {
    static_assert(detail::is_option_enum<T>::value, "a setting is a number, integer, bool, string, [3] or a named enum");
    f.type = FieldType::Choice;
    for (const auto& [value, name] : OptionNames<T>::names) f.choices.push_back(name);
    f.set = [ref, k](S& s, const SettingValue& v) { ref(s) = parse_option<T>(std::get<std::string>(v), k); };
  }
  return f;
}

/// A row for docs and help only (regions, lists, sub-objects), read by its reader's own code.
template <class S>
SettingField<S> custom_setting(std::string key, std::string flag, std::string type_text, std::string default_text,
                               std::string doc) {
  SettingField<S> f;
  f.key = std::move(key);
  f.flag = std::move(flag);
  f.type = FieldType::Custom;
  f.choices = {std::move(type_text)};
  f.default_text = std::move(default_text);
  f.doc = std::move(doc);
  return f;
}

template <class S>
std::string SettingField<S>::type_text() const {
  switch (type) {
    case FieldType::Number: { const std::string r = range.describe(false); return r.empty() ? "number" : "number " + r; }
    case FieldType::Integer: { const std::string r = range.describe(true); return r.empty() ? "integer" : "integer " + r; }
    case FieldType::Boolean: return "bool";
    case FieldType::Text: return "string";
    case FieldType::Vector3: return "[x, y, z]";
    case FieldType::Choice: {
      std::string out;
      for (size_t i = 0; i < choices.size(); ++i) out += (i ? (i + 1 == choices.size() ? " or " : ", ") : "") + ("`" + choices[i] + "`");
      return out;
    }
    case FieldType::Custom: return choices.empty() ? "" : choices[0];
  }
  return "";
}

template <class S>
std::string settings_markdown(const std::vector<SettingField<S>>& fields, bool with_flags) {
  std::string out = with_flags ? "| key | flag | type | default | meaning |\n|---|---|---|---|---|\n"
                               : "| key | type | default | meaning |\n|---|---|---|---|\n";
  for (const auto& f : fields) {
    out += "| `" + f.key + "` | ";
    if (with_flags) out += (f.flag.empty() ? std::string() : "`" + f.flag + "`") + " | ";
    out += f.type_text() + " | " + f.default_text + " | " + f.doc + " |\n";
  }
  return out;
}

template <class S>
std::string flag_hint(const std::vector<SettingField<S>>& fields, const std::string& message) {
  std::string hint;
  for (const auto& f : fields) {
    if (f.flag.empty()) continue;
    // the key as a whole word: "modes" must not match inside "use_modes" or "modes.h5"
    const auto part = [](char c) { return std::isalnum((unsigned char)c) || c == '_' || c == '.' || c == '[' || c == '/'; };
    for (size_t at = message.find(f.key); at != std::string::npos; at = message.find(f.key, at + 1)) {
      const size_t end = at + f.key.size();
      const bool word_before = at > 0 && part(message[at - 1]);
      const bool word_after = end < message.size() && part(message[end]) &&
                              !(message[end] == '.' && (end + 1 == message.size() || message[end + 1] == ' '));
      if (word_before || word_after) continue;
      hint += (hint.empty() ? "; on the command line: " : ", ") + f.flag + " sets " + f.key;
      break;
    }
  }
  return hint;
}

}  // namespace freeform
