add_library(helica_geometry STATIC mesh.cpp mesh_check.cpp primitives.cpp screw.cpp grouser.cpp wheel.cpp stl.cpp body.cpp summary.cpp mass_properties.cpp)
target_link_libraries(helica_geometry PUBLIC helica_core helica_io)
