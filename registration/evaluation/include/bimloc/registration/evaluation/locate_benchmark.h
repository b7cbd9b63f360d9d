// The locate benchmark: our global localisation (no initial guess) against PCL NDT and the thesis
// baseline on the same simulated frames of the sample floor, then a tracking walk (or, with --basin,
// the tracking basin). Run by `bimloc bench locate` and the bench_locate executable.
#pragma once

#include <string>

namespace bimloc::registration::evaluation {

// argv[0] is the program or subcommand name; flags as printed by --help. `data_dir` holds
// office_floor.gml and sensors/. Prints the figures (stderr) and --json (stdout); returns an exit code
// (2 for a usage error).
int run_bench_locate(int argc, char** argv, const std::string& data_dir);

}  // namespace bimloc::registration::evaluation
