#include "freeform/io/build_config.hpp"

#include <filesystem>
#include <fstream>
#include <cmath>
#include <sstream>

#include "io/json_reader.hpp"

namespace freeform::io {

using nlohmann::json;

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
    s.input = root.string("input", s.input);
    s.modes = root.integer("modes", s.modes);
    s.input_scale = root.number("input_scale", s.input_scale);
    s.fit_cubature = root.boolean("fit_cubature", s.fit_cubature);
    if (root.has("volume")) {
      JsonObject v = root.object("volume");
      s.volume.method = v.string("method", s.volume.method);
      s.volume.alpha = v.number("alpha", s.volume.alpha);
      s.volume.offset = v.number("offset", s.volume.offset);
      s.volume.min_component_fraction = v.number("min_component_fraction", s.volume.min_component_fraction);
      s.volume.splat_min_opacity = v.number("splat_min_opacity", s.volume.splat_min_opacity);
      s.volume.splat_extent = v.number("splat_extent", s.volume.splat_extent);
      v.finish();
    }
    if (root.has("material")) {
      JsonObject m = root.object("material");
      s.material.youngs = m.number("E", s.material.youngs);
      s.material.poisson = m.number("nu", s.material.poisson);
      s.material.density = m.number("rho", s.material.density);
      m.finish();
    }
    if (root.has("material_overrides")) {
      const auto& list = root.raw("material_overrides");
      require(list.is_array(), "material_overrides must be an array");
      s.material_overrides.clear();
      for (size_t i = 0; i < list.size(); ++i) {
        JsonObject o(list[i], "material_overrides[" + std::to_string(i) + "]");
        material::MaterialOverride mo;
        mo.region = parse_region(o.object("region"));
        if (o.has("E")) mo.youngs = o.number("E");
        if (o.has("nu")) mo.poisson = o.number("nu");
        if (o.has("rho")) mo.density = o.number("rho");
        o.finish();
        s.material_overrides.push_back(mo);
      }
    }
    if (root.has("kernel")) {
      JsonObject k = root.object("kernel");
      s.kernel_spacing = k.number("spacing", s.kernel_spacing);
      s.kernel_radius = k.number("radius", s.kernel_radius);
      s.kernel_outer_layers = k.integer("outer_layers", s.kernel_outer_layers);
      s.kernel_jitter = k.number("jitter", s.kernel_jitter);
      s.kernel_seed = int(k.integer("seed", s.kernel_seed));
      s.window_sigma = k.number("window_sigma", s.window_sigma);
      s.max_moment_condition = k.number("max_moment_condition", s.max_moment_condition);
      s.drop_underresolved_kernels = k.boolean("drop_underresolved", s.drop_underresolved_kernels);
      k.finish();
    }
    if (root.has("quadrature")) {
      JsonObject q = root.object("quadrature");
      s.quad_spacing = q.number("spacing", s.quad_spacing);
      s.quad_cross_samples = q.integer("cross_samples", s.quad_cross_samples);
      q.finish();
    }
    if (root.has("boundary")) {
      JsonObject b = root.object("boundary");
      auto regions = [&](const char* key, std::vector<geometry::Region>& out) {
        if (!b.has(key)) return;
        const auto& list = b.raw(key);
        require(list.is_array(), b.where(key) + " must be an array of regions");
        out.clear();
        for (size_t i = 0; i < list.size(); ++i)
          out.push_back(parse_region(JsonObject(list[i], b.where(key) + "[" + std::to_string(i) + "]")));
      };
      regions("held", s.held_regions);
      regions("driven", s.driven_regions);
      s.blend_width = b.number("blend_width", s.blend_width);
      b.finish();
    }
    if (root.has("eigen")) {
      JsonObject e = root.object("eigen");
      s.eigensolver = e.string("solver", s.eigensolver);
      s.eigen_tolerance = e.number("tolerance", s.eigen_tolerance);
      s.complete_clusters = e.boolean("complete_clusters", s.complete_clusters);
      e.finish();
    }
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
  require(in.good(), "cannot open config file '" + path + "'; check --config");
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
  json j;
  j["input"] = s.input;
  j["modes"] = s.modes;
  j["input_scale"] = s.input_scale;
  j["fit_cubature"] = s.fit_cubature;
  j["volume"] = {{"method", s.volume.method}, {"alpha", s.volume.alpha}, {"offset", s.volume.offset},
                 {"min_component_fraction", s.volume.min_component_fraction},
                 {"splat_min_opacity", s.volume.splat_min_opacity}, {"splat_extent", s.volume.splat_extent}};
  j["material"] = {{"E", s.material.youngs}, {"nu", s.material.poisson}, {"rho", s.material.density}};
  json overrides = json::array();
  for (const auto& o : s.material_overrides) {
    json e = {{"region", region_to_json(o.region)}};
    if (o.youngs) e["E"] = *o.youngs;
    if (o.poisson) e["nu"] = *o.poisson;
    if (o.density) e["rho"] = *o.density;
    overrides.push_back(e);
  }
  j["material_overrides"] = overrides;
  j["kernel"] = {{"spacing", s.kernel_spacing}, {"radius", s.kernel_radius}, {"outer_layers", s.kernel_outer_layers},
                 {"jitter", s.kernel_jitter}, {"seed", s.kernel_seed},
                 {"window_sigma", s.window_sigma}, {"max_moment_condition", s.max_moment_condition},
                 {"drop_underresolved", s.drop_underresolved_kernels}};
  j["quadrature"] = {{"spacing", s.quad_spacing}, {"cross_samples", s.quad_cross_samples}};
  json held = json::array(), driven = json::array();
  for (const auto& r : s.held_regions) held.push_back(region_to_json(r));
  for (const auto& r : s.driven_regions) driven.push_back(region_to_json(r));
  j["boundary"] = {{"held", held}, {"driven", driven}, {"blend_width", s.blend_width}};
  j["eigen"] = {{"solver", s.eigensolver}, {"tolerance", s.eigen_tolerance}, {"complete_clusters", s.complete_clusters}};
  return j.dump(2);
}

}  // namespace freeform::io
