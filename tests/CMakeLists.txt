# One cmocka program per module: tests/test_<module>.c. Each runs under ctest with
# OPENBLAS_NUM_THREADS=1 so that results do not move with the thread count.
pkg_check_modules(CMOCKA REQUIRED IMPORTED_TARGET cmocka)

# ctest labels of every test here (select with ctest -L LABEL, exclude with -LE LABEL):
#   unit      calls the library directly
#   cli       runs the piezolink program
#   slow      takes more than about 10 s
#   interop   checks exported files with GNU Octave and python3-scipy (skipped without them)
#   examples  builds the C examples against the installed library and runs them
#   python    the Python package's pytest suite (tests/python) on /usr/bin/python3
# A quick run: ctest -LE slow; the library alone: ctest -L unit -LE slow. A test without an
# entry, or an entry without a test, stops the configuration.
set(PL_TEST_LABELS
  test_alloc:unit
  test_amm:unit
  test_atomic_output:unit,cli
  test_band:unit
  test_c2d:unit
  test_cli:cli
  test_cli_design:cli,slow
  test_cli_grammar:cli,slow
  test_cli_freq:cli
  test_cli_plot:cli,slow
  test_damping:unit
  test_export_reduced:unit,interop
  test_closed_loop:unit,slow
  test_config:unit
  test_controller:unit
  test_design:unit
  test_determinism:cli
  test_export:unit,cli
  test_fem:unit,cli
  test_freq:unit,cli,slow
  test_freq_threads:unit,threads
  test_freq_kernel:unit
  test_fuzz_corpus:unit
  test_grid:unit
  test_hub_motion:unit,cli
  test_limits:unit,cli
  test_modes:unit,cli
  test_numeric_errors:unit
  test_params:unit
  test_pde:unit
  test_plot:unit,cli
  test_poles:unit
  test_report_study:cli,slow
  test_reproduce:cli,slow
  test_report_control:cli,slow
  test_control_walkthrough:cli,examples
  test_design_limits:unit,cli
  test_signal:unit
  test_sim_exact:unit,slow
  test_sim_genalpha:unit
  test_sim_kernels:unit
  test_sim:unit,cli,slow
  test_threads:unit,threads
  test_sensors:unit,cli
  test_sparse:unit
  test_sweep:cli
  test_sweep_mpi:cli
  test_sweep_plot:cli
  test_sweep_threads:cli,threads
  test_state_space:unit
  test_stiffening:unit,cli
  test_system:unit
  test_zeros:unit,interop
  interop:interop,cli,slow
  interop_design:interop,cli,slow
  interop_design_cli:interop,cli,slow
  interop_freq_cli:interop,cli
  examples:examples
  python:python,slow)
set(PL_LABELED_TESTS "")
foreach(entry ${PL_TEST_LABELS})
  string(REPLACE ":" ";" parts "${entry}")
  list(GET parts 0 name)
  list(GET parts 1 labels)
  string(REPLACE "," ";" PL_LABELS_${name} "${labels}")
  list(APPEND PL_LABELED_TESTS ${name})
endforeach()
function(pl_label_test name)
  if(NOT DEFINED PL_LABELS_${name})
    message(FATAL_ERROR "tests/CMakeLists.txt: test ${name} has no entry in PL_TEST_LABELS")
  endif()
  set_tests_properties(${name} PROPERTIES LABELS "${PL_LABELS_${name}}")
endfunction()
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
  pl_label_test(${name})
endforeach()

# Interop: Octave (+ control) and python3 + scipy read an exported .mat and check it
# against piezolink modes, bode and simulate, and run examples/octave and examples/python.
# Exit 77 (skipped, with "SKIPPED: ..." in the log) when neither tool is installed.
add_test(NAME interop COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/interop/run.sh $<TARGET_FILE:piezolink> ${PROJECT_SOURCE_DIR})
set_tests_properties(interop PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 900 ENVIRONMENT "OPENBLAS_NUM_THREADS=1")

# Control design against Octave (+ control): design_dump solves the problems check_design.m poses
# on exported models; skipped (77) without Octave.
add_executable(design_dump ${CMAKE_CURRENT_SOURCE_DIR}/interop/design_dump.c)
target_link_libraries(design_dump PRIVATE pl_objects)
add_test(NAME interop_design COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/interop/run_design.sh
  $<TARGET_FILE:piezolink> $<TARGET_FILE:design_dump> ${PROJECT_SOURCE_DIR})
set_tests_properties(interop_design PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 900 ENVIRONMENT "OPENBLAS_NUM_THREADS=1")

# The commands design and reduce against Octave (+ control) on the exported models; skipped (77)
# without Octave.
add_test(NAME interop_design_cli COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/interop/run_design_cli.sh
  $<TARGET_FILE:piezolink> ${PROJECT_SOURCE_DIR})
set_tests_properties(interop_design_cli PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 900 ENVIRONMENT "OPENBLAS_NUM_THREADS=1")

# The commands poles and zeros against Octave (+ control: eig, zero) on the exported models;
# skipped (77) without Octave.
add_test(NAME interop_freq_cli COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/interop/run_freq_cli.sh
  $<TARGET_FILE:piezolink> ${PROJECT_SOURCE_DIR})
set_tests_properties(interop_freq_cli PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 900 ENVIRONMENT "OPENBLAS_NUM_THREADS=1")

# The C examples, built against the INSTALLED library (pkg-config and find_package) and run.
add_test(NAME examples COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/examples.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
if(PL_SANITIZE)
  set(PL_EXAMPLE_CFLAGS "-fsanitize=address,undefined -fno-sanitize-recover=all")
endif()
set_tests_properties(examples PROPERTIES TIMEOUT 300
  ENVIRONMENT "OPENBLAS_NUM_THREADS=1;PL_EXAMPLE_CFLAGS=${PL_EXAMPLE_CFLAGS}")

# The Python package (python/piezolink) with pytest, on the build tree's library and program;
# skipped (77) without python3-numpy and python3-pytest.
add_test(NAME python COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/python/run.sh ${PROJECT_SOURCE_DIR})
set_tests_properties(python PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 900 ENVIRONMENT
  "PIEZOLINK_LIB=$<TARGET_FILE:piezolink_shared>;PIEZOLINK_CLI=$<TARGET_FILE:piezolink>;PIEZOLINK_BUILD_DIR=${PROJECT_BINARY_DIR};PIEZOLINK_INCLUDE=${PROJECT_SOURCE_DIR}/include:${PROJECT_BINARY_DIR}/include")

pl_label_test(interop)
pl_label_test(interop_design)
pl_label_test(interop_design_cli)
pl_label_test(interop_freq_cli)
pl_label_test(python)
pl_label_test(examples)
foreach(name ${PL_LABELED_TESTS})
  if(NOT TEST ${name})
    message(FATAL_ERROR "tests/CMakeLists.txt: PL_TEST_LABELS names ${name}, which is not a test")
  endif()
endforeach()
