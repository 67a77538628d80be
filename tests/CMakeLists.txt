find_package(GTest REQUIRED)
include(GoogleTest)

set(FREEFORM_SHARED_DATA "${PROJECT_SOURCE_DIR}/../shared/data" CACHE PATH "the shared test data (read in place)")

add_executable(freeform_tests
  test_rkpm.cpp
  test_quadrature.cpp
  test_assembly_eigen.cpp
  test_eigen_clusters.cpp
  test_build_stages.cpp
  test_boundary_modes.cpp
  test_mode_file.cpp
  test_ffbuild_cli.cpp
  test_simulation.cpp
  test_cubature.cpp
  test_mesh_formats.cpp
  test_fem.cpp
  test_accuracy.cpp
  test_locking.cpp
  test_inputs.cpp
  test_crop.cpp
  test_material_samples.cpp
  test_splat_colour.cpp
  test_splat_preview.cpp
  test_hard_cases.cpp
  test_contact.cpp
  test_contact_point_pairs.cpp
  test_colliders.cpp
  test_world.cpp
  test_error_estimate.cpp
  test_conservative_advance.cpp
  test_block_cholesky.cpp
  test_settings.cpp
)
target_link_libraries(freeform_tests PRIVATE FreeForm::freeform GTest::gtest_main HDF5::HDF5 assimp::assimp CGAL::CGAL)
target_include_directories(freeform_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_options(freeform_tests PRIVATE ${FREEFORM_ARCH_FLAGS})
target_compile_definitions(freeform_tests PRIVATE
  FREEFORM_SHARED_DATA="${FREEFORM_SHARED_DATA}"
  FREEFORM_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  FFBUILD_PATH="$<TARGET_FILE:ffbuild>")
add_dependencies(freeform_tests ffbuild ffsim ffref ffcompare ffbench_locking)
gtest_discover_tests(freeform_tests DISCOVERY_TIMEOUT 60)

# The installed package: install into a scratch prefix, then build and run a consumer against it.
add_test(NAME installed_package_consumer
  COMMAND ${CMAKE_COMMAND}
    -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DBUILD_DIR=${PROJECT_BINARY_DIR}
    -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/consumer_work
    -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run_consumer_test.cmake)

# The Python package: pip installs it into a virtual environment linked to this build, and pytest
# compares it with the tools (scripts/test-python.sh, tests/python).
add_test(NAME python_package COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/test-python.sh ${PROJECT_BINARY_DIR})

# No numbered development history in the code, tests, scripts and docs (scripts/check_structure.sh).
add_test(NAME structure_no_numbered_history COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/check_structure.sh)
# Every #include points down the pipeline's layers (scripts/check_layers.py, docs/design.md).
find_package(Python3 REQUIRED COMPONENTS Interpreter)
add_test(NAME structure_layers_point_down COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/scripts/check_layers.py)
