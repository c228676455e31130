add_library(helica_scaling STATIC law.cpp design.cpp check.cpp solve.cpp tables.cpp compare.cpp vehicle.cpp
            design_file.cpp plot.cpp)
target_link_libraries(helica_scaling PUBLIC helica_core helica_io helica_materials helica_geometry)
# The plot script is found next to the helica binary (copied here) or, failing that, in the source tree.
target_compile_definitions(helica_scaling PRIVATE HELICA_SCALING_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
# Plot scripts (the vehicle time series is drawn for src/mbd); plot_common.py is imported by both.
foreach(script IN ITEMS plot_scaling.py plot_vehicle.py plot_common.py)
  configure_file(${script} ${PROJECT_BINARY_DIR}/${script} COPYONLY)
endforeach()
