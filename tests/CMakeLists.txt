# One cmocka program per module: tests/test_<module>.c. Each runs under ctest with
# OPENBLAS_NUM_THREADS=1 so that results do not move with the thread count.
pkg_check_modules(CMOCKA REQUIRED IMPORTED_TARGET cmocka)
file(GLOB PL_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.c)
foreach(src ${PL_TESTS})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src} ${CMAKE_CURRENT_SOURCE_DIR}/support.c)
  target_include_directories(${name} PRIVATE ${PL_PRIVATE_INCLUDES} ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(${name} PRIVATE pl_objects PkgConfig::CMOCKA)
  target_compile_definitions(${name} PRIVATE
    PL_SOURCE_DIR="${PROJECT_SOURCE_DIR}" PL_CLI="$<TARGET_FILE:piezolink>")
  add_test(NAME ${name} COMMAND ${name})
  set_tests_properties(${name} PROPERTIES ENVIRONMENT "OPENBLAS_NUM_THREADS=1" TIMEOUT 600)
endforeach()

# Interop (issue 6): Octave (+ control) and python3 + scipy read an exported .mat and check it
# against piezolink modes, bode and simulate, and run examples/octave and examples/python.
# Exit 77 (skipped, with "SKIPPED: ..." in the log) when neither tool is installed.
add_test(NAME interop COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/interop/run.sh $<TARGET_FILE:piezolink> ${PROJECT_SOURCE_DIR})
set_tests_properties(interop PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 900 ENVIRONMENT "OPENBLAS_NUM_THREADS=1")

# The C examples, built against the INSTALLED library (pkg-config and find_package) and run.
add_test(NAME examples COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/examples.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
if(PL_SANITIZE)
  set(PL_EXAMPLE_CFLAGS "-fsanitize=address,undefined -fno-sanitize-recover=all")
endif()
set_tests_properties(examples PROPERTIES TIMEOUT 300
  ENVIRONMENT "OPENBLAS_NUM_THREADS=1;PL_EXAMPLE_CFLAGS=${PL_EXAMPLE_CFLAGS}")
