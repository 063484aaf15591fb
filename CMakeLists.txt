cmake_minimum_required(VERSION 3.25)
project(granulard VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

option(GRANULAR_WERROR "Treat warnings as errors" ON)
option(GRANULAR_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(GRANULAR_TESTS "Build the tests" ON)

# Every executable lands in build/bin (the README and scripts rely on it).
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

# Project-wide compile policy as an interface target, so each folder opts in explicitly.
add_library(granular_options INTERFACE)
add_library(granular::options ALIAS granular_options)
target_compile_options(granular_options INTERFACE
  -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wno-sign-conversion
  # Bit-identical results across builds: no FMA contraction (Box2D does the same).
  -ffp-contract=off
  # std::sqrt without the errno branch (nothing reads errno; results are the same).
  -fno-math-errno
  # g++ 12 reports false -Wrestrict positives inside libstdc++'s std::string at -O2
  # (GCC bug 105329); they are not in our code.
  -Wno-restrict
  $<$<BOOL:${GRANULAR_WERROR}>:-Werror>)
if(GRANULAR_SANITIZE)
  # The sanitizers' instrumentation makes g++ 12 report false -Wmaybe-uninitialized inside
  # libstdc++ (<regex>, std::function); the Release build keeps the warning.
  target_compile_options(granular_options INTERFACE -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all -Wno-maybe-uninitialized)
  target_link_options(granular_options INTERFACE -fsanitize=address,undefined)
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenMP REQUIRED COMPONENTS CXX)
find_package(SQLite3 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
# Debian ships cpp-httplib as a compiled library with a pkg-config file, no CMake config.
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
find_package(Threads REQUIRED)

add_subdirectory(engine)
add_subdirectory(engine/scenes)
add_subdirectory(api/plot)
add_subdirectory(storage)
add_subdirectory(api)
add_subdirectory(bench)
add_subdirectory(service/studies)
add_subdirectory(service)

if(GRANULAR_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
  add_subdirectory(tests)
endif()
