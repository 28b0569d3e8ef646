cmake_minimum_required(VERSION 3.22)
project(dockhil VERSION 0.1.0 LANGUAGES CXX)

option(DOCKHIL_BUILD_TESTS "Build the GoogleTest suites" ON)
option(DOCKHIL_BUILD_BENCHMARKS "Build the Google Benchmark targets" ON)
option(DOCKHIL_WERROR "Treat compiler warnings as errors" OFF)
option(DOCKHIL_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(SUNDIALS REQUIRED COMPONENTS cvode nvecserial)
find_package(yaml-cpp REQUIRED)
find_package(urdfdom REQUIRED)
find_package(nlohmann_json 3.10 REQUIRED)

# Common warning/sanitizer settings, applied per target through this interface library.
add_library(dockhil_options INTERFACE)
target_compile_options(dockhil_options INTERFACE -Wall -Wextra -Wpedantic -Wshadow -Wconversion
                                                 -Wno-sign-conversion)
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
  # GCC 12 reports false -Wrestrict positives inside libstdc++'s std::string at -O3 (GCC PR 105329).
  target_compile_options(dockhil_options INTERFACE -Wno-restrict)
endif()
if(DOCKHIL_WERROR)
  target_compile_options(dockhil_options INTERFACE -Werror)
endif()
if(DOCKHIL_SANITIZE)
  target_compile_options(dockhil_options INTERFACE -fsanitize=address,undefined -fno-omit-frame-pointer)
  target_link_options(dockhil_options INTERFACE -fsanitize=address,undefined)
endif()

add_subdirectory(lcmtypes)
add_subdirectory(src)

if(DOCKHIL_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(test)
endif()

if(DOCKHIL_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()
