cmake_minimum_required(VERSION 3.18)
project(quadmatch VERSION 0.1.0 LANGUAGES CXX)

# C++17, not 20: LEMON 1.3.1 headers use std::allocator members removed in C++20.
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
# The static core library is linked into the Python module.
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

option(QUADMATCH_BUILD_TESTS "Build the tests" ON)
option(QUADMATCH_BUILD_PYTHON "Build the Python module and the add-on zip" ON)
# A developer's check (README, "Sanitizers"): the CLI and the native tests with AddressSanitizer and
# UndefinedBehaviorSanitizer, every report fatal. Not for the module: Blender would need libasan preloaded.
option(QUADMATCH_SANITIZE "Build with AddressSanitizer and UBSan (slow; no Python module)" OFF)
if(QUADMATCH_SANITIZE)
  if(QUADMATCH_BUILD_PYTHON)
    message(STATUS "QUADMATCH_SANITIZE: the Python module and the add-on are not built")
    set(QUADMATCH_BUILD_PYTHON OFF CACHE BOOL "" FORCE)
  endif()
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenMesh REQUIRED CONFIG)
find_package(PkgConfig REQUIRED)
pkg_check_modules(CBC REQUIRED IMPORTED_TARGET cbc osi-clp)
find_package(lemon REQUIRED CONFIG)
find_package(CHOLMOD REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 CONFIG REQUIRED)
if(QUADMATCH_BUILD_PYTHON)
  # Pin the interpreter Blender embeds (build_addon.py passes -DPython_EXECUTABLE); must come before pybind11.
  find_package(Python 3 REQUIRED COMPONENTS Interpreter Development.Module)
  find_package(pybind11 CONFIG REQUIRED)
else()
  find_package(Python 3 REQUIRED COMPONENTS Interpreter)  # for the CLI tests' scripts
endif()

add_subdirectory(native)
add_subdirectory(bench)

if(QUADMATCH_BUILD_TESTS)
  enable_testing()
  find_package(GTest CONFIG REQUIRED)
  add_subdirectory(tests)
endif()
