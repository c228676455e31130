# The jobs layer above the engines: the run, bed, sweep and study jobs, their typed results and
# the writers of their files (summary.json, sweep.csv, study.csv, figures).
add_library(helica_app STATIC series_record.cpp bed_job.cpp run_job.cpp run_result.cpp body_load_summary.cpp
            rft_beside_body.cpp rft_beside_vehicle.cpp vehicle_result.cpp vehicle_figure.cpp sweep_job.cpp
            study_plan.cpp study_comparison.cpp study_job.cpp study_slurm.cpp)
target_link_libraries(helica_app PUBLIC helica_dem helica_domain helica_mbd helica_rft helica_scaling helica_analysis helica_io helica_parallel
                      helica_core)
