# One cmocka program per module: tests/test_<module>.c. Each runs under ctest with
# OPENBLAS_NUM_THREADS=1 so that results do not move with the thread count.
pkg_check_modules(CMOCKA REQUIRED IMPORTED_TARGET cmocka)
file(GLOB PL_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.c)
foreach(src ${PL_TESTS})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src} ${CMAKE_CURRENT_SOURCE_DIR}/support.c)
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/src ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(${name} PRIVATE pl_objects PkgConfig::CMOCKA)
  target_compile_definitions(${name} PRIVATE
    PL_SOURCE_DIR="${PROJECT_SOURCE_DIR}" PL_CLI="$<TARGET_FILE:piezolink>")
  add_test(NAME ${name} COMMAND ${name})
  set_tests_properties(${name} PROPERTIES ENVIRONMENT "OPENBLAS_NUM_THREADS=1" TIMEOUT 600)
endforeach()
