# Benchmarks: built with the project, never run by the tests.
add_executable(bench_matching bench_matching.cpp)
target_link_libraries(bench_matching PRIVATE quadmatch_core)
