// `uavwarp sweep SWEEP.toml`: a grid of UAV scenarios (e.g. UAV counts x strategies x seeds),
// several runs at a time, with one CSV row per run and an aggregate (mean and 95% confidence
// interval per grid point). MNT comes from the target-free twin of each scenario.
#pragma once

// argv[0] is the subcommand ("sweep"); the sweep file and options follow. Returns the exit
// status (0 ok, 1 output error, 2 bad usage or configuration, 3 a run failed).
int sweep_main(int argc, char** argv);
