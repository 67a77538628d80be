// ffbuild: geometry -> RKPM skinning eigenmodes in an HDF5 mode file.
// Exit codes: 0 success, 2 usage error (bad option or value), 1 failure (input or numerics).
#include "cli_common.hpp"

#include <filesystem>
#include <iostream>
#include <map>

#include "freeform/freeform.hpp"
#include "freeform/pipeline/build.hpp"

namespace ff = freeform;

int main(int argc, char** argv) {
  CLI::App app{"ffbuild " FREEFORM_VERSION
               ": build RKPM skinning eigenmodes of an object into an HDF5 mode file.\n"
               "INPUT is a mesh (OBJ, STL, PLY, OFF, glTF, ... anything assimp reads; open or messy meshes are\n"
               "alpha-wrapped), a point cloud (PLY, XYZ), a 3D Gaussian splat PLY, or box:LXxLYxLZ.\n"
               "Lengths left at 0 are chosen from the object's size and printed."};
  std::string output, config, xdmf;
  bool no_xdmf = false, list_settings = false;
  // every build setting with a flag comes from the settings table (modes/build_settings.hpp):
  // its flag, help line and range check; the value given is kept as text until the config is read
  const auto& table = ff::modes::build_settings_table();
  std::map<std::string, std::string> given;       // key -> value text
  std::map<std::string, std::vector<std::string>> given_regions;
  std::map<std::string, bool> given_switches;
  const std::map<std::string, std::string> short_names = {{"--modes", "-m"}, {"--youngs", "-E"}};
  app.add_option("input", given["input"], "mesh, point cloud or splat file, or box:LXxLYxLZ (may also come from the config's \"input\")");
  for (const auto& f : table) {
    if (f.flag.empty()) continue;
    const auto alias = short_names.find(f.flag);
    const std::string names = alias == short_names.end() ? f.flag : alias->second + "," + f.flag;
    const std::string help = f.doc + " [" + f.key + ", default " + f.default_text + "]";
    if (f.type == ff::FieldType::Boolean) {
      app.add_flag(names, given_switches[f.key], (f.flag.rfind("--no-", 0) == 0 ? "do not " : "") + help);
    } else if (f.type == ff::FieldType::Custom) {
      app.add_option(names, given_regions[f.key], help);
    } else {
      auto* option = app.add_option(names, given[f.key], help);
      if (f.type == ff::FieldType::Choice) option->check(CLI::IsMember(f.choices));
      else option->type_name(f.type == ff::FieldType::Number ? "NUMBER" : f.type == ff::FieldType::Integer ? "INT" : "TEXT");
    }
  }
  app.add_option("-o,--output", output, "mode file to write (HDF5)");
  app.add_option("-c,--config", config, "JSON config holding any setting (docs/config.md); flags override it");
  app.add_option("--xdmf", xdmf, "XDMF sidecar path (default: the output with .xdmf)");
  app.add_flag("--no-xdmf", no_xdmf, "do not write the XDMF sidecar");
  app.add_flag("--list-settings", list_settings, "print every build setting (key, flag, type, default, meaning) and exit");
  ff::cli::CommonFlags common;
  ff::cli::add_common_flags(app, common, "ffbuild " FREEFORM_VERSION);
  if (const auto code = ff::cli::parse(app, argc, argv)) return *code;
  if (list_settings) {
    std::cout << ff::settings_markdown(table, true);
    return 0;
  }
  const auto parallelism = ff::cli::apply(common);
  auto log = ff::logger();

  ff::modes::BuildSettings settings;
  try {
    if (output.empty()) throw ff::Error("no output: pass -o FILE.h5");
    if (!config.empty()) settings = ff::io::read_build_config(config, settings);
    for (const auto& f : table) {
      if (f.type == ff::FieldType::Custom) {
        const auto it = given_regions.find(f.key);
        if (it == given_regions.end() || it->second.empty()) continue;
        auto& regions = *ff::modes::region_list(settings, f.key);
        regions.clear();
        for (const auto& spec : it->second) regions.push_back(ff::io::parse_region_spec(spec, f.flag));
      } else if (f.type == ff::FieldType::Boolean) {
        // a flag switches its setting away from the default: --no-cubature off, --complete-clusters on
        if (given_switches[f.key]) f.set(settings, f.flag.rfind("--no-", 0) != 0);
      } else if (const auto it = given.find(f.key); it != given.end() && (f.key != "input" ? app.count(f.flag) > 0 : !it->second.empty())) {
        f.set(settings, ff::cli::setting_value(f, it->second));
      }
    }
    // the mode file records where the geometry is, for ffsim's surfaces and ffref's meshing from
    // any folder: an absolute path
    if (settings.input.rfind("box:", 0) != 0 && !settings.input.empty() && std::filesystem::exists(settings.input))
      settings.input = std::filesystem::absolute(settings.input).lexically_normal().string();
    if (settings.input.empty()) throw ff::Error("no input: pass a mesh, point cloud or splat file or box:LXxLYxLZ, or set \"input\" in --config");
    ff::modes::validate(settings);
    const std::filesystem::path out(output);
    const auto dir = out.has_parent_path() ? out.parent_path() : std::filesystem::path(".");
    if (!std::filesystem::is_directory(dir)) throw ff::Error("output directory '" + dir.string() + "' does not exist; check -o");
  } catch (const ff::Error& e) {
    log->error("{}{}", e.what(), ff::flag_hint(table, e.what()));
    return 2;
  }

  return ff::cli::guarded(table, [&] {
    ff::Stopwatch total;
    ff::modes::ModeSet ms = ff::pipeline::build(settings);
    ff::Stopwatch write_clock;
    if (!no_xdmf && xdmf.empty()) xdmf = std::filesystem::path(output).replace_extension(".xdmf").string();
    ms.timings.emplace_back("write", 0.0);
    ff::io::write_mode_file(ms, output, no_xdmf ? "" : xdmf);
    ms.timings.back().second = write_clock.seconds();
    std::string stages;
    for (const auto& [name, t] : ms.timings) stages += fmt::format(" {} {:.3f}s", name, t);
    log->info("timing:{}", stages);
    log->info("wrote {} ({} modes, {} driven handles, {} quadrature points) in {:.3f} s total", output,
              ms.weights.cols(), ms.driven_weights.cols(), ms.quadrature.size(), total.seconds());
    return 0;
  });
}
