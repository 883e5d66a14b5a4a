include(GoogleTest)
add_executable(quadmatch_tests
  native/test_intake.cpp
  native/test_cross_field.cpp
  native/test_matching.cpp)
target_link_libraries(quadmatch_tests PRIVATE quadmatch_core GTest::gtest_main)
target_compile_definitions(quadmatch_tests PRIVATE
  QUADMATCH_TEST_DATA="${CMAKE_CURRENT_SOURCE_DIR}/data"
  QUADMATCH_SHARED_MESHES="${CMAKE_SOURCE_DIR}/../shared/meshes")
gtest_discover_tests(quadmatch_tests DISCOVERY_TIMEOUT 60)
