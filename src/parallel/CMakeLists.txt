# Ranks: MPI when the build finds it (Debian's libopenmpi-dev through CMake's FindMPI) and a
# launcher starts the program; a build without MPI has one rank and the same behaviour.
add_library(helica_parallel STATIC ranks.cpp)
target_link_libraries(helica_parallel PUBLIC helica_core)
if(HELICA_WITH_MPI)
  target_link_libraries(helica_parallel PRIVATE MPI::MPI_CXX)
  target_compile_definitions(helica_parallel PRIVATE HELICA_WITH_MPI)
endif()
