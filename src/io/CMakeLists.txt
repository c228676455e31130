add_library(helica_io STATIC config.cpp config_sections.cpp hash.cpp atomic_file.cpp csv.cpp vtk.cpp summary.cpp
            file_lock.cpp read_file.cpp)
target_link_libraries(helica_io PUBLIC helica_core PkgConfig::TOMLPP nlohmann_json::nlohmann_json)
