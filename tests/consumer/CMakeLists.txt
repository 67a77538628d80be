cmake_minimum_required(VERSION 3.20)
project(freeform_consumer CXX)
set(CMAKE_CXX_STANDARD 17)
find_package(FreeForm 0.1 REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE FreeForm::freeform)
# the engine example of apps/, built against the installed package only
add_executable(engine_example ${ENGINE_EXAMPLE})
target_link_libraries(engine_example PRIVATE FreeForm::freeform)
# FreeForm's architecture flags stay its own: this consumer is built for the default architecture
# (SSE, no AVX) against a library built with -march=native, and runs (the pinned Eigen alignment
# keeps the layouts of both sides the same).
get_target_property(freeform_options FreeForm::freeform INTERFACE_COMPILE_OPTIONS)
if(freeform_options MATCHES "march")
  message(FATAL_ERROR "FreeForm::freeform passes architecture flags to its consumers: ${freeform_options}")
endif()
