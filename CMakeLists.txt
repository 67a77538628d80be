cmake_minimum_required(VERSION 3.20)
project(FreeForm VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
option(FREEFORM_BUILD_TESTS "Build the GoogleTest suite" ON)
option(FREEFORM_BUILD_APPS "Build ffbuild, ffsim and the benchmarks" ON)
# The Python package (python/CMakeLists.txt) builds the library static, inside its extension
# module, and installs only the module: a wheel holds no headers or CMake package.
option(FREEFORM_SHARED "Build libfreeform as a shared library (static: position-independent, for the Python module)" ON)
option(FREEFORM_INSTALL "Install rules for the library, its headers, tools and CMake package" ON)
# Eigen's small dense kernels (the reduced Hessian, 4x4 moment matrices) run 2-3x faster with
# the host's vector units. The flag is PUBLIC so that code linking FreeForm is compiled the same
# way (Eigen's fixed-size types must agree on alignment across the library boundary).
option(FREEFORM_NATIVE "Optimise for this machine's CPU (-march=native); turn off for portable binaries" ON)
set(FREEFORM_SANITIZE "" CACHE STRING "Sanitizers for the parsers, the mode-file loader, the simulator and the tools, e.g. address,undefined (the CI's second build)")
option(FREEFORM_FUZZ "Build the libFuzzer harnesses in tests/fuzz (needs clang)" OFF)
if(FREEFORM_SANITIZE)
  # every program links the sanitizer runtimes (ASan's allocator sees every allocation); the units
  # instrumented are listed below at FREEFORM_SANITIZED_SOURCES
  add_link_options(-fsanitize=${FREEFORM_SANITIZE})
  # Eigen takes glibc's malloc as aligned except under AddressSanitizer, where it aligns by hand:
  # with instrumented and plain units in one program, memory one allocates the other freed with
  # the wrong call (ASan: bad-free in ~TriangleMesh). Every unit aligns by hand instead.
  add_compile_definitions(EIGEN_MALLOC_ALREADY_ALIGNED=0)
endif()
if(FREEFORM_FUZZ)
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

# Dependencies, all from Debian's packages (scripts/install-deps.sh installs them).
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(TBB REQUIRED)
find_package(spdlog REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CGAL REQUIRED)
find_package(assimp REQUIRED)
find_package(HDF5 REQUIRED COMPONENTS C)
find_package(PkgConfig REQUIRED)
pkg_check_modules(ARPACK REQUIRED IMPORTED_TARGET arpack)
pkg_check_modules(XXHASH REQUIRED IMPORTED_TARGET libxxhash)
find_path(CHOLMOD_INCLUDE_DIR cholmod.h PATH_SUFFIXES suitesparse REQUIRED)
find_library(CHOLMOD_LIBRARY cholmod REQUIRED)
find_library(SUITESPARSECONFIG_LIBRARY suitesparseconfig REQUIRED)
find_path(NANOFLANN_INCLUDE_DIR nanoflann.hpp REQUIRED)
find_package(PNG REQUIRED)

configure_file(cmake/version.hpp.in ${CMAKE_CURRENT_BINARY_DIR}/generated/freeform/version.hpp @ONLY)

# The library: include/ declares each stage, src/ compiles it (docs/design.md); the parsers (assimp, CGAL,
# HDF5) and the ARPACK/CHOLMOD solve are compiled here so engines do not compile them.
if(FREEFORM_SHARED)
  set(FREEFORM_LIBRARY_TYPE SHARED)
else()
  set(FREEFORM_LIBRARY_TYPE STATIC)
endif()
add_library(freeform ${FREEFORM_LIBRARY_TYPE}
  src/core/log.cpp
  src/core/hash.cpp
  src/core/settings_table.cpp
  src/rkpm/rkpm_basis.cpp
  src/quadrature/grid_quadrature.cpp
  src/assembly/weight_hessian.cpp
  src/eigen/eigen_result.cpp
  src/eigen/dense_eigen.cpp
  src/eigen/block_cholesky.cpp
  src/modes/skinning_basis.cpp
  src/modes/pressure_space.cpp
  src/modes/eigen_clusters.cpp
  src/modes/underresolved_kernels.cpp
  src/modes/spurious_modes.cpp
  src/modes/driven_handles.cpp
  src/modes/mode_spectrum.cpp
  src/modes/build_settings.cpp
  src/sim/neo_hookean.cpp
  src/sim/reduced_model.cpp
  src/sim/cubature.cpp
  src/sim/nnls.cpp
  src/geometry/mesh_reader.cpp
  src/geometry/mesh_solid.cpp
  src/geometry/point_cloud.cpp
  src/geometry/gaussian_splats.cpp
  src/geometry/spherical_harmonics.cpp
  src/geometry/alpha_wrap.cpp
  src/geometry/input_geometry.cpp
  src/geometry/volume_recovery.cpp
  src/geometry/object_selection.cpp
  src/geometry/point_cells.cpp
  src/material/material_samples.cpp
  src/geometry/triangle_grid.cpp
  src/formats/ply_file.cpp
  src/eigen/arpack_shift_invert.cpp
  src/modes/build_modes.cpp
  src/modes/enlarged_modes.cpp
  src/io/build_config.cpp
  src/formats/hdf5_util.cpp
  src/io/mode_file.cpp
  src/pipeline/build.cpp
  src/sim/fitted_cubature.cpp
  src/sim/terms/elastic_term.cpp
  src/sim/terms/penalty_term.cpp
  src/sim/terms/contact_barrier.cpp
  src/sim/terms/contact_point_pairs.cpp
  src/sim/terms/ground_contact_term.cpp
  src/sim/terms/collider_contact_term.cpp
  src/sim/terms/object_contact_term.cpp
  src/sim/newton_solver.cpp
  src/sim/solver_settings.cpp
  src/sim/cubature_choice.cpp
  src/sim/simulator.cpp
  src/sim/world.cpp
  src/sim/error_estimate.cpp
  src/scene/scene.cpp
  src/scene/object_estimates.cpp
  src/io/trajectory_file.cpp
  src/io/skinning_file.cpp
  src/io/surface_output.cpp
  src/io/splat_preview.cpp
  src/fem/tet_mesh.cpp
  src/fem/mesh_generation.cpp
  src/fem/p2_element.cpp
  src/fem/fem_solver.cpp
  src/fem/fem_scene.cpp
)
add_library(FreeForm::freeform ALIAS freeform)
set_target_properties(freeform PROPERTIES VERSION ${PROJECT_VERSION} SOVERSION 0 OUTPUT_NAME freeform POSITION_INDEPENDENT_CODE ON)
target_include_directories(freeform
  PUBLIC
    $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
    $<BUILD_INTERFACE:${CMAKE_CURRENT_BINARY_DIR}/generated>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
  PRIVATE
    ${CMAKE_CURRENT_SOURCE_DIR}/src
    ${CHOLMOD_INCLUDE_DIR})
target_include_directories(freeform SYSTEM PUBLIC $<BUILD_INTERFACE:${NANOFLANN_INCLUDE_DIR}>)
target_link_libraries(freeform
  PUBLIC Eigen3::Eigen TBB::tbb spdlog::spdlog
  PRIVATE nlohmann_json::nlohmann_json CGAL::CGAL assimp::assimp HDF5::HDF5 PkgConfig::ARPACK PkgConfig::XXHASH PNG::PNG
          ${CHOLMOD_LIBRARY} ${SUITESPARSECONFIG_LIBRARY})
target_compile_options(freeform PRIVATE -Wall -Wextra)
# -march=native is FreeForm's own (the library, its tools and tests), not a consumer's: a program
# that links FreeForm chooses its own architecture. Eigen's alignment is part of the layout of
# every FreeForm type with fixed-size Eigen members, and it follows the architecture (16 bytes
# for SSE, 32 for AVX), so it is pinned for FreeForm and everything that links it; a consumer
# built without AVX lays those types out as the library does (test installed_package_consumer).
set(FREEFORM_ARCH_FLAGS "")
if(FREEFORM_NATIVE)
  set(FREEFORM_ARCH_FLAGS -march=native)
endif()
target_compile_options(freeform PRIVATE ${FREEFORM_ARCH_FLAGS})
target_compile_definitions(freeform PUBLIC EIGEN_MAX_ALIGN_BYTES=32 EIGEN_MAX_STATIC_ALIGN_BYTES=32)
# CGAL asks for -frounding-math for its exact predicates
set_source_files_properties(src/geometry/mesh_solid.cpp src/geometry/alpha_wrap.cpp src/geometry/object_selection.cpp src/fem/mesh_generation.cpp PROPERTIES COMPILE_OPTIONS "-frounding-math")
# What the sanitized build instruments: every parser (meshes, clouds, splats, PLY, build configs,
# scenes, HDF5 files and the CLI tools), the mode-file loader and the simulator with its terms and
# cubature. The mode build's numerics, CGAL's meshing and the FEM reference run uninstrumented:
# instrumenting them took most of the sanitized build and made their tests 17x slower
# (docs/robustness.md, "Sanitizers").
set(FREEFORM_SANITIZED_SOURCES
  src/core/settings_table.cpp src/modes/build_settings.cpp src/io/build_config.cpp src/formats/hdf5_util.cpp src/io/mode_file.cpp src/formats/ply_file.cpp
  src/io/trajectory_file.cpp
  src/io/skinning_file.cpp src/io/surface_output.cpp src/io/splat_preview.cpp
  src/geometry/mesh_reader.cpp src/geometry/point_cloud.cpp src/geometry/gaussian_splats.cpp src/geometry/spherical_harmonics.cpp
  src/geometry/input_geometry.cpp src/geometry/point_cells.cpp
  src/scene/scene.cpp src/fem/fem_scene.cpp
  src/sim/neo_hookean.cpp src/sim/reduced_model.cpp src/sim/cubature.cpp src/sim/nnls.cpp
  src/sim/fitted_cubature.cpp src/sim/terms/elastic_term.cpp src/sim/terms/penalty_term.cpp
  src/sim/terms/contact_barrier.cpp src/sim/terms/contact_point_pairs.cpp src/sim/terms/ground_contact_term.cpp src/sim/terms/collider_contact_term.cpp
  src/sim/terms/object_contact_term.cpp src/geometry/triangle_grid.cpp
  src/sim/newton_solver.cpp src/sim/solver_settings.cpp src/sim/cubature_choice.cpp
  src/sim/simulator.cpp src/sim/world.cpp
  apps/ffbuild.cpp apps/ffsim.cpp apps/ffref.cpp apps/ffcompare.cpp)
if(FREEFORM_SANITIZE)
  set_property(SOURCE ${FREEFORM_SANITIZED_SOURCES} APPEND PROPERTY COMPILE_OPTIONS
               -fsanitize=${FREEFORM_SANITIZE} -fno-omit-frame-pointer -fno-sanitize-recover=all)
endif()

if(FREEFORM_BUILD_APPS)
  find_package(CLI11 REQUIRED)
  add_executable(ffbuild apps/ffbuild.cpp)
  target_link_libraries(ffbuild PRIVATE FreeForm::freeform CLI11::CLI11)
  add_executable(ffsim apps/ffsim.cpp)
  target_link_libraries(ffsim PRIVATE FreeForm::freeform CLI11::CLI11)
  add_executable(ffref apps/ffref.cpp)
  target_link_libraries(ffref PRIVATE FreeForm::freeform CLI11::CLI11)
  add_executable(ffcompare apps/ffcompare.cpp)
  target_link_libraries(ffcompare PRIVATE FreeForm::freeform CLI11::CLI11 nlohmann_json::nlohmann_json)
  add_executable(ffbench_build apps/ffbench_build.cpp)
  target_link_libraries(ffbench_build PRIVATE FreeForm::freeform CLI11::CLI11)
  add_executable(ffbench_sim apps/ffbench_sim.cpp)
  target_link_libraries(ffbench_sim PRIVATE FreeForm::freeform CLI11::CLI11)
  add_executable(ffbench_world apps/ffbench_world.cpp)
  target_link_libraries(ffbench_world PRIVATE FreeForm::freeform CLI11::CLI11)
  add_executable(ffbench_locking apps/ffbench_locking.cpp)
  target_link_libraries(ffbench_locking PRIVATE FreeForm::freeform CLI11::CLI11)
  foreach(tool ffbuild ffsim ffref ffcompare ffbench_build ffbench_sim ffbench_world ffbench_locking)
    target_compile_options(${tool} PRIVATE ${FREEFORM_ARCH_FLAGS})
  endforeach()
  if(FREEFORM_INSTALL)
    install(TARGETS ffbuild ffsim ffref ffcompare RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  endif()
endif()

# Installable package: find_package(FreeForm) gives FreeForm::freeform.
if(FREEFORM_INSTALL)
  install(TARGETS freeform EXPORT FreeFormTargets
    LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
    ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
    RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  install(DIRECTORY include/freeform DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
  install(FILES ${CMAKE_CURRENT_BINARY_DIR}/generated/freeform/version.hpp DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/freeform)
  install(EXPORT FreeFormTargets NAMESPACE FreeForm:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/FreeForm)
  configure_package_config_file(cmake/FreeFormConfig.cmake.in ${CMAKE_CURRENT_BINARY_DIR}/FreeFormConfig.cmake
    INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/FreeForm)
  write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/FreeFormConfigVersion.cmake COMPATIBILITY SameMinorVersion)
  install(FILES ${CMAKE_CURRENT_BINARY_DIR}/FreeFormConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/FreeFormConfigVersion.cmake
    DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/FreeForm)
endif()

if(FREEFORM_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(FREEFORM_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
