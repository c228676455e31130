# Google Benchmark micro-benchmarks, one executable per subsystem (bench_<subsystem>).
add_executable(bench_rft rft_bench.cpp)
target_link_libraries(bench_rft PRIVATE helica_rft benchmark::benchmark_main)
add_executable(bench_dem mesh_bench.cpp clump_bench.cpp contact_batch_bench.cpp)
target_link_libraries(bench_dem PRIVATE helica_dem helica_geometry benchmark::benchmark_main)
