# libFuzzer harnesses. A project of its own, built by scripts/fuzz (make fuzz):
#   cmake -S tests/fuzz -B build-fuzz -DCMAKE_C_COMPILER=clang && cmake --build build-fuzz
# The library and the CLI helpers are compiled with coverage instrumentation and ASan + UBSan
# (-fsanitize=fuzzer-no-link,address,undefined, every UB report fatal); each harness fuzz_*.c is
# linked with libFuzzer (-fsanitize=fuzzer). Needs clang and libclang-rt-dev
# (scripts/install-deps --fuzz).
cmake_minimum_required(VERSION 3.20)
project(piezolink_fuzz LANGUAGES C)

if(NOT CMAKE_C_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "the fuzz harnesses need clang (libFuzzer): -DCMAKE_C_COMPILER=clang")
endif()
set(CMAKE_C_STANDARD 17)
set(CMAKE_C_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()
get_filename_component(PL_ROOT ${CMAKE_CURRENT_SOURCE_DIR}/../.. ABSOLUTE)

set(PL_FUZZ_SAN -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
add_compile_options(-Wall -Wextra -Wpedantic -Werror ${PL_FUZZ_SAN} -fsanitize=fuzzer-no-link)
add_compile_options(-include ${CMAKE_CURRENT_SOURCE_DIR}/clang_compat.h)
add_link_options(${PL_FUZZ_SAN})

find_package(PkgConfig REQUIRED)
find_package(SUNDIALS REQUIRED COMPONENTS cvode nvecserial)
find_package(Threads REQUIRED)
# SLICOT (Debian libslicot-dev) for src/design, which the CLI helpers' library calls reach
find_library(SLICOT_LIB slicot REQUIRED)
pkg_check_modules(LAPACKE REQUIRED IMPORTED_TARGET lapacke lapack blas)
pkg_check_modules(CJSON REQUIRED IMPORTED_TARGET libcjson)
pkg_check_modules(INIH REQUIRED IMPORTED_TARGET inih)
pkg_check_modules(MATIO REQUIRED IMPORTED_TARGET matio)

# the version macros of piezolink.h, from the version of the main project
file(STRINGS ${PL_ROOT}/CMakeLists.txt PL_PROJECT_LINE REGEX "^project\\(piezolink VERSION ")
string(REGEX MATCH "VERSION ([0-9]+)\\.([0-9]+)\\.([0-9]+)" PL_MATCH "${PL_PROJECT_LINE}")
set(PROJECT_VERSION_MAJOR ${CMAKE_MATCH_1})
set(PROJECT_VERSION_MINOR ${CMAKE_MATCH_2})
set(PROJECT_VERSION_PATCH ${CMAKE_MATCH_3})
configure_file(${PL_ROOT}/cmake/piezolink_version.h.in ${CMAKE_CURRENT_BINARY_DIR}/include/piezolink_version.h @ONLY)

file(GLOB PL_SOURCES CONFIGURE_DEPENDS ${PL_ROOT}/src/*/*.c)
add_library(pl_fuzz_lib STATIC ${PL_SOURCES} ${PL_ROOT}/cli/common.c ${PL_ROOT}/cli/assign.c
  ${PL_ROOT}/cli/sweep_sets.c)
target_include_directories(pl_fuzz_lib PUBLIC ${PL_ROOT}/include ${CMAKE_CURRENT_BINARY_DIR}/include ${PL_ROOT}/src/core
  ${PL_ROOT}/src/models ${PL_ROOT}/src/control ${PL_ROOT}/src/solvers ${PL_ROOT}/src/output ${PL_ROOT}/cli)
target_compile_definitions(pl_fuzz_lib PRIVATE PL_VERSION_STRING="fuzz")
target_link_libraries(pl_fuzz_lib PUBLIC SUNDIALS::cvode SUNDIALS::nvecserial
  PkgConfig::LAPACKE PkgConfig::CJSON PkgConfig::INIH PkgConfig::MATIO ${SLICOT_LIB} m Threads::Threads)

file(GLOB PL_HARNESSES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_*.c)
foreach(src ${PL_HARNESSES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE pl_fuzz_lib)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
endforeach()
