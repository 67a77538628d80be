// ffbuild: geometry -> RKPM skinning eigenmodes in an HDF5 mode file.
// Exit codes: 0 success, 2 usage error (bad option or value), 1 failure (input or numerics).
#include "cli_common.hpp"

#include <filesystem>
#include <iostream>

#include "freeform/freeform.hpp"
#include "freeform/pipeline/build.hpp"

namespace ff = freeform;

int main(int argc, char** argv) {
  CLI::App app{"ffbuild " FREEFORM_VERSION
               ": build RKPM skinning eigenmodes of an object into an HDF5 mode file.\n"
               "INPUT is a mesh (OBJ, STL, PLY, OFF, glTF, ... anything assimp reads; open or messy meshes are\n"
               "alpha-wrapped), a point cloud (PLY, XYZ), a 3D Gaussian splat PLY, or box:LXxLYxLZ.\n"
               "Lengths left at 0 are chosen from the object's size and printed."};
  ff::modes::BuildSettings cli;
  std::string input, output, config, xdmf;
  std::vector<std::string> held, driven;
  bool no_xdmf = false;
  double youngs = 0, poisson = -2, density = 0;
  int modes = 0;
  app.add_option("input", input, "mesh, point cloud or splat file, or box:LXxLYxLZ (may also come from the config's \"input\")");
  app.add_option("--scale", cli.input_scale, "multiply every length of the input by this (e.g. 0.001 for millimetres)");
  app.add_option("--volume-method", cli.volume.method, "auto (closed mesh as is, else alpha wrap), mesh, alpha_wrap")
      ->check(CLI::IsMember({"auto", "mesh", "alpha_wrap"}));
  app.add_option("--alpha", cli.volume.alpha, "alpha-wrap alpha in m after --scale (0: bbox diagonal/50, raised while hollow)");
  app.add_option("-o,--output", output, "mode file to write (HDF5)")->required();
  app.add_option("-c,--config", config, "JSON config holding any setting (docs/config.md); flags override it");
  app.add_option("-m,--modes", modes, "number of skinning modes m (default 16)");
  app.add_option("-E,--youngs", youngs, "Young's modulus E in Pa (default 1e6)");
  app.add_option("--poisson", poisson, "Poisson's ratio nu in (-1, 0.5) (default 0.45)");
  app.add_option("--density", density, "density rho in kg/m^3 (default 1000)");
  app.add_option("--kernel-spacing", cli.kernel_spacing, "kernel grid spacing h_k in m (0: (enclosed volume/320)^(1/3))");
  app.add_option("--kernel-radius", cli.kernel_radius, "kernel support radius as a multiple of h_k (default 2.5)");
  app.add_option("--quad-spacing", cli.quad_spacing, "quadrature grid spacing h_q in m (0: h_k/4)");
  app.add_option("--held", held, "held region for boundary-aware modes: box:X0,Y0,Z0,X1,Y1,Z1 | sphere:CX,CY,CZ,R | halfspace:NX,NY,NZ,D");
  app.add_option("--driven", driven, "driven region (gets a handle with weight 1 on it), same syntax as --held");
  app.add_option("--blend-width", cli.blend_width, "width of the blend to held/driven regions in m (0: h_k)");
  app.add_option("--eigensolver", cli.eigensolver, "auto, arpack or dense")->check(CLI::IsMember({"auto", "arpack", "dense"}));
  app.add_flag("--complete-clusters", cli.complete_clusters, "extend m to the end of a cluster of equal eigenvalues");
  bool no_cubature = false;
  app.add_flag("--no-cubature", no_cubature, "do not fit and store the dynamics cubature (ffsim then fits it at load)");
  app.add_option("--xdmf", xdmf, "XDMF sidecar path (default: the output with .xdmf)");
  app.add_flag("--no-xdmf", no_xdmf, "do not write the XDMF sidecar");
  ff::cli::CommonFlags common;
  ff::cli::add_common_flags(app, common, "ffbuild " FREEFORM_VERSION);
  if (const auto code = ff::cli::parse(app, argc, argv)) return *code;
  const auto parallelism = ff::cli::apply(common);
  auto log = ff::logger();

  ff::modes::BuildSettings settings;
  try {
    if (!config.empty()) settings = ff::io::read_build_config(config, settings);
    if (!input.empty()) settings.input = input;
    // the mode file records where the geometry is, for ffsim's surfaces and ffref's meshing from
    // any folder: an absolute path
    if (settings.input.rfind("box:", 0) != 0 && !settings.input.empty() && std::filesystem::exists(settings.input))
      settings.input = std::filesystem::absolute(settings.input).lexically_normal().string();
    if (app.count("--modes")) settings.modes = modes;
    if (app.count("--scale")) settings.input_scale = cli.input_scale;
    if (app.count("--volume-method")) settings.volume.method = cli.volume.method;
    if (app.count("--alpha")) settings.volume.alpha = cli.volume.alpha;
    if (app.count("--youngs")) settings.material.youngs = youngs;
    if (app.count("--poisson")) settings.material.poisson = poisson;
    if (app.count("--density")) settings.material.density = density;
    if (app.count("--kernel-spacing")) settings.kernel_spacing = cli.kernel_spacing;
    if (app.count("--kernel-radius")) settings.kernel_radius = cli.kernel_radius;
    if (app.count("--quad-spacing")) settings.quad_spacing = cli.quad_spacing;
    if (app.count("--blend-width")) settings.blend_width = cli.blend_width;
    if (app.count("--eigensolver")) settings.eigensolver = cli.eigensolver;
    if (cli.complete_clusters) settings.complete_clusters = true;
    if (no_cubature) settings.fit_cubature = false;
    if (!held.empty()) settings.held_regions.clear();
    for (const auto& h : held) settings.held_regions.push_back(ff::io::parse_region_spec(h, "--held"));
    if (!driven.empty()) settings.driven_regions.clear();
    for (const auto& d : driven) settings.driven_regions.push_back(ff::io::parse_region_spec(d, "--driven"));
    if (settings.input.empty()) throw ff::Error("no input: pass a mesh, point cloud or splat file or box:LXxLYxLZ, or set \"input\" in --config");
    ff::modes::validate(settings);
    const std::filesystem::path out(output);
    const auto dir = out.has_parent_path() ? out.parent_path() : std::filesystem::path(".");
    if (!std::filesystem::is_directory(dir)) throw ff::Error("output directory '" + dir.string() + "' does not exist; check -o");
  } catch (const ff::Error& e) {
    log->error("{}", e.what());
    return 2;
  }

  return ff::cli::guarded([&] {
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
