include(Catch)
file(GLOB GRAINLAB_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
add_executable(grainlab_tests ${GRAINLAB_TEST_SOURCES})
target_link_libraries(grainlab_tests PRIVATE grainlab_protocols Catch2::Catch2WithMain)
target_compile_definitions(grainlab_tests PRIVATE GRAINLAB_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
  GRAINLAB_BINARY="$<TARGET_FILE:grainlab>")
add_dependencies(grainlab_tests grainlab)
catch_discover_tests(grainlab_tests)

# Differential test against LAMMPS (GRANULAR package; tests/lammps/, docs/lammps_differential.md): the box job
# and LAMMPS on the same packings and wall motion; a frictionless phase must agree to 1e-7, and with friction and
# rolling resistance the mean wall-stress curves of 6 microscopically perturbed packings per code must agree
# within max(3 standard errors of the measured chaos spread, 1 %). About 10-25 s on 2 cores. Skipped (exit 77)
# only when the lmp binary is absent (scripts/install-deps.sh installs the Debian package `lammps`).
add_test(NAME lammps_differential
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/lammps/lammps_differential.py
          --grainlab $<TARGET_FILE:grainlab> --work ${CMAKE_CURRENT_BINARY_DIR}/lammps_differential
          --json ${CMAKE_CURRENT_BINARY_DIR}/lammps_differential/result.json)
set_tests_properties(lammps_differential PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300 LABELS "lammps;differential")

# The results of this build against an earlier grainlab (scripts/compare_runs.sh): every job's series and stage
# files byte for byte, state hashes and summaries, and resume from the earlier build's checkpoints. Runs only when
# GRAINLAB_BASELINE names the earlier binary (e.g. built from the commit before a refactoring); skipped (77)
# otherwise. A few minutes on 2 cores.
add_test(NAME compare_with_baseline
  COMMAND /bin/sh -c "[ -n \"$GRAINLAB_BASELINE\" ] || exit 77; exec ${CMAKE_SOURCE_DIR}/scripts/compare_runs.sh \"$GRAINLAB_BASELINE\" $<TARGET_FILE:grainlab> ${CMAKE_CURRENT_BINARY_DIR}/compare_with_baseline")
set_tests_properties(compare_with_baseline PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 1200 LABELS "baseline")
