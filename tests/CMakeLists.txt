find_path(CMOCKA_INCLUDE_DIR cmocka.h)
find_library(CMOCKA_LIBRARY cmocka)
if(NOT CMOCKA_INCLUDE_DIR OR NOT CMOCKA_LIBRARY)
  message(FATAL_ERROR "CMocka not found: apt-get install libcmocka-dev (or -DBUILD_TESTING=OFF)")
endif()

add_library(flowcal_testlib STATIC scene.c truth.c crb.c)
target_link_libraries(flowcal_testlib PUBLIC flowcal::flowcal)
target_include_directories(flowcal_testlib PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}
  ${CMOCKA_INCLUDE_DIR} ${PROJECT_SOURCE_DIR}/src)
set_target_properties(flowcal_testlib PROPERTIES C_STANDARD 99 C_EXTENSIONS OFF)

function(flowcal_test name)
  add_executable(${name} ${name}.c)
  target_link_libraries(${name} PRIVATE flowcal_testlib ${CMOCKA_LIBRARY})
  set_target_properties(${name} PROPERTIES C_STANDARD 99 C_EXTENSIONS OFF)
  # Tests may use double freely; they still get the strict warnings otherwise.
  target_compile_options(${name} PRIVATE -Wall -Wextra -Wpedantic -Wshadow -Werror)
  add_test(NAME ${name} COMMAND ${name})
  set_tests_properties(${name} PROPERTIES LABELS "unit")
endfunction()

flowcal_test(test_stages)
flowcal_test(test_pipeline)
flowcal_test(test_badinput)
flowcal_test(test_accuracy)
flowcal_test(test_degenerate)
flowcal_test(test_catalogue)
flowcal_test(test_edges)
flowcal_test(test_refine)
flowcal_test(test_coverage_api)
flowcal_test(test_coverage_stages)

# The Eigen oracle (tests/oracle/, C++17, header-only Eigen): built when Eigen is found.
option(FLOWCAL_ORACLE "Build the Eigen oracle harness" ON)
if(FLOWCAL_ORACLE AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/oracle/CMakeLists.txt)
  add_subdirectory(oracle)
endif()

# nm: no allocator, no .data/.bss, only flowcal_ exports.
if(CMAKE_NM)
  add_test(NAME symbols COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/check_symbols.sh
           ${CMAKE_NM} $<TARGET_FILE:flowcal>)
  set_tests_properties(symbols PROPERTIES LABELS "unit")
endif()

# The command-line program: exit codes, the JSON line, CSV errors with line numbers.
if(TARGET flowcal_cli)
  add_test(NAME cli COMMAND sh ${PROJECT_SOURCE_DIR}/tools/cli_test.sh $<TARGET_FILE:flowcal_cli>)
  set_tests_properties(cli PROPERTIES LABELS "unit")
endif()
