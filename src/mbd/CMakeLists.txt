# Multibody dynamics on MuJoCo (Debian libmujoco-dev, no CMake package: found by hand).
find_path(MUJOCO_INCLUDE_DIR mujoco/mujoco.h REQUIRED)
find_library(MUJOCO_LIBRARY mujoco REQUIRED)
add_library(helica_mbd STATIC vehicle_spec.cpp mujoco_system.cpp vehicle_cosim.cpp)
target_include_directories(helica_mbd PUBLIC ${MUJOCO_INCLUDE_DIR})
target_link_libraries(helica_mbd PUBLIC helica_dem helica_geometry ${MUJOCO_LIBRARY})
