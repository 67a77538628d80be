#pragma once
// Strict JSON reading for build configs and scenes: every key is looked up by name and type,
// and a key nobody asked for is an error naming its full path (e.g. objects[0].material.E).
#include <nlohmann/json.hpp>

#include <Eigen/Core>
#include <functional>
#include <map>
#include <set>
#include <string>

#include "freeform/core/error.hpp"
#include "freeform/core/settings_table.hpp"
#include "freeform/geometry/region.hpp"

namespace freeform::io {

class JsonObject {
public:
  JsonObject(const nlohmann::json& j, std::string path) : j_(j), path_(std::move(path)) {
    require(j_.is_object(), where() + " must be a JSON object");
  }
  std::string where(const std::string& key = "") const {
    if (key.empty()) return path_.empty() ? "the document" : path_;
    return path_.empty() ? key : path_ + "." + key;
  }
  bool has(const std::string& key) const { return j_.contains(key); }
  const nlohmann::json& raw(const std::string& key) {
    require(has(key), where(key) + " is required");
    seen_.insert(key);
    return j_.at(key);
  }

  double number(const std::string& key, double fallback) {
    if (!has(key)) return fallback;
    const auto& v = raw(key);
    require(v.is_number(), where(key) + " must be a number");
    return v.get<double>();
  }
  double number(const std::string& key) {
    require(has(key), where(key) + " is required");
    return number(key, 0.0);
  }
  long integer(const std::string& key, long fallback) {
    if (!has(key)) return fallback;
    const auto& v = raw(key);
    require(v.is_number_integer(), where(key) + " must be an integer");
    require(v.get<double>() == double(v.get<long>()), where(key) + " is out of range");
    return v.get<long>();
  }
  bool boolean(const std::string& key, bool fallback) {
    if (!has(key)) return fallback;
    const auto& v = raw(key);
    require(v.is_boolean(), where(key) + " must be true or false");
    return v.get<bool>();
  }
  std::string string(const std::string& key, const std::string& fallback) {
    if (!has(key)) return fallback;
    const auto& v = raw(key);
    require(v.is_string(), where(key) + " must be a string");
    return v.get<std::string>();
  }
  Eigen::Vector3d vec3(const std::string& key) {
    require(has(key), where(key) + " is required");
    const auto& v = raw(key);
    require(v.is_array() && v.size() == 3, where(key) + " must be an array of 3 numbers");
    Eigen::Vector3d out;
    for (int d = 0; d < 3; ++d) {
      require(v[size_t(d)].is_number(), where(key) + "[" + std::to_string(d) + "] must be a number");
      out(d) = v[size_t(d)].get<double>();
      require(std::isfinite(out(d)), where(key) + "[" + std::to_string(d) + "] must be finite");
    }
    return out;
  }
  Eigen::Vector3d vec3(const std::string& key, const Eigen::Vector3d& fallback) {
    return has(key) ? vec3(key) : fallback;
  }
  JsonObject object(const std::string& key) { return JsonObject(raw(key), where(key)); }
  /// Fails on any key that was not read.
  void finish() const {
    for (auto it = j_.begin(); it != j_.end(); ++it)
      require(seen_.count(it.key()) > 0, "unknown field " + where(it.key()));
  }

private:
  const nlohmann::json& j_;
  std::string path_;
  std::set<std::string> seen_;
};

/// {"type": "box", "min": [..], "max": [..]} | {"type": "sphere", "center": [..], "radius": r} |
/// {"type": "half_space", "normal": [..], "offset": d} (the set n.X <= d).
inline geometry::Region parse_region(JsonObject o) {
  const std::string type = o.string("type", "");
  geometry::Region r;
  if (type == "box") {
    r = geometry::Region::box(o.vec3("min"), o.vec3("max"));
    require((r.b.array() >= r.a.array()).all(), o.where("max") + " must be >= min in every coordinate");
  } else if (type == "sphere") {
    const Eigen::Vector3d c = o.vec3("center");
    const double radius = o.number("radius");
    require(radius > 0 && std::isfinite(radius), o.where("radius") + " must be positive");
    r = geometry::Region::sphere(c, radius);
  } else if (type == "half_space") {
    const Eigen::Vector3d n = o.vec3("normal");
    require(n.norm() > 0, o.where("normal") + " must be nonzero");
    const double d = o.number("offset");
    require(std::isfinite(d), o.where("offset") + " must be finite");
    r = geometry::Region::half_space(n, d);
  } else {
    throw Error(o.where("type") + " must be \"box\", \"sphere\" or \"half_space\" (got \"" + type + "\")");
  }
  o.finish();
  return r;
}

/// Reads the fields of `table` whose keys start with `prefix` ("" or "objects[]."; a key
/// "a.b" is b of the sub-object a) from `root` into `s`, each checked by its table row; a
/// range error names the field's path in the file. Custom rows go to `custom` with the object
/// that holds them and their name there. Sub-objects are finished (unknown keys refused); `root`
/// is left to the caller.
template <class S>
void read_settings(JsonObject& root, const std::vector<SettingField<S>>& table, const std::string& prefix, S& s,
                   const std::function<void(const SettingField<S>&, JsonObject&, const std::string&)>& custom = {}) {
  std::map<std::string, JsonObject> groups;
  for (const auto& f : table) {
    if (f.key.compare(0, prefix.size(), prefix) != 0) continue;
    const std::string rest = f.key.substr(prefix.size());
    if (rest.find('[') != std::string::npos) continue;  // items of a list below this level
    const size_t dot = rest.find('.');
    JsonObject* holder = &root;
    std::string name = rest;
    if (dot != std::string::npos) {
      const std::string group = rest.substr(0, dot);
      name = rest.substr(dot + 1);
      if (!root.has(group)) continue;
      auto it = groups.find(group);
      if (it == groups.end()) it = groups.emplace(group, root.object(group)).first;
      holder = &it->second;
    }
    if (!holder->has(name)) continue;
    if (f.type == FieldType::Custom) {
      if (custom) custom(f, *holder, name);
      continue;
    }
    SettingValue value;
    switch (f.type) {
      case FieldType::Number: value = holder->number(name, 0.0); break;
      case FieldType::Integer: value = holder->integer(name, 0L); break;
      case FieldType::Boolean: value = holder->boolean(name, false); break;
      case FieldType::Text:
      case FieldType::Choice: value = holder->string(name, ""); break;
      case FieldType::Vector3: value = holder->vec3(name); break;
      case FieldType::Custom: break;
    }
    try {
      f.set(s, value);
    } catch (const Error& e) {
      // the row's message names its key; the file's reader names the field's path
      std::string message = e.what();
      const size_t at = message.find(f.key);
      if (at != std::string::npos) message.replace(at, f.key.size(), holder->where(name));
      throw Error(message);
    }
  }
  for (const auto& [group, object] : groups) object.finish();
}

/// The fields of `table` under `prefix` as JSON (custom rows left to the caller).
template <class S>
void write_settings(nlohmann::json& out, const std::vector<SettingField<S>>& table, const std::string& prefix, const S& s) {
  for (const auto& f : table) {
    if (f.type == FieldType::Custom || f.key.compare(0, prefix.size(), prefix) != 0) continue;
    const std::string rest = f.key.substr(prefix.size());
    if (rest.find('[') != std::string::npos) continue;
    nlohmann::json::json_pointer at("/" + [&] { std::string p = rest; for (auto& c : p) if (c == '.') c = '/'; return p; }());
    std::visit([&](const auto& v) {
      using T = std::decay_t<decltype(v)>;
      if constexpr (std::is_same_v<T, Eigen::Vector3d>) out[at] = nlohmann::json::array({v.x(), v.y(), v.z()});
      else out[at] = v;
    }, f.get(s));
  }
}

inline nlohmann::json region_to_json(const geometry::Region& r) {
  auto v = [](const Eigen::Vector3d& p) { return nlohmann::json::array({p.x(), p.y(), p.z()}); };
  switch (r.kind) {
    case geometry::Region::Kind::Box: return {{"type", "box"}, {"min", v(r.a)}, {"max", v(r.b)}};
    case geometry::Region::Kind::Sphere: return {{"type", "sphere"}, {"center", v(r.a)}, {"radius", r.scalar}};
    case geometry::Region::Kind::HalfSpace: return {{"type", "half_space"}, {"normal", v(r.a)}, {"offset", r.scalar}};
  }
  return {};
}

}  // namespace freeform::io
