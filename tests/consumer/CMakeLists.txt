cmake_minimum_required(VERSION 3.20)
project(freeform_consumer CXX)
set(CMAKE_CXX_STANDARD 17)
find_package(FreeForm 0.1 REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE FreeForm::freeform)
# the engine example of apps/, built against the installed package only
add_executable(engine_example ${ENGINE_EXAMPLE})
target_link_libraries(engine_example PRIVATE FreeForm::freeform)
