// The run job: reuses (or builds) the bed, places the mesh bodies, steps to the end time and
// writes the time series, ParaView frames, periodic checkpoints and summary.json of the run.
#pragma once

#include "app/bed_job.hpp"
#include "app/run_options.hpp"
#include "app/run_result.hpp"
#include "dem/cosim.hpp"
#include "dem/setup.hpp"
#include "mbd/vehicle_cosim.hpp"

namespace helica {

// The simulation of a run and its outputs but summary.json: the result holds the whole time
// series, the bodies' steady loads (and RFT beside the prescribed ones), and, for a run that
// stopped on a SimulationError (NaN, escape, deep overlap), status failed with the error; other
// errors throw. With a co-simulator, the coupled mesh bodies (MeshBodySpec::coupled) move as it
// says. The checkpoints hold the time series, so a restart continues it without reading the file.
RunResult run_simulation(const DemSetup& setup, const RunOptions& options, CoSimulator* cosim = nullptr);

// The whole `helica run` job of a config without a vehicle: run_simulation, then summary.json;
// throws helica::Error (after writing it) when the run failed, naming the last good checkpoint.
RunResult run_job(const DemSetup& setup, const RunOptions& options);

// The same for a co-simulated vehicle (`cosim` built from the same setup): the vehicle's results
// from the time series, and RFT at the run's operating point beside them.
RunResult run_vehicle_job(const DemSetup& setup, VehicleCoSimulator& cosim, const RunOptions& options);

}  // namespace helica
