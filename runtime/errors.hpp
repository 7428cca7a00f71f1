#pragma once
/// @file errors.hpp
/// @brief Project exception types; the CLI maps them to documented exit codes.
#include <stdexcept>
#include <string>

namespace grainlab {

/// Bad input (config file, --set override, packing file): raised before any work starts. Exit code 2.
struct InputError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// A run that cannot go on (numerical fault, unreachable criterion). Exit code 3.
struct SimulationError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

}  // namespace grainlab
