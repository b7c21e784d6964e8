# A separate project that uses an installed svkit the way a user would:
# find_package(svkit) and link svkit::svkit, nothing else. Run by
# tests/consumer/run_consumer.cmake (ctest: installed_package_consumer).
cmake_minimum_required(VERSION 3.20)
project(svkit_consumer LANGUAGES CXX)

find_package(svkit 0.1 REQUIRED)

add_executable(app main.cpp)
target_link_libraries(app PRIVATE svkit::svkit)
