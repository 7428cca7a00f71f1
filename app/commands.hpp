#pragma once
/// @file commands.hpp
/// @brief The grainlab command line: the command table (run, sweep, collect, sensitivity, compare, calibrate),
/// each command's options (CLI11) and the mapping of errors to exit codes. app/ is the one layer that sees
/// every other one; the work of each command lives in runtime/ or protocols/ and takes typed options.
#include <string>
#include <vector>

namespace grainlab::app {

/// `grainlab ARGS...` (the words after the program name): parses, runs the command and returns the process
/// exit code. Input errors (bad options included) print "grainlab: input error: ..." and give 2.
int run_command_line(const std::vector<std::string>& args);

}  // namespace grainlab::app
