# A consumer of an installed flowcal: find_package(flowcal CONFIG) and pkg-config.
cmake_minimum_required(VERSION 3.25)
project(flowcal_consumer C)
find_package(flowcal 0.1 CONFIG REQUIRED)
message(STATUS "flowcal real type: ${FLOWCAL_REAL}")
add_executable(example ${EXAMPLE_SOURCE})
target_link_libraries(example PRIVATE flowcal::flowcal)
set_target_properties(example PROPERTIES C_STANDARD 99 C_EXTENSIONS OFF)
target_compile_options(example PRIVATE -Wall -Wextra -Wpedantic -Werror)
