# SPDX-License-Identifier: BSD-3-Clause
cmake_minimum_required(VERSION 3.25)
# The version is flowcal.h's (FLOWCAL_VERSION_MAJOR/MINOR/PATCH): one place to bump.
file(STRINGS ${CMAKE_CURRENT_SOURCE_DIR}/include/flowcal.h _flowcal_version_lines
     REGEX "^#define FLOWCAL_VERSION_(MAJOR|MINOR|PATCH) +[0-9]+")
foreach(_line IN LISTS _flowcal_version_lines)
  string(REGEX MATCH "(MAJOR|MINOR|PATCH) +([0-9]+)" _ "${_line}")
  set(_flowcal_version_${CMAKE_MATCH_1} ${CMAKE_MATCH_2})
endforeach()
if(NOT DEFINED _flowcal_version_MAJOR OR NOT DEFINED _flowcal_version_MINOR OR
   NOT DEFINED _flowcal_version_PATCH)
  message(FATAL_ERROR "include/flowcal.h: no FLOWCAL_VERSION_MAJOR/MINOR/PATCH")
endif()
project(flowcal
        VERSION ${_flowcal_version_MAJOR}.${_flowcal_version_MINOR}.${_flowcal_version_PATCH}
        LANGUAGES C
        DESCRIPTION "Camera self-calibration, ego-motion and structure from optical flow")

set(FLOWCAL_REAL "double" CACHE STRING "The real type: float or double")
set_property(CACHE FLOWCAL_REAL PROPERTY STRINGS float double)
if(NOT FLOWCAL_REAL MATCHES "^(float|double)$")
  message(FATAL_ERROR "FLOWCAL_REAL must be float or double, not '${FLOWCAL_REAL}'")
endif()
include(GNUInstallDirs)
option(FLOWCAL_WERROR "Treat warnings as errors" ON)
set(FLOWCAL_EIGENSOLVER "jacobi" CACHE STRING "9x9 eigen-solver: jacobi (portable) or lapacke (hosted)")
set_property(CACHE FLOWCAL_EIGENSOLVER PROPERTY STRINGS jacobi lapacke)
if(NOT FLOWCAL_EIGENSOLVER MATCHES "^(jacobi|lapacke)$")
  message(FATAL_ERROR "FLOWCAL_EIGENSOLVER must be jacobi or lapacke")
endif()
option(FLOWCAL_BUILD_TOOLS "Build the flowcal command-line program" ${PROJECT_IS_TOP_LEVEL})
# What the library carries (include/flowcal_config.h's FLOWCAL_WITH_*): a header of
# #defines included first, e.g. configs/flowcal_egomotion.h; empty: every feature.
set(FLOWCAL_CONFIG_FILE "" CACHE FILEPATH
    "A configuration header (configs/*.h) of FLOWCAL_WITH_* settings; empty: everything")
if(FLOWCAL_CONFIG_FILE AND NOT EXISTS "${FLOWCAL_CONFIG_FILE}")
  message(FATAL_ERROR "FLOWCAL_CONFIG_FILE: ${FLOWCAL_CONFIG_FILE} does not exist")
endif()
if(FLOWCAL_CONFIG_FILE AND FLOWCAL_BUILD_TOOLS)
  message(STATUS "flowcal: the command-line program needs every feature; not built with "
                 "FLOWCAL_CONFIG_FILE")
  set(FLOWCAL_BUILD_TOOLS OFF)
endif()

# Strict C99 with the warnings of STYLE.md, for gcc and clang.
set(FLOWCAL_C_WARNINGS -Wall -Wextra -Wpedantic -Wconversion -Wshadow -Wdouble-promotion)
if(FLOWCAL_WERROR)
  list(APPEND FLOWCAL_C_WARNINGS -Werror)
endif()

set(FLOWCAL_SOURCES
  src/pair.c
  src/stats.c
  src/rolling_shutter.c
  src/normalize.c
  src/normal_matrix.c
  src/jacobi.c
  src/constraint.c
  src/cubic.c
  src/essential.c
  src/foe.c
  src/seven_point.c
  src/egomotion.c
  src/lmeds.c
  src/irls.c
  src/calibrate.c
  src/seed.c
  src/param.c
  src/uncertainty.c
  src/focal_doubt.c
  src/refine.c
  src/starts.c
  src/model.c
  src/fusion.c
  src/tracks.c
  src/stream.c
  src/reconstruct.c
  src/options.c
  src/solve.c
  src/eigen_lapacke.c)

# flowcal_library(NAME TYPE): the library from FLOWCAL_SOURCES with its usage
# requirements (real type, backend, headers, libm), as TYPE (STATIC or SHARED).
string(TOUPPER "${FLOWCAL_REAL}" _real_uc)
function(flowcal_library name type)
  add_library(${name} ${type} ${FLOWCAL_SOURCES})
  target_compile_definitions(${name} PUBLIC FLOWCAL_REAL_${_real_uc}=1)
  target_include_directories(${name}
    PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
           $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
    PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
  set_target_properties(${name} PROPERTIES
    C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF
    OUTPUT_NAME flowcal-${FLOWCAL_REAL})
  if(CMAKE_C_COMPILER_ID MATCHES "GNU|Clang")
    target_compile_options(${name} PRIVATE ${FLOWCAL_C_WARNINGS})
  endif()
  if(FLOWCAL_EIGENSOLVER STREQUAL "lapacke")
    # PUBLIC: FLOWCAL_WORKSPACE_SIZE counts the eigen-solver's arrays, so a program must
    # see the backend the library was built with (as it sees the real type).
    target_compile_definitions(${name} PUBLIC FLOWCAL_USE_LAPACKE=1)
    target_include_directories(${name} PRIVATE ${FLOWCAL_LAPACKE_INCLUDE})
    target_link_libraries(${name} PUBLIC ${FLOWCAL_LAPACKE_LIB})
  endif()
  if(FLOWCAL_LIBM)
    target_link_libraries(${name} PUBLIC ${FLOWCAL_LIBM})
  endif()
  if(FLOWCAL_CONFIG_FILE)
    # PUBLIC: a program sees the features the library has (the installed
    # flowcal_config.h holds the settings themselves)
    target_compile_definitions(${name} PUBLIC
      "$<BUILD_INTERFACE:FLOWCAL_CONFIG_FILE=\"${FLOWCAL_CONFIG_FILE}\">")
  endif()
endfunction()

if(FLOWCAL_EIGENSOLVER STREQUAL "lapacke")
  find_path(FLOWCAL_LAPACKE_INCLUDE lapacke.h)
  find_library(FLOWCAL_LAPACKE_LIB lapacke)
  if(NOT FLOWCAL_LAPACKE_INCLUDE OR NOT FLOWCAL_LAPACKE_LIB)
    message(FATAL_ERROR "FLOWCAL_EIGENSOLVER=lapacke: apt-get install liblapacke-dev")
  endif()
endif()
find_library(FLOWCAL_LIBM m)

# Static unless BUILD_SHARED_LIBS (CMake's own switch) asks for a shared library.
if(BUILD_SHARED_LIBS)
  set(FLOWCAL_LIBRARY_TYPE SHARED)
else()
  set(FLOWCAL_LIBRARY_TYPE STATIC)
endif()
flowcal_library(flowcal ${FLOWCAL_LIBRARY_TYPE})
add_library(flowcal::flowcal ALIAS flowcal)
set_target_properties(flowcal PROPERTIES EXPORT_NAME flowcal)
if(FLOWCAL_LIBRARY_TYPE STREQUAL "SHARED")
  # The ABI is kept within a minor version, as the package's version file says
  # (SameMinorVersion): libflowcal-double.so.0.1 for 0.1.x.
  set_target_properties(flowcal PROPERTIES
    VERSION ${PROJECT_VERSION}
    SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR})
  # Only the API of flowcal.h is exported: the stages' flowcal_ functions are global
  # between the objects but local to the shared library, by a version script made
  # from the header's prototypes (comments removed first: they name functions too).
  file(READ ${CMAKE_CURRENT_SOURCE_DIR}/include/flowcal.h _flowcal_h)
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS include/flowcal.h)
  string(REGEX REPLACE "/\\*([^*]|\\*+[^*/])*\\*+/" "" _flowcal_h "${_flowcal_h}")
  string(REGEX MATCHALL "flowcal_[a-z0-9_]+[ \t\n]*\\(" _flowcal_api "${_flowcal_h}")
  string(REGEX REPLACE "[ \t\n]*\\(" "" _flowcal_api "${_flowcal_api}")
  list(REMOVE_DUPLICATES _flowcal_api)
  list(JOIN _flowcal_api ";\n    " _flowcal_api)
  set(_flowcal_map ${CMAKE_CURRENT_BINARY_DIR}/flowcal.map)
  file(CONFIGURE OUTPUT ${_flowcal_map}
       CONTENT "{\n  global:\n    ${_flowcal_api};\n  local:\n    *;\n};\n")
  include(CheckLinkerFlag)
  check_linker_flag(C "LINKER:--version-script=${_flowcal_map}" FLOWCAL_HAVE_VERSION_SCRIPT)
  if(FLOWCAL_HAVE_VERSION_SCRIPT)
    target_link_options(flowcal PRIVATE "LINKER:--version-script=${_flowcal_map}")
    set_property(TARGET flowcal APPEND PROPERTY LINK_DEPENDS ${_flowcal_map})
  else()
    message(WARNING "flowcal: the linker takes no --version-script: the shared library "
                    "exports the internal flowcal_ functions too")
  endif()
endif()
# The tests call the stages' internal functions, which a shared library does not
# export: with BUILD_SHARED_LIBS they link a static twin built from the same sources
# (never installed); a static flowcal is linked by the tests as it is installed.
if(FLOWCAL_LIBRARY_TYPE STREQUAL "SHARED")
  flowcal_library(flowcal_static STATIC)
  set_target_properties(flowcal_static PROPERTIES OUTPUT_NAME flowcal-${FLOWCAL_REAL}-static
                        EXCLUDE_FROM_ALL ON)
  set(FLOWCAL_INTERNAL_LIBRARY flowcal_static)
else()
  set(FLOWCAL_INTERNAL_LIBRARY flowcal)
endif()
# The installed flowcal_config.h says which backend this is by its default, for the
# pkg-config users, whose flags do not carry the definition.
file(READ ${CMAKE_CURRENT_SOURCE_DIR}/include/flowcal_config.h _flowcal_config_h)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS include/flowcal_config.h)
if(FLOWCAL_EIGENSOLVER STREQUAL "lapacke")
  string(REPLACE "#define FLOWCAL_USE_LAPACKE 0" "#define FLOWCAL_USE_LAPACKE 1"
         _flowcal_config_h "${_flowcal_config_h}")
  if(NOT _flowcal_config_h MATCHES "#define FLOWCAL_USE_LAPACKE 1")
    message(FATAL_ERROR "include/flowcal_config.h: no default of FLOWCAL_USE_LAPACKE to set")
  endif()
endif()
if(FLOWCAL_CONFIG_FILE)
  file(READ "${FLOWCAL_CONFIG_FILE}" _flowcal_features)
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS "${FLOWCAL_CONFIG_FILE}")
  string(REPLACE "#define FLOWCAL_CONFIG_H\n"
         "#define FLOWCAL_CONFIG_H\n\n/* the configuration this library was built with */\n${_flowcal_features}\n"
         _flowcal_config_h "${_flowcal_config_h}")
endif()
file(CONFIGURE OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/install/flowcal_config.h
     CONTENT "${_flowcal_config_h}" @ONLY)

if(FLOWCAL_BUILD_TOOLS)
  add_subdirectory(tools)
endif()

# The drop-in pair (README, "Drop into a firmware build"): `cmake --build B --target
# amalgamation` writes flowcal.c and flowcal.h to B/amalgamation.
if(PROJECT_IS_TOP_LEVEL)
  find_package(Python3 COMPONENTS Interpreter QUIET)
  if(Python3_Interpreter_FOUND)
    add_custom_target(amalgamation
      COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/tools/amalgamate.py
              ${CMAKE_CURRENT_BINARY_DIR}/amalgamation
      VERBATIM)
  endif()
endif()

# ---- tests: CMocka, optional unless asked for --------------------------------------
# FLOWCAL_BUILD_TESTS=ON/OFF decides (also as a subproject). Else, top level only:
# BUILD_TESTING=ON/OFF from the command line decides; unset, the tests are built when
# CMocka is found and skipped with one message when not, so the library and the
# command-line program need only a C compiler and CMake. A subproject
# (add_subdirectory, FetchContent) builds no tests unless FLOWCAL_BUILD_TESTS=ON: the
# parent's BUILD_TESTING is about the parent's tests. Asked for and no CMocka: an error.
if(DEFINED FLOWCAL_BUILD_TESTS)
  set(_flowcal_tests_var FLOWCAL_BUILD_TESTS)
  set(_flowcal_tests_why "FLOWCAL_BUILD_TESTS=${FLOWCAL_BUILD_TESTS}")
  set(_flowcal_tests ${FLOWCAL_BUILD_TESTS})
elseif(PROJECT_IS_TOP_LEVEL AND DEFINED BUILD_TESTING)
  set(_flowcal_tests_var BUILD_TESTING)
  set(_flowcal_tests_why "BUILD_TESTING=${BUILD_TESTING}")
  set(_flowcal_tests ${BUILD_TESTING})
elseif(PROJECT_IS_TOP_LEVEL)
  set(_flowcal_tests_why "")
  set(_flowcal_tests AUTO)
else()
  set(_flowcal_tests OFF)
endif()
if(_flowcal_tests)
  # The installed package's config first (Debian's libcmocka-dev has one), then the bare
  # header and library; -DCMAKE_DISABLE_FIND_PACKAGE_cmocka=ON hides both.
  find_package(cmocka CONFIG QUIET)
  if(TARGET cmocka::cmocka)
    set(FLOWCAL_CMOCKA cmocka::cmocka)
  elseif(cmocka_FOUND AND CMOCKA_INCLUDE_DIR AND CMOCKA_LIBRARY)
    set(FLOWCAL_CMOCKA_INCLUDE ${CMOCKA_INCLUDE_DIR})
    set(FLOWCAL_CMOCKA ${CMOCKA_LIBRARY})
  elseif(NOT CMAKE_DISABLE_FIND_PACKAGE_cmocka)
    find_path(FLOWCAL_CMOCKA_INCLUDE_DIR cmocka.h)
    find_library(FLOWCAL_CMOCKA_LIBRARY cmocka)
    if(FLOWCAL_CMOCKA_INCLUDE_DIR AND FLOWCAL_CMOCKA_LIBRARY)
      set(FLOWCAL_CMOCKA_INCLUDE ${FLOWCAL_CMOCKA_INCLUDE_DIR})
      set(FLOWCAL_CMOCKA ${FLOWCAL_CMOCKA_LIBRARY})
    endif()
  endif()
  if(NOT FLOWCAL_CMOCKA)
    if(_flowcal_tests STREQUAL "AUTO")
      message(STATUS "flowcal: tests skipped, CMocka not found "
                     "(apt-get install libcmocka-dev, then configure again to build them)")
      set(_flowcal_tests OFF)
    else()
      message(FATAL_ERROR "flowcal: tests asked for (${_flowcal_tests_why}) but CMocka "
                          "not found: apt-get install libcmocka-dev, or configure with "
                          "-D${_flowcal_tests_var}=OFF")
    endif()
  endif()
endif()
if(_flowcal_tests)
  include(CTest)
  enable_testing() # also when BUILD_TESTING=OFF was overridden by FLOWCAL_BUILD_TESTS=ON
  add_subdirectory(tests)
endif()

# ---- install: find_package(flowcal CONFIG) and pkg-config ------------------------
include(CMakePackageConfigHelpers)
install(TARGETS flowcal EXPORT flowcal-targets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
        RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(FILES include/flowcal.h ${CMAKE_CURRENT_BINARY_DIR}/install/flowcal_config.h
        DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT flowcal-targets NAMESPACE flowcal::
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/flowcal)
configure_package_config_file(cmake/flowcal-config.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/flowcal-config.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/flowcal)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/flowcal-config-version.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/flowcal-config.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/flowcal-config-version.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/flowcal)
# Relocatable: the prefix is found from where the .pc file lies.
file(RELATIVE_PATH FLOWCAL_PC_TO_PREFIX "/p/${CMAKE_INSTALL_LIBDIR}/pkgconfig" "/p")
# What the library itself links: on the Libs line for the static library, since
# `pkg-config --libs` without --static must link a program; private for the shared
# one, which records them itself (DT_NEEDED).
set(_flowcal_pc_deps "")
if(FLOWCAL_EIGENSOLVER STREQUAL "lapacke")
  string(APPEND _flowcal_pc_deps " -llapacke")
endif()
if(FLOWCAL_LIBM)
  string(APPEND _flowcal_pc_deps " -lm")
endif()
if(FLOWCAL_LIBRARY_TYPE STREQUAL "SHARED")
  set(FLOWCAL_PC_LIBS "")
  set(FLOWCAL_PC_LIBS_PRIVATE "${_flowcal_pc_deps}")
else()
  set(FLOWCAL_PC_LIBS "${_flowcal_pc_deps}")
  set(FLOWCAL_PC_LIBS_PRIVATE "")
endif()
configure_file(cmake/flowcal.pc.in ${CMAKE_CURRENT_BINARY_DIR}/flowcal.pc @ONLY)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/flowcal.pc
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)
