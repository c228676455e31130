# Multibody dynamics on MuJoCo (Debian libmujoco-dev, no CMake package: found by hand).
find_path(MUJOCO_INCLUDE_DIR mujoco/mujoco.h REQUIRED)
find_library(MUJOCO_LIBRARY mujoco REQUIRED)
add_library(helica_mbd STATIC vehicle_spec.cpp mujoco_system.cpp vehicle_cosim.cpp vehicle_summary.cpp vehicle_plot.cpp study.cpp)
target_include_directories(helica_mbd PUBLIC ${MUJOCO_INCLUDE_DIR})
target_link_libraries(helica_mbd PUBLIC helica_dem helica_analysis helica_geometry helica_scaling ${MUJOCO_LIBRARY})
# The time-series figure script is found next to the helica binary (copied there) or in the source tree.
target_compile_definitions(helica_mbd PRIVATE HELICA_MBD_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
configure_file(plot_vehicle.py ${PROJECT_BINARY_DIR}/plot_vehicle.py COPYONLY)
