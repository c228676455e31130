add_library(helica_dem STATIC shape.cpp contact.cpp contact_models.cpp contact_batch.cpp clump_rotation.cpp model.cpp world.cpp
            world_neighbours.cpp world_active_region.cpp world_mesh_contacts.cpp world_forces.cpp world_reference.cpp
            world_integrate.cpp checkpoint.cpp setup.cpp bed.cpp lammps_data.cpp mesh_collider.cpp motion.cpp body_loads.cpp)
target_link_libraries(helica_dem PUBLIC helica_core helica_io helica_materials helica_geometry helica_analysis OpenMP::OpenMP_CXX)
# The batch law selects between paths that hold divisions and square roots. Under GCC's default
# -ftrapping-math those may not be evaluated speculatively, so without AVX-512 masking (the
# AVX2 and baseline clones, a -march=native build on an AVX2 CPU) the loop kept its branches
# and ran scalar, 3-4x slower. No operation traps here and IEEE results are the same either way.
set_source_files_properties(contact_batch.cpp PROPERTIES COMPILE_OPTIONS -fno-trapping-math)
