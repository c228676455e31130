add_library(helica_dem STATIC shape.cpp contact.cpp contact_batch.cpp clump_rotation.cpp model.cpp world.cpp checkpoint.cpp setup.cpp bed.cpp runner.cpp lammps_data.cpp mesh_collider.cpp motion.cpp body_loads.cpp body_summary.cpp sweep.cpp)
target_link_libraries(helica_dem PUBLIC helica_core helica_io helica_materials helica_geometry helica_analysis OpenMP::OpenMP_CXX)
