cmake_minimum_required(VERSION 3.20)
project(piezolink VERSION 0.1.0 DESCRIPTION "Dynamic models of a smart materials robot" LANGUAGES C)

# Built alone or as a subproject (add_subdirectory): the variables below are directory-scoped,
# the compile options live on the targets, so a parent project's settings are left alone.
if(CMAKE_SOURCE_DIR STREQUAL PROJECT_SOURCE_DIR)
  set(PL_TOP_LEVEL ON)
else()
  set(PL_TOP_LEVEL OFF)
endif()
set(CMAKE_C_STANDARD 17)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(PL_TOP_LEVEL AND NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()

option(PL_WERROR "Treat warnings as errors" OFF)
option(PL_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(PL_TSAN "Build with ThreadSanitizer (for the tests labelled threads)" OFF)
option(PL_BUILD_TESTS "Build the test suite" ${PL_TOP_LEVEL})
option(PL_BUILD_BENCH "Build the benchmark program" ${PL_TOP_LEVEL})
option(PL_INSTALL "Install the library, header, CLI and package files" ${PL_TOP_LEVEL})

# ABI version of libpiezolink.so: the major version, or major.minor while it is 0 (every 0.x
# release may change the ABI).
if(PROJECT_VERSION_MAJOR EQUAL 0)
  set(PL_SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR})
else()
  set(PL_SOVERSION ${PROJECT_VERSION_MAJOR})
endif()

# Warnings, -Werror and the sanitizers, for every target of this project (never exported).
add_library(pl_flags INTERFACE)
target_compile_options(pl_flags INTERFACE
  $<$<C_COMPILER_ID:GNU,Clang,AppleClang>:-Wall -Wextra -Wpedantic>
  $<$<BOOL:${PL_WERROR}>:-Werror>)
if(PL_SANITIZE)
  target_compile_options(pl_flags INTERFACE
    -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
  target_link_options(pl_flags INTERFACE -fsanitize=address,undefined -fno-sanitize-recover=all)
endif()
if(PL_TSAN)
  if(PL_SANITIZE)
    message(FATAL_ERROR "PL_TSAN and PL_SANITIZE cannot be combined (ThreadSanitizer excludes ASan)")
  endif()
  target_compile_options(pl_flags INTERFACE -fsanitize=thread -fno-omit-frame-pointer)
  target_link_options(pl_flags INTERFACE -fsanitize=thread)
endif()

include(GNUInstallDirs)
find_package(PkgConfig REQUIRED)
find_package(SUNDIALS 6.4...<7 QUIET COMPONENTS cvode arkode nvecserial)
if(NOT SUNDIALS_FOUND)
  if(SUNDIALS_CONSIDERED_VERSIONS)
    message(FATAL_ERROR "piezolink needs SUNDIALS 6.4 to 6.x (the 6.x API of CVODE and ARKODE); "
      "found only version ${SUNDIALS_CONSIDERED_VERSIONS} (${SUNDIALS_CONSIDERED_CONFIGS}). "
      "Install Debian's libsundials-dev 6.4 (scripts/install-deps) or set SUNDIALS_DIR to a 6.x "
      "installation.")
  else()
    message(FATAL_ERROR "piezolink needs SUNDIALS 6.4 to 6.x with cvode, arkode and nvecserial, "
      "not found: install Debian's libsundials-dev (scripts/install-deps) or set SUNDIALS_DIR.")
  endif()
endif()
pkg_check_modules(LAPACKE REQUIRED IMPORTED_TARGET lapacke lapack blas)
pkg_check_modules(CJSON REQUIRED IMPORTED_TARGET libcjson)
pkg_check_modules(INIH REQUIRED IMPORTED_TARGET inih)
pkg_check_modules(MATIO REQUIRED IMPORTED_TARGET matio)
# SLICOT (Debian libslicot-dev; Fortran, no pkg-config file) for src/design: Riccati equations,
# staircase forms, balanced truncation. The shared libslicot brings its own gfortran runtime.
find_library(SLICOT_LIB slicot)
if(NOT SLICOT_LIB)
  message(FATAL_ERROR "piezolink needs SLICOT (Debian libslicot-dev: scripts/install-deps)")
endif()
# POSIX threads for the frequency responses spread over threads (pl_freqresp_threads).
find_package(Threads REQUIRED)
set(PL_DEPENDENCIES SUNDIALS::cvode SUNDIALS::arkode SUNDIALS::nvecserial
  PkgConfig::LAPACKE PkgConfig::CJSON PkgConfig::INIH PkgConfig::MATIO ${SLICOT_LIB} m Threads::Threads)

# The version macros of the header (piezolink.h includes piezolink_version.h).
configure_file(cmake/piezolink_version.h.in ${PROJECT_BINARY_DIR}/include/piezolink_version.h @ONLY)
set(PL_PUBLIC_INCLUDES $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
  $<BUILD_INTERFACE:${PROJECT_BINARY_DIR}/include>)

# The library: src/<layer>/, one concept per file (docs/architecture.md). Compiled once, with
# only the PL_API functions of include/piezolink.h visible outside the shared library.
file(GLOB PL_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/*/*.c)
# Private headers of the layers (core, models, control, solvers, output), for the library and
# the tests (which link the objects, not the shared library).
set(PL_PRIVATE_INCLUDES ${PROJECT_SOURCE_DIR}/src/core ${PROJECT_SOURCE_DIR}/src/models
    ${PROJECT_SOURCE_DIR}/src/control ${PROJECT_SOURCE_DIR}/src/solvers ${PROJECT_SOURCE_DIR}/src/output)
add_library(pl_objects OBJECT ${PL_SOURCES})
target_include_directories(pl_objects PUBLIC ${PL_PUBLIC_INCLUDES} PRIVATE ${PL_PRIVATE_INCLUDES})
set_target_properties(pl_objects PROPERTIES C_VISIBILITY_PRESET hidden)
target_link_libraries(pl_objects PUBLIC ${PL_DEPENDENCIES} pl_flags)

add_library(piezolink_static STATIC $<TARGET_OBJECTS:pl_objects>)
add_library(piezolink_shared SHARED $<TARGET_OBJECTS:pl_objects>)
foreach(t piezolink_static piezolink_shared)
  set_target_properties(${t} PROPERTIES OUTPUT_NAME piezolink)
  target_include_directories(${t} PUBLIC ${PL_PUBLIC_INCLUDES}
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_link_libraries(${t} PRIVATE ${PL_DEPENDENCIES} $<BUILD_INTERFACE:pl_flags>)
endforeach()
set_target_properties(piezolink_shared PROPERTIES VERSION ${PROJECT_VERSION} SOVERSION ${PL_SOVERSION})
add_library(piezolink::piezolink ALIAS piezolink_shared)

# The command-line tool: argument parsing and printing only, on the public header and the
# exported functions of the shared library. Installed beside it in bin/, it finds it in
# ../lib (RPATH relative to its own location); the build-tree binary finds the build tree's.
file(GLOB PL_CLI_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/cli/*.c)
# MPI (optional): piezolink sweep spreads its sets over the ranks of mpirun (cli/sweep_mpi.c).
option(PL_MPI "Build piezolink sweep with MPI when CMake finds it" ON)
list(FILTER PL_CLI_SOURCES EXCLUDE REGEX "/sweep_mpi\\.c$")
if(PL_MPI)
  find_package(MPI COMPONENTS C)
endif()
if(MPI_C_FOUND)
  list(APPEND PL_CLI_SOURCES ${PROJECT_SOURCE_DIR}/cli/sweep_mpi.c)
  message(STATUS "piezolink sweep: MPI ${MPI_C_VERSION} (mpirun: ${MPIEXEC_EXECUTABLE})")
else()
  message(STATUS "piezolink sweep: without MPI (libopenmpi-dev not found, or -DPL_MPI=OFF)")
endif()
add_executable(piezolink ${PL_CLI_SOURCES})
target_include_directories(piezolink PRIVATE ${PROJECT_SOURCE_DIR}/cli)
# matio: design and reduce write MAT files of their own (controllers, reduced models).
find_package(Threads REQUIRED) # the worker threads of piezolink sweep
target_link_libraries(piezolink PRIVATE piezolink_shared PkgConfig::CJSON PkgConfig::MATIO m pl_flags
  Threads::Threads)
if(MPI_C_FOUND)
  target_link_libraries(piezolink PRIVATE MPI::MPI_C)
  target_compile_definitions(piezolink PRIVATE PL_HAVE_MPI)
endif()
set_target_properties(piezolink PROPERTIES INSTALL_RPATH "$ORIGIN/../${CMAKE_INSTALL_LIBDIR}")

if(PL_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
  # The exported ABI: the shared library's dynamic symbols are exactly the header's functions.
  add_test(NAME abi COMMAND sh ${PROJECT_SOURCE_DIR}/tests/abi.sh $<TARGET_FILE:piezolink_shared>
    ${PROJECT_SOURCE_DIR}/include ${PROJECT_BINARY_DIR}/include ${CMAKE_C_COMPILER})
  set_tests_properties(abi PROPERTIES LABELS unit TIMEOUT 60)
endif()
if(PL_BUILD_BENCH)
  add_subdirectory(bench)
endif()

if(PL_INSTALL)
  # Installation: library, headers, CLI, pkg-config file and CMake package. Every path is
  # relative to the prefix, so `cmake --install BUILD --prefix DIR` (make install PREFIX=DIR)
  # installs a working tree into any DIR.
  install(TARGETS piezolink_static piezolink_shared EXPORT piezolinkTargets
    ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
    LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
    RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR}
    INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
  install(TARGETS piezolink RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  install(FILES include/piezolink.h ${PROJECT_BINARY_DIR}/include/piezolink_version.h
    DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
  # The .pc finds its prefix from its own location, so an installed tree can be moved.
  file(RELATIVE_PATH PL_PC_TO_PREFIX ${CMAKE_INSTALL_FULL_LIBDIR}/pkgconfig ${CMAKE_INSTALL_PREFIX})
  configure_file(cmake/piezolink.pc.in ${PROJECT_BINARY_DIR}/piezolink.pc @ONLY)
  install(FILES ${PROJECT_BINARY_DIR}/piezolink.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)
  include(CMakePackageConfigHelpers)
  install(EXPORT piezolinkTargets NAMESPACE piezolink:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/piezolink)
  configure_package_config_file(cmake/piezolinkConfig.cmake.in
    ${PROJECT_BINARY_DIR}/piezolinkConfig.cmake
    INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/piezolink)
  if(PROJECT_VERSION_MAJOR EQUAL 0)
    set(PL_COMPATIBILITY SameMinorVersion) # as the SOVERSION
  else()
    set(PL_COMPATIBILITY SameMajorVersion)
  endif()
  write_basic_package_version_file(${PROJECT_BINARY_DIR}/piezolinkConfigVersion.cmake
    COMPATIBILITY ${PL_COMPATIBILITY})
  install(FILES ${PROJECT_BINARY_DIR}/piezolinkConfig.cmake ${PROJECT_BINARY_DIR}/piezolinkConfigVersion.cmake
    DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/piezolink)
  # The Python package (pure Python, python/piezolink) into lib/python3.X/dist-packages, where
  # Debian's /usr/bin/python3 looks under /usr and /usr/local; it finds the library in the
  # prefix's lib folder from its own location.
  execute_process(COMMAND /usr/bin/python3 -c "import sys; print('%d.%d' % sys.version_info[:2])"
    OUTPUT_VARIABLE PL_PYTHON_VERSION OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
  if(NOT PL_PYTHON_VERSION)
    set(PL_PYTHON_VERSION 3)
  endif()
  set(PL_PYTHON_INSTALL_DIR lib/python${PL_PYTHON_VERSION}/dist-packages CACHE STRING
    "Folder (relative to the prefix) of the installed Python package")
  install(DIRECTORY python/piezolink DESTINATION ${PL_PYTHON_INSTALL_DIR}
    FILES_MATCHING PATTERN "*.py" PATTERN "__pycache__" EXCLUDE)
endif()
