# Benchmark programs (make bench runs bench/run BUILD_DIR; nothing here is a test).
add_executable(pl_bench ${CMAKE_CURRENT_SOURCE_DIR}/pl_bench.c)
target_include_directories(pl_bench PRIVATE ${PL_PRIVATE_INCLUDES})
target_link_libraries(pl_bench PRIVATE pl_objects m)
# The limit row: the band factor and solve alone on the model's band.
add_executable(pl_limit ${CMAKE_CURRENT_SOURCE_DIR}/pl_limit.c)
target_include_directories(pl_limit PRIVATE ${PL_PRIVATE_INCLUDES})
target_link_libraries(pl_limit PRIVATE pl_objects m)
