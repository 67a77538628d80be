// The option schema: named choices parsed in one place, one table per settings struct that the
// readers check through, and the docs held to the tables.
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "freeform/core/settings_table.hpp"
#include "freeform/io/build_config.hpp"
#include "freeform/modes/build_settings.hpp"
#include "freeform/scene/scene.hpp"
#include "test_support.hpp"

using namespace freeform;

namespace {
std::string read_text(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

template <class E>
void expect_names_round_trip() {
  for (const auto& [value, name] : OptionNames<E>::names) {
    EXPECT_EQ(parse_option<E>(name, "x"), value) << name;
    EXPECT_STREQ(option_name(value), name);
  }
}
}  // namespace

TEST(Settings, EveryNamedChoiceParsesInOnePlaceAndRefusesOthers) {
  expect_names_round_trip<sim::CubatureMethod>();
  expect_names_round_trip<sim::VolumetricMode>();
  expect_names_round_trip<modes::Eigensolver>();
  expect_names_round_trip<geometry::VolumeMethod>();
  expect_names_round_trip<geometry::InputKind>();
  expect_names_round_trip<scene::MeshFormat>();
  expect_names_round_trip<scene::Integrator>();
  const std::string e = fft::error_of([] { parse_option<sim::CubatureMethod>("nnls", "objects[0].cubature"); });
  EXPECT_EQ(e, "objects[0].cubature must be auto, fitted, grid or full (got \"nnls\")");
}

// every ranged row of the build table refuses a value just outside its range, and the message
// names the key as the config file spells it; the value at the edge (or just inside) is taken
TEST(Settings, BuildConfigRefusesEveryOutOfRangeValueByItsKey) {
  long checked = 0;
  for (const auto& f : modes::build_settings_table()) {
    if (f.type != FieldType::Number && f.type != FieldType::Integer) continue;
    if (!std::isfinite(f.range.lo)) continue;
    const bool integer = f.type == FieldType::Integer;
    const double below = f.range.lo_open ? f.range.lo : f.range.lo - (integer ? 1 : 1e-3 * std::max(1.0, std::abs(f.range.lo)));
    if (f.range.zero_is_auto && below == 0) continue;
    const size_t dot = f.key.find('.');
    auto config = [&](double v) {
      std::ostringstream value;
      value.precision(17);
      value << v;
      return dot == std::string::npos ? "{\"" + f.key + "\": " + value.str() + "}"
                                      : "{\"" + f.key.substr(0, dot) + "\": {\"" + f.key.substr(dot + 1) + "\": " + value.str() + "}}";
    };
    const std::string e = fft::error_of([&] { io::parse_build_config(config(below), {}, "c.json"); });
    EXPECT_NE(e.find(f.key + " must be"), std::string::npos) << f.key << ": " << e;
    const double inside = f.range.lo_open ? f.range.lo + (integer ? 1 : 1e-3 * std::max(1.0, std::abs(f.range.lo))) : f.range.lo;
    if (f.range.contains(inside)) EXPECT_EQ(fft::error_of([&] { io::parse_build_config(config(inside), {}, "c.json"); }), "") << f.key;
    ++checked;
  }
  EXPECT_GE(checked, 12);
  // a choice names its key and its choices
  EXPECT_NE(fft::error_of([] { io::parse_build_config(R"({"eigen": {"solver": "lanczos"}})", {}, "c.json"); })
                .find("eigen.solver must be auto, arpack or dense"),
            std::string::npos);
}

// the record the mode file keeps is read back to the same settings, field by field
TEST(Settings, BuildConfigRecordReadsBackToTheSameSettings) {
  modes::BuildSettings s;
  s.input = "box:2x1x1";
  s.modes = 9;
  s.volume.method = geometry::VolumeMethod::AlphaWrap;
  s.volume.alpha = 0.03;
  s.material.poisson = 0.3;
  s.kernel_radius = 2.2;
  s.kernel_jitter = 0.2;
  s.drop_underresolved_kernels = false;
  s.eigensolver = modes::Eigensolver::Dense;
  s.complete_clusters = true;
  s.fit_cubature = false;
  s.held_regions = {geometry::Region::half_space({1, 0, 0}, 0.1)};
  const modes::BuildSettings back = io::parse_build_config(io::build_config_to_json(s), {}, "record");
  for (const auto& f : modes::build_settings_table()) {
    if (f.type == FieldType::Custom) continue;
    EXPECT_TRUE(f.get(back) == f.get(s)) << f.key;
  }
  ASSERT_EQ(back.held_regions.size(), 1u);
  EXPECT_EQ(back.held_regions[0].scalar, 0.1);
}

// a library error names the setting; the CLI adds the flag only for whole keys
TEST(Settings, FlagHintNamesTheFlagOfAWholeKey) {
  const auto& t = modes::build_settings_table();
  EXPECT_EQ(flag_hint(t, "modes must be >= 1 (got 0)"), "; on the command line: --modes sets modes");
  EXPECT_EQ(flag_hint(t, "objects[0].use_modes must be at least 1"), "");
  EXPECT_EQ(flag_hint(t, "lower modes or kernel.spacing"),
            "; on the command line: --modes sets modes, --kernel-spacing sets kernel.spacing");
  EXPECT_EQ(flag_hint(t, "decrease quadrature.spacing."), "; on the command line: --quad-spacing sets quadrature.spacing");
}

// docs/config.md and docs/scene.md hold the tables as the code has them
TEST(Settings, DocsListEverySettingAsTheTablesHaveIt) {
  const std::string config = read_text(std::string(FREEFORM_SOURCE_DIR) + "/docs/config.md");
  EXPECT_NE(config.find(settings_markdown(modes::build_settings_table(), true)), std::string::npos)
      << "docs/config.md is not the table of `ffbuild --list-settings`:\n"
      << settings_markdown(modes::build_settings_table(), true);
  const std::string scene = read_text(std::string(FREEFORM_SOURCE_DIR) + "/docs/scene.md");
  for (const std::string& table :
       {settings_markdown(scene::scene_settings_table()), settings_markdown(scene::ground_settings_table()),
        settings_markdown(scene::contact_settings_table()), settings_markdown(scene::collider_settings_table()),
        settings_markdown(sim::solver_settings_table()), settings_markdown(scene::estimate_settings_table()),
        settings_markdown(scene::object_settings_table()),
        settings_markdown(scene::output_settings_table())})
    EXPECT_NE(scene.find(table), std::string::npos) << "docs/scene.md lacks the table of `ffsim --list-settings`:\n" << table;
}

TEST(Settings, SceneRangesNameTheirJsonPath) {
  auto message = [](const std::string& json) { return fft::error_of([&] { scene::parse_scene(json, ".", "s.json"); }); };
  EXPECT_NE(message(R"({"solver": {"quasi_newton_pairs": 101}, "objects": [{"modes": "m.h5"}]})")
                .find("solver.quasi_newton_pairs must be in 0..100 (got 101)"),
            std::string::npos);
  EXPECT_NE(message(R"({"objects": [{"modes": "m.h5", "cubature_points": -3}]})").find("objects[0].cubature_points must be >= 0"),
            std::string::npos);
  EXPECT_NE(message(R"({"ground": {"friction": -1}, "objects": [{"modes": "m.h5"}]})").find("ground.friction must be >= 0"),
            std::string::npos);
  EXPECT_NE(message(R"({"output": {"mesh_format": "stl"}, "objects": [{"modes": "m.h5"}]})")
                .find("output.mesh_format must be obj, ply or none"),
            std::string::npos);
  EXPECT_NE(message(R"({"integrator": "rk4", "objects": [{"modes": "m.h5"}]})").find("integrator must be implicit_euler or static"),
            std::string::npos);
}
