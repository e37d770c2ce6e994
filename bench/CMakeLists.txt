# Benchmark programs (make bench runs bench/run BUILD_DIR; nothing here is a test).
add_executable(pl_bench ${CMAKE_CURRENT_SOURCE_DIR}/pl_bench.c)
target_link_libraries(pl_bench PRIVATE pl_objects m)
