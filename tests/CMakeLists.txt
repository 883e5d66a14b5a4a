include(GoogleTest)
add_executable(quadmatch_tests
  native/test_intake.cpp
  native/test_cross_field.cpp
  native/test_matching.cpp
  native/test_parameterization.cpp
  native/test_singularity_graph.cpp
  native/test_patch_layout.cpp
  native/test_quad_input.cpp
  native/test_quad_mesh.cpp)
target_link_libraries(quadmatch_tests PRIVATE quadmatch_core GTest::gtest_main)
target_compile_definitions(quadmatch_tests PRIVATE
  QUADMATCH_TEST_DATA="${CMAKE_CURRENT_SOURCE_DIR}/data"
  QUADMATCH_SHARED_MESHES="${CMAKE_SOURCE_DIR}/../shared/meshes")
# One OpenBLAS thread, as the CLI runs (it sets OPENBLAS_NUM_THREADS=1 for itself): the tests then
# see the CLI's rounding in CHOLMOD's dense kernels, on which a folded map's details can turn, and
# no idle BLAS thread spins (the native tests: 43 -> 2 s of system time, no slower).
gtest_discover_tests(quadmatch_tests DISCOVERY_TIMEOUT 60 PROPERTIES ENVIRONMENT "OPENBLAS_NUM_THREADS=1")

# Python bindings, run with the interpreter Blender embeds.
if(QUADMATCH_BUILD_PYTHON)
  add_test(NAME python_bindings
    COMMAND ${Python_EXECUTABLE} -m unittest discover -s ${CMAKE_CURRENT_SOURCE_DIR}/python -v)
  set_tests_properties(python_bindings PROPERTIES ENVIRONMENT
    "PYTHONPATH=${CMAKE_BINARY_DIR}/python;QUADMATCH_ASSERT_PROBE_LIBRARY=$<TARGET_FILE:assert_probe>")
endif()

# CLI exit-code contract on broken files and every shared mesh. (The probe library fails an
# assertion when loaded, in CBC's search or in Clp's simplex: the CLI's own __assert_fail must turn
# the first into one line and exit 4, and the matching must go on without the others.)
add_library(assert_probe SHARED native/assert_probe.cpp)
# Linked to CBC even though it calls it only through dlsym (not as needed): so that CBC is loaded
# with the probe, where the probe's dlsym(RTLD_NEXT) finds it (the Python module loads its own copy
# locally, out of the probe's sight).
target_link_libraries(assert_probe PRIVATE -Wl,--no-as-needed PkgConfig::CBC ${CMAKE_DL_LIBS})
add_test(NAME cli_contract
  COMMAND ${Python_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_cli.py $<TARGET_FILE:quadmatch>)
if(QUADMATCH_SANITIZE)
  # The sanitizers' runtime must be the first library loaded, so no probe is preloaded (those tests
  # skip), and their shadow memory needs more address space than the limits tested (that test skips).
  set_tests_properties(cli_contract PROPERTIES ENVIRONMENT "QUADMATCH_SANITIZED=1")
else()
  set_tests_properties(cli_contract PROPERTIES ENVIRONMENT "QUADMATCH_ASSERT_PROBE_LIBRARY=$<TARGET_FILE:assert_probe>")
endif()

# Every shared mesh intake accepts, laid out with the defaults: valid, pure quads, no flipped UVs
# (about 1.5 minutes on two cores; prints "skipped" without ../shared/meshes).
add_test(NAME shared_layouts
  COMMAND ${Python_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_shared_layouts.py $<TARGET_FILE:quadmatch>
          ${CMAKE_SOURCE_DIR}/../shared/meshes)
set_tests_properties(shared_layouts PROPERTIES TIMEOUT 1200)

# Benchmark runner smoke test: two generated meshes, results into a temporary folder (never bench/).
add_test(NAME bench_smoke
  COMMAND ${Python_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/bench_smoke.py $<TARGET_FILE:quadmatch>
          ${CMAKE_SOURCE_DIR}/bench/run.py)

# The add-on inside headless Blender (no PASS_REGULAR_EXPRESSION: it would hide the exit code).
find_program(BLENDER_EXECUTABLE blender)
if(NOT QUADMATCH_BUILD_PYTHON)
  message(STATUS "no Python module: the add-on tests are not registered")
elseif(BLENDER_EXECUTABLE)
  add_test(NAME blender_addon
    COMMAND ${Python_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/blender/run_in_blender.py
            ${CMAKE_CURRENT_SOURCE_DIR}/blender/test_addon.py ${CMAKE_SOURCE_DIR}/dist/quadmatch.zip
            ${CMAKE_SOURCE_DIR}/../shared/meshes)
  # A failed check inside CBC (the probe library preloaded fails every one): Blender lives on.
  add_test(NAME blender_failed_check
    COMMAND ${Python_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/blender/run_in_blender.py
            ${CMAKE_CURRENT_SOURCE_DIR}/blender/test_failed_check.py ${CMAKE_SOURCE_DIR}/dist/quadmatch.zip)
  set_tests_properties(blender_failed_check PROPERTIES
    ENVIRONMENT "LD_PRELOAD=$<TARGET_FILE:assert_probe>;QUADMATCH_ASSERT_PROBE=cbc" TIMEOUT 300)
  # Undo needs a real window: Blender under Xvfb.
  find_program(XVFB_RUN xvfb-run)
  if(XVFB_RUN)
    add_test(NAME blender_undo_window
      COMMAND ${Python_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/blender/run_in_blender.py --window
              ${CMAKE_CURRENT_SOURCE_DIR}/blender/test_undo.py ${CMAKE_SOURCE_DIR}/dist/quadmatch.zip)
    set_tests_properties(blender_undo_window PROPERTIES TIMEOUT 300)
  else()
    message(WARNING "xvfb-run not found: the undo test is not registered (run 'python3 build_addon.py setup')")
  endif()
else()
  message(WARNING "blender not found: the add-on tests are not registered (run 'python3 build_addon.py setup')")
endif()
