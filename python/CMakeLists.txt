# The Python package's extension module, freeform._core (pyproject.toml builds it with
# scikit-build-core). By default it compiles FreeForm here as a static library inside the
# module, so a wheel needs only the Debian packages of scripts/install-deps.sh at run time.
# FREEFORM_PYTHON_PREFIX links an installed FreeForm instead (the test job links the build it
# has just made, so the library is compiled once: scripts/test-python.sh).
cmake_minimum_required(VERSION 3.20)
project(freeform_python LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
find_package(Python 3.9 REQUIRED COMPONENTS Interpreter Development.Module)
find_package(pybind11 2.10 CONFIG REQUIRED)

set(FREEFORM_PYTHON_PREFIX "" CACHE PATH "prefix of an installed FreeForm to link (empty: build the library here)")
if(FREEFORM_PYTHON_PREFIX)
  find_package(FreeForm CONFIG REQUIRED PATHS ${FREEFORM_PYTHON_PREFIX} NO_DEFAULT_PATH)
else()
  set(FREEFORM_BUILD_TESTS OFF CACHE BOOL "" FORCE)
  set(FREEFORM_BUILD_APPS OFF CACHE BOOL "" FORCE)
  set(FREEFORM_SHARED OFF CACHE BOOL "" FORCE)
  set(FREEFORM_INSTALL OFF CACHE BOOL "" FORCE)
  add_subdirectory(${CMAKE_CURRENT_SOURCE_DIR}/.. freeform_library EXCLUDE_FROM_ALL)
endif()

pybind11_add_module(_core MODULE
  src/module.cpp
  src/bind_build.cpp
  src/bind_simulator.cpp
  src/bind_world.cpp
  src/bind_scene.cpp)
target_link_libraries(_core PRIVATE FreeForm::freeform)
if(NOT FREEFORM_PYTHON_PREFIX AND FREEFORM_NATIVE)
  # Linked statically, the module and the library are one program: an inline function or Eigen
  # kernel the bindings compile for another architecture would be the one copy the library
  # calls too (the linker keeps one), and the numbers would differ from the tools' in the last
  # bits. So the bindings are compiled as the library is.
  target_compile_options(_core PRIVATE -march=native)
endif()
target_compile_options(_core PRIVATE -Wall -Wextra)
# an installed FreeForm is found where it was installed (its lib/ goes into the module's RPATH)
set_target_properties(_core PROPERTIES INSTALL_RPATH_USE_LINK_PATH TRUE)
install(TARGETS _core LIBRARY DESTINATION freeform)
