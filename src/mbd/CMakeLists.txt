# Multibody dynamics on MuJoCo (Debian libmujoco-dev, no CMake package: found by hand).
find_path(MUJOCO_INCLUDE_DIR mujoco/mujoco.h REQUIRED)
find_library(MUJOCO_LIBRARY mujoco REQUIRED)
add_library(helica_mbd STATIC vehicle_spec.cpp mujoco_system.cpp vehicle_cosim.cpp vehicle_summary.cpp vehicle_plot.cpp study.cpp
            rft_beside.cpp)
target_include_directories(helica_mbd PUBLIC ${MUJOCO_INCLUDE_DIR})
target_link_libraries(helica_mbd PUBLIC helica_dem helica_analysis helica_geometry helica_scaling helica_rft ${MUJOCO_LIBRARY})
