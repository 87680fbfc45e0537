# A program of your own against an installed hybridlearn:
#   cmake --install build/release --prefix /tmp/hl
#   cmake -S examples/custom_system -B /tmp/custom -DCMAKE_PREFIX_PATH=/tmp/hl && cmake --build /tmp/custom
#   /tmp/custom/custom_system
cmake_minimum_required(VERSION 3.25)
project(custom_system LANGUAGES CXX)

find_package(hybridlearn 0.1 REQUIRED)

add_executable(custom_system main.cpp)
target_compile_features(custom_system PRIVATE cxx_std_20)
target_link_libraries(custom_system PRIVATE hybridlearn::hybridlearn)
