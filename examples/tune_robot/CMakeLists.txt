# A program that uses the installed ddtune package:
#   cmake -S examples/tune_robot -B build-example -DCMAKE_PREFIX_PATH=<prefix of `cmake --install`>
#   cmake --build build-example && build-example/tune_robot [robot.json]
cmake_minimum_required(VERSION 3.20)
project(ddtune_example LANGUAGES CXX)

find_package(ddtune 0.1 REQUIRED)

add_executable(tune_robot main.cc)
target_link_libraries(tune_robot PRIVATE ddtune::ddtune)
