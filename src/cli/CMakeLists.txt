# Subcommand implementations live in cmd_*.cpp (one file per subsystem's commands), built into a
# library so that tests can drive the CLI in-process; main.cpp only wires them together.
file(GLOB cli_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cmd_*.cpp)
add_library(helica_cli_lib STATIC ${cli_sources})
set(cli_deps helica_core helica_parallel helica_io CLI11::CLI11)
foreach(sub IN LISTS HELICA_SUBSYSTEMS)
  if(TARGET helica_${sub})
    list(APPEND cli_deps helica_${sub})
  endif()
endforeach()
target_link_libraries(helica_cli_lib PUBLIC ${cli_deps})
add_executable(helica main.cpp)
target_link_libraries(helica PRIVATE helica_cli_lib)
set_target_properties(helica PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
