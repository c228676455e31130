# One GoogleTest executable per subsystem: tests/<subsystem>/*_test.cpp -> test_<subsystem>,
# linked against helica_<subsystem>. Tests may read ../shared/spec/data via HELICA_SPEC_DATA.
get_filename_component(HELICA_SHARED_DIR ${PROJECT_SOURCE_DIR}/../shared ABSOLUTE)
foreach(sub IN LISTS HELICA_SUBSYSTEMS ITEMS cli)
  file(GLOB test_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${sub}/*_test.cpp)
  if(test_sources AND (TARGET helica_${sub} OR sub STREQUAL "cli"))
    add_executable(test_${sub} ${test_sources})
    if(sub STREQUAL "cli")
      target_link_libraries(test_${sub} PRIVATE helica_cli_lib GTest::gtest_main)
    else()
      target_link_libraries(test_${sub} PRIVATE helica_${sub} GTest::gtest_main)
    endif()
    target_compile_definitions(test_${sub} PRIVATE
      HELICA_SPEC_DATA="${HELICA_SHARED_DIR}/spec/data"
      HELICA_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
      HELICA_BINARY_DIR="${PROJECT_BINARY_DIR}")
    # Passive OpenMP waiting: tests run in parallel on few cores, where spinning threads starve
    # each other (the helica program sets the same default for itself, src/cli/main.cpp).
    gtest_discover_tests(test_${sub} DISCOVERY_TIMEOUT 60
      PROPERTIES LABELS ${sub} ENVIRONMENT "OMP_WAIT_POLICY=passive")
  endif()
endforeach()

# Example smoke runs (CI-sized inputs): every example config must at least load, and the
# tiny DEM example runs bed -> run -> restart end to end through the real CLI.
# The S1 thrust-stand configs load too (the full-size ones are far too big to run here); the
# CI-sized one is swept and restarted by test_cli (S1Cli.*).
# The vehicle (MBD-DEM) configs load as well; the CI-sized S2 craft runs, stops half way and
# restarts through the CLI.
foreach(folder IN ITEMS dem s1 mbd)
  file(GLOB_RECURSE example_configs CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/examples/${folder}/*.toml)
  foreach(cfg IN LISTS example_configs)
    get_filename_component(stem ${cfg} NAME_WE)
    add_test(NAME example_${folder}_info_${stem} COMMAND helica info ${cfg})
  endforeach()
endforeach()
# Every vehicle config that drives a study of several designs ([study] designs = ...) plans it:
# `helica study --dry-run` loads each design, its own speeds and the pairs, and runs nothing.
file(GLOB example_mbd_configs CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/examples/mbd/*.toml)
foreach(cfg IN LISTS example_mbd_configs)
  file(STRINGS ${cfg} study_designs REGEX "^designs = ")
  if(study_designs)
    get_filename_component(stem ${cfg} NAME_WE)
    add_test(NAME example_mbd_study_plan_${stem} COMMAND helica study ${cfg} --dry-run)
    set_tests_properties(example_mbd_study_plan_${stem} PROPERTIES LABELS examples)
  endif()
endforeach()
set(tiny_out ${PROJECT_BINARY_DIR}/test_scratch/example_tiny)
add_test(NAME example_dem_tiny_run
  COMMAND helica run ${PROJECT_SOURCE_DIR}/examples/dem/glass_beads_tiny.toml --output ${tiny_out} --quiet --rebuild-bed)
add_test(NAME example_dem_tiny_restart
  COMMAND ${CMAKE_COMMAND} -E env OMP_WAIT_POLICY=passive
          $<TARGET_FILE:helica> run ${PROJECT_SOURCE_DIR}/examples/dem/glass_beads_tiny.toml --output ${tiny_out} --quiet --restart)
set_tests_properties(example_dem_tiny_run PROPERTIES ENVIRONMENT "OMP_WAIT_POLICY=passive" LABELS examples)
set_tests_properties(example_dem_tiny_restart PROPERTIES DEPENDS example_dem_tiny_run LABELS examples)
set(s2_ci_out ${PROJECT_BINARY_DIR}/test_scratch/example_s2_ci)
add_test(NAME example_mbd_s2_ci_run
  COMMAND helica run ${PROJECT_SOURCE_DIR}/examples/mbd/s2_p6_ci.toml --output ${s2_ci_out} --quiet --stop-after 0.02)
add_test(NAME example_mbd_s2_ci_restart
  COMMAND helica run ${PROJECT_SOURCE_DIR}/examples/mbd/s2_p6_ci.toml --output ${s2_ci_out} --quiet --restart)
set_tests_properties(example_mbd_s2_ci_run example_mbd_s2_ci_restart PROPERTIES
  ENVIRONMENT "OMP_WAIT_POLICY=passive" LABELS examples)
set_tests_properties(example_mbd_s2_ci_restart PROPERTIES DEPENDS example_mbd_s2_ci_run)
# The restarted CI run's time-series figure (vehicle_series.png/.svg; skipped without matplotlib).
add_test(NAME example_mbd_s2_ci_figure
  COMMAND ${CMAKE_COMMAND} -DRUN_DIR=${s2_ci_out} -P ${CMAKE_CURRENT_SOURCE_DIR}/check_vehicle_figure.cmake)
set_tests_properties(example_mbd_s2_ci_figure PROPERTIES DEPENDS example_mbd_s2_ci_restart LABELS examples
  SKIP_REGULAR_EXPRESSION "SKIP: no python3 with matplotlib")
file(GLOB example_rft_configs CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/examples/rft/*.toml)
foreach(cfg IN LISTS example_rft_configs)
  get_filename_component(stem ${cfg} NAME_WE)
  add_test(NAME example_rft_${stem} COMMAND helica rft ${cfg} --quiet --no-convergence)
  set_tests_properties(example_rft_${stem} PROPERTIES LABELS examples)
endforeach()
file(GLOB example_geometry_configs CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/examples/geometry/*.toml)
foreach(cfg IN LISTS example_geometry_configs)
  get_filename_component(stem ${cfg} NAME_WE)
  add_test(NAME example_geometry_${stem} COMMAND helica geometry ${cfg})
  set_tests_properties(example_geometry_${stem} PROPERTIES LABELS examples)
endforeach()

# The batch contact law must vectorise in every instruction-set clone (GCC's report; the flag
# that makes it possible is in src/dem/CMakeLists.txt). GCC only: other compilers report otherwise.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  add_test(NAME Build.BatchLawVectorisesInEveryClone
    COMMAND ${CMAKE_COMMAND} -DBINARY_DIR=${PROJECT_BINARY_DIR} -P ${CMAKE_CURRENT_SOURCE_DIR}/compile_checks/batch_law_vectorises.cmake)
  set_tests_properties(Build.BatchLawVectorisesInEveryClone PROPERTIES LABELS dem)
endif()
# CI-sized cases through the real program against committed reference results (summary.json,
# series.csv, sweep.csv/json, study.csv/json, scaling_comparison.csv): a change that moves results
# shows here; one that does so on purpose regenerates them with --update (tests/reference/).
find_program(HELICA_PYTHON3_REF python3)
if(HELICA_PYTHON3_REF)
  # tiny_study_points and tiny_study_mpi3 reach tiny_study's results as a Slurm array and as MPI
  # ranks do: the same bits.
  set(reference_cases tiny_run s2_ci_run p4_ci_sweep tiny_study tiny_study_points)
  if(HELICA_WITH_MPI AND MPIEXEC_EXECUTABLE)
    list(APPEND reference_cases tiny_study_mpi3)
  endif()
  foreach(case IN LISTS reference_cases)
    add_test(NAME reference_outputs_${case}
      COMMAND ${HELICA_PYTHON3_REF} ${CMAKE_CURRENT_SOURCE_DIR}/reference/check_reference.py $<TARGET_FILE:helica>
              ${case} ${PROJECT_BINARY_DIR}/test_scratch/reference/${case} --mpirun "${MPIEXEC_EXECUTABLE}")
    set_tests_properties(reference_outputs_${case} PROPERTIES LABELS examples)
  endforeach()
  if(HELICA_WITH_MPI AND MPIEXEC_EXECUTABLE)
    # 3 ranks on this machine's cores: run it alone rather than beside other tests.
    set_tests_properties(reference_outputs_tiny_study_mpi3 PROPERTIES LABELS "examples;mpi" PROCESSORS 2)
  endif()
endif()
# A command that does not share its work among ranks refuses to start on two (each would run
# the whole job into the same files), saying which command does.
if(HELICA_WITH_MPI AND MPIEXEC_EXECUTABLE)
  add_test(NAME mpi_one_process_commands_refuse_several_ranks
    COMMAND ${MPIEXEC_EXECUTABLE} --allow-run-as-root --oversubscribe -np 2 $<TARGET_FILE:helica> info
            ${PROJECT_SOURCE_DIR}/tests/reference/tiny_study.toml)
  set_tests_properties(mpi_one_process_commands_refuse_several_ranks PROPERTIES LABELS "cli;mpi"
    ENVIRONMENT "OMPI_MCA_btl_vader_single_copy_mechanism=none"
    PASS_REGULAR_EXPRESSION "`helica info` runs as one process, and was started on 2 MPI ranks")
endif()
# The benchmark comparison script on two variant tables kept as fixtures (an engine before and
# after a bisphere change): the bisphere rows' 8-9 % gain must be found and marked, and a table
# that is not one refused.
find_program(HELICA_PYTHON3 python3)
if(HELICA_PYTHON3)
  add_test(NAME bench_compare_marks_the_bisphere_gain
    COMMAND ${HELICA_PYTHON3} ${PROJECT_SOURCE_DIR}/scripts/bench_compare.py
      ${CMAKE_CURRENT_SOURCE_DIR}/scripts/bench_compare_before.tsv ${CMAKE_CURRENT_SOURCE_DIR}/scripts/bench_compare_after.tsv)
  set_tests_properties(bench_compare_marks_the_bisphere_gain PROPERTIES LABELS scripts
    PASS_REGULAR_EXPRESSION "bisphere50k_relaxed\t1\t5.979\t6.463\t1.081\t[^\n]*<-\n.*# 2 of 12 rows moved")
  add_test(NAME bench_compare_refuses_other_tables
    COMMAND ${HELICA_PYTHON3} ${PROJECT_SOURCE_DIR}/scripts/bench_compare.py
      ${CMAKE_CURRENT_SOURCE_DIR}/scripts/bench_compare_not_variants.tsv ${CMAKE_CURRENT_SOURCE_DIR}/scripts/bench_compare_after.tsv)
  set_tests_properties(bench_compare_refuses_other_tables PROPERTIES LABELS scripts
    PASS_REGULAR_EXPRESSION "bench_compare_not_variants.tsv: not a bench_variants.sh table")
endif()
# Hostile input through the real program: bad options, mutated configs, files of the wrong
# kind and two runs into one folder, each with its exit code and message (docs/app.md).
if(HELICA_PYTHON3)
  add_test(NAME cli_hostile_inputs
    COMMAND ${HELICA_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/cli/hostile_inputs.py $<TARGET_FILE:helica>
            ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR}/test_scratch/hostile_inputs)
  set_tests_properties(cli_hostile_inputs PROPERTIES LABELS cli PASS_REGULAR_EXPRESSION "0 of the hostile-input cases failed")
endif()

# One DEM system over 1-4 MPI ranks (src/domain): each count against the serial engine, run by
# mpirun on this machine's cores (--oversubscribe: more ranks than cores).
if(HELICA_WITH_MPI AND MPIEXEC_EXECUTABLE)
  add_executable(test_domain_mpi domain/mpi/distributed_test.cpp)
  target_link_libraries(test_domain_mpi PRIVATE helica_domain GTest::gtest)
  target_compile_definitions(test_domain_mpi PRIVATE HELICA_BINARY_DIR="${PROJECT_BINARY_DIR}")
  # The ~20,000-grain clump bed (~1 min) on 4 ranks only.
  foreach(n IN ITEMS 1 2 3 4 large)
    if(n STREQUAL "large")
      set(np 4)
      set(filter "DistributedLarge.*")
    else()
      set(np ${n})
      set(filter "-DistributedLarge.*")
    endif()
    add_test(NAME domain_mpi_ranks_${n}
      COMMAND ${MPIEXEC_EXECUTABLE} --allow-run-as-root --oversubscribe -np ${np} $<TARGET_FILE:test_domain_mpi>
              --gtest_filter=${filter})
    set_tests_properties(domain_mpi_ranks_${n} PROPERTIES LABELS "domain;mpi" PROCESSORS 2 TIMEOUT 900
      ENVIRONMENT "OMPI_MCA_btl_vader_single_copy_mechanism=none;OMP_WAIT_POLICY=passive;OMP_NUM_THREADS=1")
  endforeach()
  # `helica run` over ranks through the real program: the CI-sized S1 stand on 2 ranks, stopped
  # and continued on 3 and on one process, against one process.
  if(HELICA_PYTHON3)
    add_test(NAME cli_run_on_ranks
      COMMAND ${HELICA_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/cli/run_on_ranks.py $<TARGET_FILE:helica> ${MPIEXEC_EXECUTABLE}
              ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR}/test_scratch/run_on_ranks)
    set_tests_properties(cli_run_on_ranks PROPERTIES LABELS "cli;mpi" PROCESSORS 2
      PASS_REGULAR_EXPRESSION "0 of the run-on-ranks checks failed")
    add_test(NAME cli_bed_on_ranks
      COMMAND ${HELICA_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/cli/bed_on_ranks.py $<TARGET_FILE:helica>
              ${MPIEXEC_EXECUTABLE} ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR}/test_scratch/bed_on_ranks)
    set_tests_properties(cli_bed_on_ranks PROPERTIES LABELS "cli;mpi" PROCESSORS 2
      PASS_REGULAR_EXPRESSION "0 of the bed-on-ranks checks failed")
    add_test(NAME cli_study_rank_groups
      COMMAND ${HELICA_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/cli/study_rank_groups.py $<TARGET_FILE:helica>
              ${MPIEXEC_EXECUTABLE} ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR}/test_scratch/study_rank_groups)
    set_tests_properties(cli_study_rank_groups PROPERTIES LABELS "cli;mpi" PROCESSORS 2
      PASS_REGULAR_EXPRESSION "0 of the study-rank-group checks failed")
  endif()
endif()
