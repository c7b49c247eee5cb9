# Consumes an installed suspcal with find_package (run by tests/CMakeLists.txt).
cmake_minimum_required(VERSION 3.20)
project(suspcal_consumer LANGUAGES CXX)
find_package(suspcal REQUIRED)
add_executable(consumer main.cc)
target_link_libraries(consumer PRIVATE suspcal::suspcal)
