cmake_minimum_required(VERSION 3.20)
project(piezolink VERSION 0.1.0 DESCRIPTION "Dynamic models of a smart materials robot" LANGUAGES C)

set(CMAKE_C_STANDARD 17)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE RelWithDebInfo)
endif()

option(PL_WERROR "Treat warnings as errors" OFF)
option(PL_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(PL_BUILD_TESTS "Build the test suite" ON)

add_compile_options(-Wall -Wextra -Wpedantic)
if(PL_WERROR)
  add_compile_options(-Werror)
endif()
if(PL_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined -fno-sanitize-recover=all)
endif()

include(GNUInstallDirs)
find_package(PkgConfig REQUIRED)
find_package(SUNDIALS REQUIRED COMPONENTS cvode arkode nvecserial)
pkg_check_modules(LAPACKE REQUIRED IMPORTED_TARGET lapacke lapack blas)
pkg_check_modules(CJSON REQUIRED IMPORTED_TARGET libcjson)
pkg_check_modules(INIH REQUIRED IMPORTED_TARGET inih)
pkg_check_modules(MATIO REQUIRED IMPORTED_TARGET matio)

# The library: src/<layer>/, one concept per file (see README, Architecture).
file(GLOB PL_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/*/*.c)
# Private headers of the layers (core, models, control, solvers, output), for the library, CLI and tests.
set(PL_PRIVATE_INCLUDES ${PROJECT_SOURCE_DIR}/src/core ${PROJECT_SOURCE_DIR}/src/models
    ${PROJECT_SOURCE_DIR}/src/control ${PROJECT_SOURCE_DIR}/src/solvers ${PROJECT_SOURCE_DIR}/src/output)
add_library(pl_objects OBJECT ${PL_SOURCES})
target_include_directories(pl_objects PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
  PRIVATE ${PL_PRIVATE_INCLUDES})
target_compile_definitions(pl_objects PRIVATE PL_VERSION_STRING="${PROJECT_VERSION}")
target_link_libraries(pl_objects PUBLIC SUNDIALS::cvode SUNDIALS::arkode SUNDIALS::nvecserial
  PkgConfig::LAPACKE PkgConfig::CJSON PkgConfig::INIH PkgConfig::MATIO m)

add_library(piezolink_static STATIC $<TARGET_OBJECTS:pl_objects>)
add_library(piezolink_shared SHARED $<TARGET_OBJECTS:pl_objects>)
foreach(t piezolink_static piezolink_shared)
  set_target_properties(${t} PROPERTIES OUTPUT_NAME piezolink)
  target_include_directories(${t} PUBLIC
    $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_link_libraries(${t} PRIVATE SUNDIALS::cvode SUNDIALS::arkode SUNDIALS::nvecserial
    PkgConfig::LAPACKE PkgConfig::CJSON PkgConfig::INIH PkgConfig::MATIO m)
endforeach()
# SLICOT (Debian libslicot-dev; Fortran, no pkg-config file) for src/design: Riccati equations,
# staircase forms, balanced truncation. The shared libslicot brings its own gfortran runtime.
find_library(SLICOT_LIB slicot REQUIRED)
target_link_libraries(pl_objects PUBLIC ${SLICOT_LIB})
target_link_libraries(piezolink_static PRIVATE ${SLICOT_LIB})
target_link_libraries(piezolink_shared PRIVATE ${SLICOT_LIB})
set_target_properties(piezolink_shared PROPERTIES VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR})
add_library(piezolink::piezolink ALIAS piezolink_shared)

# The command-line tool: argument parsing and printing only.
file(GLOB PL_CLI_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/cli/*.c)
add_executable(piezolink ${PL_CLI_SOURCES})
target_include_directories(piezolink PRIVATE ${PROJECT_SOURCE_DIR}/cli ${PL_PRIVATE_INCLUDES})
target_compile_definitions(piezolink PRIVATE PL_VERSION_STRING="${PROJECT_VERSION}")
target_link_libraries(piezolink PRIVATE pl_objects)

if(PL_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
add_subdirectory(bench)

# Installation: library, header, pkg-config file and CMake package.
install(TARGETS piezolink_static piezolink_shared EXPORT piezolinkTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR}
  INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(TARGETS piezolink RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(FILES include/piezolink.h DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
# The .pc finds its prefix from its own location, so an installed tree can be moved.
file(RELATIVE_PATH PL_PC_TO_PREFIX ${CMAKE_INSTALL_FULL_LIBDIR}/pkgconfig ${CMAKE_INSTALL_PREFIX})
configure_file(cmake/piezolink.pc.in ${PROJECT_BINARY_DIR}/piezolink.pc @ONLY)
install(FILES ${PROJECT_BINARY_DIR}/piezolink.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)
include(CMakePackageConfigHelpers)
install(EXPORT piezolinkTargets NAMESPACE piezolink:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/piezolink)
configure_package_config_file(cmake/piezolinkConfig.cmake.in
  ${PROJECT_BINARY_DIR}/piezolinkConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/piezolink)
write_basic_package_version_file(${PROJECT_BINARY_DIR}/piezolinkConfigVersion.cmake
  COMPATIBILITY SameMajorVersion)
install(FILES ${PROJECT_BINARY_DIR}/piezolinkConfig.cmake ${PROJECT_BINARY_DIR}/piezolinkConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/piezolink)
