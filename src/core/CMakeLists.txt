add_library(helica_core STATIC text.cpp huge_pages.cpp units.cpp step_count.cpp machine_memory.cpp interrupt.cpp)
target_include_directories(helica_core PUBLIC ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(helica_core PUBLIC Eigen3::Eigen fmt::fmt)
