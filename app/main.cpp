/// grainlab command line (`grainlab --help` lists the commands, `grainlab COMMAND --help` their options).
/// Exit codes: 0 success (or already finished), 1 internal error, 2 bad input, 3 simulation error
/// (numerical fault), 4 protocol criterion not reached, 74 disk full (a write refused for lack of space), 75 interrupted by SIGTERM/SIGINT after a checkpoint
/// was written (rerun to resume; EX_TEMPFAIL, the usual requeue code).
#include <string>
#include <vector>

#include "app/commands.hpp"

int main(int argc, char** argv) { return grainlab::app::run_command_line(std::vector<std::string>(argv + 1, argv + argc)); }
