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
# scripts/liggghts_dense_box.py (the dense-box case for `bench_dense_box.sh --peer liggghts`): its deck run by
# LIGGGHTS for 60 steps on dense_10000.txt ends at grainlab's Z; bad input exits 2. About 5 s; skipped (77) without
# the Debian package liggghts (scripts/install-deps.sh).
add_test(NAME liggghts_dense_box
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/scripts/liggghts_dense_box_test.py
          --grainlab $<TARGET_FILE:grainlab> --work ${CMAKE_CURRENT_BINARY_DIR}/liggghts_dense_box)
set_tests_properties(liggghts_dense_box PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 120 LABELS "liggghts;python")

# scripts/critical_state.py: the fitted critical state lines and the state parameter on made-up sweeps.
add_test(NAME critical_state_script
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/scripts/critical_state_test.py
          --work ${CMAKE_CURRENT_BINARY_DIR}/critical_state_script)
set_tests_properties(critical_state_script PROPERTIES TIMEOUT 60 LABELS "python")
# scripts/plot_run.py (matplotlib) redraws a run's curves from its results.h5: the tiny simple shear, redrawn.
add_test(NAME plot_run
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/scripts/plot_run_test.py
          --grainlab $<TARGET_FILE:grainlab> --work ${CMAKE_CURRENT_BINARY_DIR}/plot_run)
set_tests_properties(plot_run PROPERTIES TIMEOUT 300 LABELS "plot;python")

# docs/hdf5_layout.md: its h5py example, executed as it stands, on the results.h5 of a tiny triaxial, oedometer and
# simple shear run, and the layout and root attributes it documents (and an interrupted run's file). About 20 s.
add_test(NAME hdf5_layout
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/scripts/hdf5_layout_test.py
          --grainlab $<TARGET_FILE:grainlab> --work ${CMAKE_CURRENT_BINARY_DIR}/hdf5_layout)
set_tests_properties(hdf5_layout PROPERTIES TIMEOUT 300 LABELS "python;output")

# A real single-node Slurm (tests/scripts/slurm_test.sh): the emitted array submitted, waited for, and its runs
# compared with the local pool's. Skips (77) when not root or without the Slurm daemons.
add_test(NAME slurm_real
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/scripts/slurm_test.sh $<TARGET_FILE:grainlab> ${CMAKE_CURRENT_BINARY_DIR}/slurm_real)
set_tests_properties(slurm_real PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600 RUN_SERIAL TRUE LABELS "slurm;batch")

# scripts/paper_campaign.sh on the test-size plan: sweep over three job kinds (!CONFIG rows), compare, report.
add_test(NAME paper_campaign_quick
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/scripts/campaign_test.sh $<TARGET_FILE:grainlab> ${CMAKE_CURRENT_BINARY_DIR}/paper_campaign_quick)
set_tests_properties(paper_campaign_quick PROPERTIES TIMEOUT 600 LABELS "campaign;batch")

# Output tables as researchers read them (docs/config.md "Output tables"): a tiny triaxial test, a tiny oedometer
# and a three-run box sweep; every table read by pandas.read_csv(sep="\t", comment="#") and
# numpy.genfromtxt(names=True), checked column by column against results.h5 / collect.h5. About 6-10 s on 2 cores.
# Skipped (exit 77) only without python3-pandas, python3-numpy or python3-h5py (scripts/install-deps.sh).
add_test(NAME output_tables
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/tables/read_tables.py
          --grainlab $<TARGET_FILE:grainlab> --source ${CMAKE_SOURCE_DIR} --work ${CMAKE_CURRENT_BINARY_DIR}/output_tables)
set_tests_properties(output_tables PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300 LABELS "python;output")

# GrainLearning round trip (docs/grainlearning.md): a table written by GrainLearning's write_to_table drives a
# sweep of three box runs; `collect --sim` must leave what GrainLearning's IODynamicSystem loads (its reader
# reproduced from GrainLearning 2.0.5 in the script, or the package itself when installed). About 3 s.
add_test(NAME grainlearning_layout
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/grainlearning/grainlearning_layout.py
          --grainlab $<TARGET_FILE:grainlab> --work ${CMAKE_CURRENT_BINARY_DIR}/grainlearning_layout)
set_tests_properties(grainlearning_layout PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300 LABELS "python;grainlearning")

# Installation (CMakeLists.txt "Installation"): cmake --install into a temporary prefix, move it, and run the
# installed `grainlab run --check` (the default job) from another directory. About 1 s.
add_test(NAME install_check
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/install/install_check.sh ${CMAKE_BINARY_DIR} ${CMAKE_CURRENT_BINARY_DIR}/install_check)
set_tests_properties(install_check PROPERTIES TIMEOUT 120 LABELS "install")

# The results of this build against an earlier grainlab (scripts/compare_runs.sh): every job's series and stage
# files byte for byte, state hashes and summaries, and resume from the earlier build's checkpoints. Runs only when
# GRAINLAB_BASELINE names the earlier binary (e.g. built from the commit before a refactoring); skipped (77)
# otherwise. A few minutes on 2 cores.
add_test(NAME compare_with_baseline
  COMMAND /bin/sh -c "[ -n \"$GRAINLAB_BASELINE\" ] || exit 77; exec ${CMAKE_SOURCE_DIR}/scripts/compare_runs.sh \"$GRAINLAB_BASELINE\" $<TARGET_FILE:grainlab> ${CMAKE_CURRENT_BINARY_DIR}/compare_with_baseline")
set_tests_properties(compare_with_baseline PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 1200 LABELS "baseline")
