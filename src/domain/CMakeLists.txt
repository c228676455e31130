# Domain decomposition: one DEM system over MPI ranks (bricks, ghosts, migration, sums).
add_library(helica_domain STATIC bed_settler.cpp brick_tree.cpp distributed_world.cpp)
target_link_libraries(helica_domain PUBLIC helica_dem helica_parallel)
