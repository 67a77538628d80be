#include "freeform/io/build_config.hpp"

#include <filesystem>
#include <fstream>
#include <cmath>
#include <sstream>

#include "io/json_reader.hpp"

namespace freeform::io {

using nlohmann::json;

namespace {
std::vector<material::MaterialOverride> parse_material_overrides(JsonObject& holder, const std::string& key) {
  const auto& list = holder.raw(key);
  require(list.is_array(), holder.where(key) + " must be an array");
  std::vector<material::MaterialOverride> out;
  for (size_t i = 0; i < list.size(); ++i) {
    JsonObject o(list[i], holder.where(key) + "[" + std::to_string(i) + "]");
    material::MaterialOverride mo;
    mo.region = parse_region(o.object("region"));
    if (o.has("E")) mo.youngs = o.number("E");
    if (o.has("nu")) mo.poisson = o.number("nu");
    if (o.has("rho")) mo.density = o.number("rho");
    o.finish();
    out.push_back(mo);
  }
  return out;
}
std::vector<long> parse_indices(JsonObject& holder, const std::string& key) {
  const auto& list = holder.raw(key);
  require(list.is_array(), holder.where(key) + " must be an array of point indices");
  std::vector<long> out;
  out.reserve(list.size());
  for (size_t i = 0; i < list.size(); ++i) {
    require(list[i].is_number_integer() && list[i].get<long>() >= 0,
            holder.where(key) + "[" + std::to_string(i) + "] must be a point index (an integer from 0)");
    out.push_back(list[i].get<long>());
  }
  return out;
}
}  // namespace

modes::BuildSettings parse_build_config(const std::string& text, const modes::BuildSettings& base,
                                        const std::string& source) {
  json doc;
  try {
    doc = json::parse(text);
  } catch (const json::exception& e) {  // parse errors, and numbers out of range
    throw Error("config '" + source + "' is not valid JSON: " + e.what());
  }
  modes::BuildSettings s = base;
  try {
    JsonObject root(doc, "");
    auto regions = [](JsonObject& holder, const std::string& key, std::vector<geometry::Region>& out) {
      const auto& list = holder.raw(key);
      require(list.is_array(), holder.where(key) + " must be an array of regions");
      out.clear();
      for (size_t i = 0; i < list.size(); ++i)
        out.push_back(parse_region(JsonObject(list[i], holder.where(key) + "[" + std::to_string(i) + "]")));
    };
    read_settings<modes::BuildSettings>(
        root, modes::build_settings_table(), "", s,
        [&](const SettingField<modes::BuildSettings>& f, JsonObject& holder, const std::string& name) {
          if (auto* list = modes::region_list(s, f.key)) regions(holder, name, *list);
          else if (f.key == "crop.indices") s.volume.crop_indices = parse_indices(holder, name);
          else if (f.key == "material_overrides") s.material_overrides = parse_material_overrides(holder, name);
        });
    root.finish();
  } catch (const Error& e) {
    throw Error("config '" + source + "': " + e.what());
  } catch (const json::exception& e) {
    throw Error("config '" + source + "': " + e.what());
  }
  return s;
}

modes::BuildSettings read_build_config(const std::string& path, const modes::BuildSettings& base) {
  std::ifstream in(path);
  require(in.good(), "cannot open config file '" + path + "'");
  std::stringstream text;
  text << in.rdbuf();
  modes::BuildSettings s = parse_build_config(text.str(), base, path);
  // a mesh named by the config is relative to the config file, as scene paths are to the scene
  if (s.input != base.input && !s.input.empty() && s.input.rfind("box:", 0) != 0 && std::filesystem::path(s.input).is_relative())
    s.input = (std::filesystem::absolute(path).parent_path() / s.input).lexically_normal().string();
  return s;
}

geometry::Region parse_region_spec(const std::string& spec, const std::string& option) {
  const auto colon = spec.find(':');
  const std::string kind = spec.substr(0, colon);
  std::vector<double> v;
  if (colon != std::string::npos) {
    std::stringstream in(spec.substr(colon + 1));
    std::string item;
    while (std::getline(in, item, ',')) {
      try {
        size_t used = 0;
        v.push_back(std::stod(item, &used));
        require(used == item.size() && std::isfinite(v.back()), "");
      } catch (...) {
        throw Error(option + " '" + spec + "': '" + item + "' is not a number");
      }
    }
  }
  auto need = [&](size_t n, const char* form) {
    require(v.size() == n, option + " '" + spec + "' must be of the form " + form);
  };
  if (kind == "box") {
    need(6, "box:X0,Y0,Z0,X1,Y1,Z1");
    const Eigen::Vector3d lo(v[0], v[1], v[2]), hi(v[3], v[4], v[5]);
    require((hi.array() >= lo.array()).all(), option + " '" + spec + "': the max corner must not be below the min corner");
    return geometry::Region::box(lo, hi);
  }
  if (kind == "sphere") {
    need(4, "sphere:CX,CY,CZ,R");
    require(v[3] > 0, option + " '" + spec + "': the radius must be positive");
    return geometry::Region::sphere({v[0], v[1], v[2]}, v[3]);
  }
  if (kind == "halfspace") {
    need(4, "halfspace:NX,NY,NZ,D");
    const Eigen::Vector3d n(v[0], v[1], v[2]);
    require(n.norm() > 0, option + " '" + spec + "': the normal must be nonzero");
    return geometry::Region::half_space(n, v[3]);
  }
  throw Error(option + " '" + spec + "': unknown region kind '" + kind + "' (box, sphere or halfspace)");
}

std::string build_config_to_json(const modes::BuildSettings& s) {
  json j = json::object();
  write_settings(j, modes::build_settings_table(), "", s);
  json overrides = json::array();
  for (const auto& o : s.material_overrides) {
    json e = {{"region", region_to_json(o.region)}};
    if (o.youngs) e["E"] = *o.youngs;
    if (o.poisson) e["nu"] = *o.poisson;
    if (o.density) e["rho"] = *o.density;
    overrides.push_back(e);
  }
  j["material_overrides"] = overrides;
  json held = json::array(), driven = json::array(), crop = json::array();
  for (const auto& r : s.held_regions) held.push_back(region_to_json(r));
  for (const auto& r : s.driven_regions) driven.push_back(region_to_json(r));
  for (const auto& r : s.volume.crop_regions) crop.push_back(region_to_json(r));
  j["boundary"]["held"] = held;
  j["boundary"]["driven"] = driven;
  j["crop"]["regions"] = crop;
  j["crop"]["indices"] = s.volume.crop_indices;
  return j.dump(2);
}

}  // namespace freeform::io
