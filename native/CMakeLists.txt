# Core library: every stage; the CLI and the Python module are thin front ends over it.
add_library(quadmatch_core STATIC
  src/intake.cpp
  src/polygon_triangulation.cpp
  src/shapes.cpp
  src/geometry.cpp
  src/features.cpp
  src/refinement.cpp
  src/cross_field.cpp
  src/parameterization.cpp
  src/given_parameterization.cpp
  src/ports.cpp
  src/singularity_graph.cpp
  src/separatrices.cpp
  src/patch_layout.cpp
  src/output_polygons.cpp
  src/quad_mesh.cpp
  src/matching.cpp
  src/matching_cbc.cpp
  src/library_checks.cpp
  src/quad_input.cpp
  src/pipeline.cpp
  src/debug_output.cpp)
target_include_directories(quadmatch_core PUBLIC include)
target_compile_options(quadmatch_core PRIVATE -Wall -Wextra)
target_compile_definitions(quadmatch_core PUBLIC _USE_MATH_DEFINES)
target_include_directories(quadmatch_core PRIVATE ${LEMON_INCLUDE_DIRS})
target_link_libraries(quadmatch_core
  PUBLIC OpenMeshCore Eigen3::Eigen nlohmann_json::nlohmann_json
  PRIVATE PkgConfig::CBC CHOLMOD::CHOLMOD)
# Compiled into every program and module that links the core (not into the static library, whose
# members are only pulled in for the core's own references): see the file for why.
target_sources(quadmatch_core INTERFACE $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/src/serial_openmp.cpp>)

add_executable(quadmatch cli/main.cpp)
target_link_libraries(quadmatch PRIVATE quadmatch_core CLI11::CLI11)

if(QUADMATCH_BUILD_PYTHON)
  pybind11_add_module(_native python/module.cpp)
  target_link_libraries(_native PRIVATE quadmatch_core)
  set_target_properties(_native PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/python)

  # The add-on zip: addon/quadmatch plus the native module, installable from Blender's Preferences.
  set(ADDON_STAGE ${CMAKE_BINARY_DIR}/addon_stage)
  set(ADDON_ZIP ${CMAKE_SOURCE_DIR}/dist/quadmatch.zip)
  file(GLOB_RECURSE ADDON_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/addon/quadmatch/*.py
       ${CMAKE_SOURCE_DIR}/addon/quadmatch/*.toml)
  add_custom_command(OUTPUT ${ADDON_ZIP}
    COMMAND ${CMAKE_COMMAND} -E rm -rf ${ADDON_STAGE}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${ADDON_STAGE}
    COMMAND ${CMAKE_COMMAND} -E copy_directory ${CMAKE_SOURCE_DIR}/addon/quadmatch ${ADDON_STAGE}/quadmatch
    COMMAND ${CMAKE_COMMAND} -E rm -rf ${ADDON_STAGE}/quadmatch/__pycache__
    COMMAND ${CMAKE_COMMAND} -E copy $<TARGET_FILE:_native> ${ADDON_STAGE}/quadmatch/
    COMMAND ${CMAKE_COMMAND} -E make_directory ${CMAKE_SOURCE_DIR}/dist
    COMMAND ${CMAKE_COMMAND} -E rm -f ${ADDON_ZIP}
    COMMAND ${CMAKE_COMMAND} -E chdir ${ADDON_STAGE} ${CMAKE_COMMAND} -E tar cf ${ADDON_ZIP} --format=zip quadmatch
    DEPENDS _native ${ADDON_SOURCES}
    COMMENT "Packing dist/quadmatch.zip")
  add_custom_target(addon_zip ALL DEPENDS ${ADDON_ZIP})
endif()
