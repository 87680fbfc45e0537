find_package(GTest REQUIRED)
include(GoogleTest)
# Each system's test is found, not listed (a new system: its source, header and test only).
file(GLOB system_tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/systems/*_test.cpp)
# Extra flags for the test programs only (the asan preset trims two UBSan checks there: see
# docs/reliability.md, "CI time"); the libraries they test keep every check.
set(HYBRIDLEARN_TEST_CXX_FLAGS "" CACHE STRING "Extra compiler flags for the test programs")
separate_arguments(hybridlearn_test_flags UNIX_COMMAND "${HYBRIDLEARN_TEST_CXX_FLAGS}")
# The CI's ThreadSanitizer run (configure preset tsan-threads) builds only the tests of the code
# that runs on several threads, and no other test: its whole build is what it runs.
set(HYBRIDLEARN_TEST_SUBSET "" CACHE STRING "threads: only the multi-threaded code's tests (the CI TSan run)")
set(thread_test_sources drivers/trainer_test.cpp drivers/policy_search_test.cpp integrators/snapshot_test.cpp
    sweep/cost_counters_test.cpp sweep/policy_file_test.cpp sweep/runner_test.cpp)
if(HYBRIDLEARN_TEST_SUBSET STREQUAL "threads")
  add_executable(hybridlearn_tests ${thread_test_sources})
  target_include_directories(hybridlearn_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(hybridlearn_tests PRIVATE hybridlearn GTest::gtest_main hybridlearn_warnings
                        SUNDIALS::cvode_shared SUNDIALS::nvecserial_shared SUNDIALS::sunnonlinsolfixedpoint_shared)
  target_compile_options(hybridlearn_tests PRIVATE ${hybridlearn_test_flags})
  gtest_discover_tests(hybridlearn_tests DISCOVERY_TIMEOUT 60)
  return()
elseif(HYBRIDLEARN_TEST_SUBSET)
  message(FATAL_ERROR "HYBRIDLEARN_TEST_SUBSET: unknown value '${HYBRIDLEARN_TEST_SUBSET}' (expected threads, or empty)")
endif()
add_executable(hybridlearn_tests ${system_tests}
  core/batch_test.cpp
  core/boundary_set_test.cpp
  core/controller_set_test.cpp
  core/learner_test.cpp
  core/polytope_test.cpp
  base/rng_test.cpp
  base/error_test.cpp
  core/schema_test.cpp
  base/simd_target_test.cpp
  core/steady_test.cpp
  drivers/policy_search_test.cpp
  kernels/brockett_kernel_test.cpp
  integrators/cvode_session_test.cpp
  integrators/integrator_agreement_test.cpp
  integrators/dopri_test.cpp
  integrators/simulator_test.cpp
  integrators/evaluation_test.cpp
  integrators/best_window_test.cpp
  integrators/snapshot_test.cpp
  drivers/trainer_test.cpp
  core/tuning_test.cpp
  kernels/serpent_kernel_test.cpp
  kernels/sincos_test.cpp
  sweep/config_test.cpp
  sweep/cost_counters_test.cpp
  sweep/policy_file_test.cpp
  sweep/replay_test.cpp
  sweep/results_test.cpp
  sweep/runner_test.cpp
  core/batch_io_test.cpp
  core/result_test.cpp
  core/lane_faults_test.cpp
  robot/protocol_test.cpp
  robot/robot_plant_test.cpp
)
target_include_directories(hybridlearn_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
# Parsed once, not in each of the ~40 test files (CI time: docs/performance.md, "CI time").
target_precompile_headers(hybridlearn_tests PRIVATE <gtest/gtest.h> <Eigen/Dense> <vector> <string>)
target_link_libraries(hybridlearn_tests PRIVATE hybridlearn GTest::gtest_main hybridlearn_warnings
                      SUNDIALS::cvode_shared SUNDIALS::nvecserial_shared SUNDIALS::sunnonlinsolfixedpoint_shared)
target_compile_options(hybridlearn_tests PRIVATE ${hybridlearn_test_flags})
# Unity-built with the layers in the sanitizer presets (CI time), but for the files whose
# file-local helpers share names with another file's (a unity file would see both; the rest compile together in any grouping: checked with all of them in one).
set_target_properties(hybridlearn_tests PROPERTIES UNITY_BUILD ${HYBRIDLEARN_UNITY})
set_source_files_properties(core/lane_faults_test.cpp integrators/best_window_test.cpp integrators/cvode_session_test.cpp
  integrators/dopri_test.cpp integrators/simulator_test.cpp integrators/snapshot_test.cpp sweep/config_test.cpp
  sweep/policy_file_test.cpp sweep/results_test.cpp sweep/runner_test.cpp PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON)
gtest_discover_tests(hybridlearn_tests DISCOVERY_TIMEOUT 60)

# The command line: bad input exits non-zero with a message naming the culprit; good input works.
set(HL $<TARGET_FILE:hybridlearn_cli>)
function(cli_test name regex)
  add_test(NAME cli.${name} COMMAND ${HL} ${ARGN})
  set_tests_properties(cli.${name} PROPERTIES PASS_REGULAR_EXPRESSION "${regex}")
endfunction()
function(cli_fails name regex)
  cli_test(${name} "${regex}" ${ARGN})
  # PASS_REGULAR_EXPRESSION ignores the exit code, so check it separately.
  add_test(NAME cli.${name}.exit COMMAND ${HL} ${ARGN})
  set_tests_properties(cli.${name}.exit PROPERTIES WILL_FAIL TRUE)
endfunction()
cli_test(train_default "converged after [0-9]+ iterations, steady from hit [0-9]+; greedy rate" train)
cli_test(train_serpent "system=serpent links=3 .*greedy rate" train --system serpent --links 3 --max-hits 3000 --post-hits 100)
cli_test(train_scooter "system=scooter direction=forward .*greedy rate .* cm/s" train --system scooter --max-hits 3000 --post-hits 100)
cli_test(train_scooter_backward "system=scooter direction=backward .*greedy rate" train --system scooter --direction backward --max-hits 3000 --post-hits 100)
cli_fails(unknown_direction "--direction" train --system scooter --direction sideways)
cli_fails(controllers_not_multiple_of_8 "--controllers: k must be a positive multiple of 8" train --controllers 30)
cli_fails(too_few_boundaries "--boundaries: must be >= 3, got 2" train --boundaries 2)
cli_fails(nan_alpha "--alpha: must be in \\(0, 1\\]" train --alpha nan)
cli_fails(gamma_out_of_range "--gamma: must be in \\[0, 1\\)" train --gamma 1)
cli_fails(unknown_mode "--mode" train --mode greedy)
# --help tells the truth: typed values, and each system's range where systems bound a key differently.
cli_test(help_types "--trials INT=1.*--alpha FLOAT" train --help)
cli_test(help_ranges "offset-min-fraction FLOAT[^\n]*serpent: must be in \\(0, 1\\]; scooter: must be in \\(0, 1\\)" train --help)
cli_test(help_robot_defaults "--max-hits INT[^\n]*default 2000" robot --help)
cli_fails(unknown_flag "--bogus" train --bogus 1)
cli_fails(non_numeric "--seed" train --seed banana)
# Learner seeds in results.csv go up to 2^64 - 1, and `train --seed S` reruns learner S.
cli_test(seed_above_int64 "trial 1 \\(seed 18446744073709551615\\)" train --trial-seed 18446744073709551615)
# Trial 1 has one seed whatever --trials is (derive_seed(1, 0)).
cli_test(seed_rule_one_trial "trial 1 \\(seed 9626026794937781409\\)" train)
cli_test(seed_rule_three_trials "trial 1 \\(seed 9626026794937781409\\).*trial 3 \\(seed 5135510087813718029\\)" train --trials 3)
cli_test(trial_seed_reruns_trial_3 "trial 1 \\(seed 5135510087813718029\\): converged after 347 iterations" train --trial-seed 5135510087813718029)
cli_fails(trial_seed_and_trials "--trials excludes --trial-seed" train --trial-seed 5 --trials 2)
cli_test(seed_base_above_int64 "seed=18446744073709551615 trials=1" train --seed 18446744073709551615)
cli_fails(seed_above_uint64 "--seed: must be at most 18446744073709551615" train --seed 18446744073709551616)
cli_fails(seed_negative "--seed" train --seed -1)
cli_fails(serpent_too_few_controllers "--controllers" train --system serpent --links 5 --controllers 9)
cli_fails(unwritable_trace "--trace: cannot write '/nonexistent/dir/t.csv'" train --trace /nonexistent/dir/t.csv)
cli_fails(unknown_drag "--drag" train --system serpent --links 3 --drag wet)
cli_fails(missing_controls "--controls: cannot read '/nonexistent.csv'" simulate --links 3 --controls /nonexistent.csv)
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/bad_header.csv "u1,u3\n1,2\n")
cli_fails(controls_bad_header "header is 'u1,u3', expected 'u1,u2'" simulate --links 2 --controls ${CMAKE_CURRENT_BINARY_DIR}/bad_header.csv)
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/bad_cell.csv "u1,u2\n1,x\n")
cli_fails(controls_bad_cell "bad_cell.csv:2 column 2: 'x' is not a number" simulate --links 2 --controls ${CMAKE_CURRENT_BINARY_DIR}/bad_cell.csv)
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/gait.csv "u1,u2\n1,0.5\n-1,-0.5\n1,0.5\n")
cli_test(simulate_rows "seg,t,x,y,x_dot,y_dot\n-1,0,0,0,0,0\n0,[0-9.e+-]+,[^\n]*\n1,[^\n]*\n2," simulate --links 2 --controls ${CMAKE_CURRENT_BINARY_DIR}/gait.csv)

# Sweeps: the CLI end to end (library-level tests are in sweep/*_test.cpp).
cli_test(sweep_smoke "smoke: 12 learners \\(0 resumed, 12 run\\)" sweep ${PROJECT_SOURCE_DIR}/examples/sweeps/smoke.toml
         --out ${CMAKE_CURRENT_BINARY_DIR}/sweep_smoke --quiet)
set_tests_properties(cli.sweep_smoke PROPERTIES FIXTURES_SETUP sweep_smoke_dir)
add_test(NAME cli.sweep_smoke.cleanup COMMAND ${CMAKE_COMMAND} -E rm -rf ${CMAKE_CURRENT_BINARY_DIR}/sweep_smoke)
set_tests_properties(cli.sweep_smoke.cleanup PROPERTIES FIXTURES_SETUP sweep_smoke_clean)
set_tests_properties(cli.sweep_smoke PROPERTIES FIXTURES_REQUIRED sweep_smoke_clean)
cli_fails(sweep_exists "already exists \\(add --resume" sweep ${PROJECT_SOURCE_DIR}/examples/sweeps/smoke.toml
          --out ${CMAKE_CURRENT_BINARY_DIR}/sweep_smoke --quiet)
set_tests_properties(cli.sweep_exists cli.sweep_exists.exit PROPERTIES FIXTURES_REQUIRED sweep_smoke_dir)
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/typo.toml "[system]\nname = \"brockett\"\n[learner]\nalhpa = 0.5\n")
cli_fails(sweep_typo "typo.toml:4: learner.alhpa: unknown key" sweep ${CMAKE_CURRENT_BINARY_DIR}/typo.toml --out ${CMAKE_CURRENT_BINARY_DIR}/typo)
# "checkpoint" meant two things; its old keys and flags are refused with their new names.
cli_fails(renamed_checkpoint_hits "--checkpoint-hits: renamed --evaluate-every" train --checkpoint-hits 20)
cli_fails(renamed_checkpoints_file "--checkpoints: renamed --evaluations" train --checkpoints=c.csv)
cli_fails(renamed_checkpoint_interval "--checkpoint-interval: renamed --snapshot-interval" sweep x.toml --checkpoint-interval 5)
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/renamed.toml "[system]\nname = \"brockett\"\n[learner]\ncheckpoint_hits = 20\n")
cli_fails(sweep_renamed_learner_key "renamed.toml:4: learner.checkpoint_hits: renamed learner.evaluate_every" sweep
          ${CMAKE_CURRENT_BINARY_DIR}/renamed.toml --out ${CMAKE_CURRENT_BINARY_DIR}/renamed)
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/renamed_output.toml "[system]\nname = \"brockett\"\n[output]\ncheckpoint_interval = 5\n")
cli_fails(sweep_renamed_output_key "renamed_output.toml:4: output.checkpoint_interval: renamed output.snapshot_interval" sweep
          ${CMAKE_CURRENT_BINARY_DIR}/renamed_output.toml --out ${CMAKE_CURRENT_BINARY_DIR}/renamed_output)
cli_fails(sweep_bad_shard "--shard: expected 0 <= I < N, got '3/3'" sweep ${PROJECT_SOURCE_DIR}/examples/sweeps/smoke.toml --shard 3/3)
cli_fails(merge_missing "cannot read" merge ${CMAKE_CURRENT_BINARY_DIR}/no_such_sweep)
add_test(NAME sweep.determinism COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/sweep/determinism.sh ${HL}
         ${CMAKE_CURRENT_SOURCE_DIR}/sweep/determinism.toml ${CMAKE_CURRENT_BINARY_DIR}/sweep_determinism)
add_test(NAME sweep.determinism_serpent COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/sweep/determinism.sh ${HL}
         ${CMAKE_CURRENT_SOURCE_DIR}/sweep/determinism_serpent.toml ${CMAKE_CURRENT_BINARY_DIR}/sweep_determinism_serpent)
# The process-level sweep tests (kill, snapshots, refusals, storage faults) run whole sweeps several
# times. Under a sanitizer the serpent's vector kernels run ~14x slower (perf: link_step,
# sincos_lane and dopri_combine are 75 % of the time; docs/reliability.md), so there they run a
# fifth of the work, derived here from the same files: the same kill, snapshot and refusal logic,
# with batches still far longer than the 0.1 s snapshot interval and the kill delays.
function(sweep_test_config var file from to)
  if(CMAKE_CXX_FLAGS MATCHES "-fsanitize")
    file(READ ${CMAKE_CURRENT_SOURCE_DIR}/sweep/${file} text)
    string(FIND "${text}" "${from}" at)
    if(at LESS 0)
      message(FATAL_ERROR "tests/sweep/${file} no longer has '${from}' (tests/CMakeLists.txt shrinks it under sanitizers)")
    endif()
    string(REPLACE "${from}" "${to}" text "${text}")
    file(CONFIGURE OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/sanitized/${file} CONTENT "${text}")
    set(${var} ${CMAKE_CURRENT_BINARY_DIR}/sanitized/${file} PARENT_SCOPE)
  else()
    set(${var} ${CMAKE_CURRENT_SOURCE_DIR}/sweep/${file} PARENT_SCOPE)
  endif()
endfunction()
sweep_test_config(kill_cfg kill.toml "trials = 100" "trials = 20")
sweep_test_config(snapshot_cfg snapshot.toml "max_hits = 20000" "max_hits = 4000")
add_test(NAME sweep.kill_resume COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/sweep/kill_resume.sh ${HL}
         ${kill_cfg} ${CMAKE_CURRENT_BINARY_DIR}/sweep_kill)
set_tests_properties(sweep.kill_resume PROPERTIES RUN_SERIAL TRUE TIMEOUT 300)
add_test(NAME sweep.snapshot_kill COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/sweep/snapshot_kill.sh ${HL}
         ${snapshot_cfg} ${CMAKE_CURRENT_BINARY_DIR}/snapshot_kill)
set_tests_properties(sweep.snapshot_kill PROPERTIES RUN_SERIAL TRUE TIMEOUT 600)
foreach(t storage_faults snapshot_refusals snapshot_soak)
  add_test(NAME sweep.${t} COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/sweep/${t}.sh ${HL}
           ${snapshot_cfg} ${CMAKE_CURRENT_BINARY_DIR}/${t})
  set_tests_properties(sweep.${t} PROPERTIES RUN_SERIAL TRUE TIMEOUT 600)
endforeach()
if(HYBRIDLEARN_MPI)
  add_test(NAME sweep.mpi_two_ranks COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/sweep/mpi_sweep.sh ${HL}
           ${CMAKE_CURRENT_SOURCE_DIR}/sweep/determinism.toml ${CMAKE_CURRENT_BINARY_DIR}/sweep_mpi)
  # SIGTERM to mpirun and a lost worker rank, each resumed byte-identically (3 ranks, then 2).
  # Release only: under ASan its five serpent sweeps took 215 s of CI (run serially), with leak
  # checking off for Open MPI; the batch and snapshot code it drives is ASan-tested without MPI.
  if(NOT CMAKE_CXX_FLAGS MATCHES "-fsanitize")
    add_test(NAME sweep.mpi_snapshots COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/sweep/mpi_snapshots.sh ${HL}
             ${CMAKE_CURRENT_SOURCE_DIR}/sweep/mpi_snapshots.toml ${CMAKE_CURRENT_BINARY_DIR}/sweep_mpi_snapshots)
    set_tests_properties(sweep.mpi_snapshots PROPERTIES RUN_SERIAL TRUE TIMEOUT 300 PASS_REGULAR_EXPRESSION "PASS \\(mpi snapshots\\)")
  endif()
endif()
# The robot link end to end through the two CLI processes (tests/robot/robot_cli.sh).
foreach(case learn corrupt bad_reading_every silent hangup stuck_sensor no_port scooter)
  add_test(NAME cli.robot.${case}
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/robot/robot_cli.sh ${HL} ${case} ${CMAKE_CURRENT_BINARY_DIR})
  set_tests_properties(cli.robot.${case} PROPERTIES TIMEOUT 90 PASS_REGULAR_EXPRESSION "PASS \\(${case}\\)")
endforeach()

# The Arduino sketch compiled on the host against a stub Arduino API, checked with the host codec.
add_executable(hybridlearn_firmware_tests robot/firmware_test.cpp)
target_link_libraries(hybridlearn_firmware_tests PRIVATE hybridlearn GTest::gtest_main)
target_compile_options(hybridlearn_firmware_tests PRIVATE ${hybridlearn_test_flags})
gtest_discover_tests(hybridlearn_firmware_tests DISCOVERY_TIMEOUT 60)

# The same sketch built for the Uno and run on simavr's ATmega328P (firmware_sim/, when gcc-avr,
# arduino-core-avr and libsimavr-dev are found): in-process checks with the test as the host, and
# `hybridlearn robot` learning through it (tests/robot/firmware_loop.sh).
if(HYBRIDLEARN_HAVE_FIRMWARE_SIM)
  add_executable(hybridlearn_firmware_sim_tests robot/firmware_sim_test.cpp)
  target_link_libraries(hybridlearn_firmware_sim_tests PRIVATE hybridlearn_firmware_sim GTest::gtest_main hybridlearn_warnings)
  target_compile_options(hybridlearn_firmware_sim_tests PRIVATE ${hybridlearn_test_flags})
  target_compile_definitions(hybridlearn_firmware_sim_tests PRIVATE HYBRIDLEARN_FIRMWARE_ELF="${HYBRIDLEARN_FIRMWARE_ELF}")
  add_dependencies(hybridlearn_firmware_sim_tests firmware)
  # libsimavr's own allocations outlive avr_terminate: LeakSanitizer (the asan preset) skips them.
  set(simavr_lsan "LSAN_OPTIONS=suppressions=${CMAKE_CURRENT_SOURCE_DIR}/lsan_simavr.supp")
  gtest_discover_tests(hybridlearn_firmware_sim_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 120 ENVIRONMENT ${simavr_lsan})
  foreach(case learn_forward learn_backward corrupt deterministic baud_mismatch)
    add_test(NAME firmware.${case} COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/robot/firmware_loop.sh ${HL}
             $<TARGET_FILE:hybridlearn_firmware_sim_cli> ${case} ${CMAKE_CURRENT_BINARY_DIR})
    set_tests_properties(firmware.${case} PROPERTIES TIMEOUT 600 PASS_REGULAR_EXPRESSION "PASS \\(${case}\\)"
                         ENVIRONMENT ${simavr_lsan})
  endforeach()
endif()

# The bad-input table (docs/reliability.md): 70+ commands with one thing wrong each.
# scripts/report on a tiny real sweep: a table row per grid point with mean ± sd, the failures,
# inline PNGs, no URL; and Debian's chromium loads it headless with no console message.
add_test(NAME report.page COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/report/report_test.sh ${HL} ${CMAKE_CURRENT_BINARY_DIR}/report_page)
set_tests_properties(report.page PROPERTIES TIMEOUT 120 PASS_REGULAR_EXPRESSION "PASS \\(report\\)")
# Storage faults injected (docs/reliability.md, "Storage faults"): an LD_PRELOAD shim makes the
# n-th write, fsync, rename, open or close of a sweep's files fail with ENOSPC or EIO, for every n.
# Not under a sanitizer: its runtime must come first in the process, before any preloaded library.
if(NOT CMAKE_CXX_FLAGS MATCHES "-fsanitize")
  add_library(hybridlearn_fault_shim SHARED faults/fault_shim.cpp)
  target_link_libraries(hybridlearn_fault_shim PRIVATE ${CMAKE_DL_LIBS} hybridlearn_warnings)
  add_test(NAME sweep.storage_faults_inject
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/faults/storage_faults_inject.sh ${HL}
                   $<TARGET_FILE:hybridlearn_fault_shim> ${CMAKE_CURRENT_BINARY_DIR}/storage_faults_inject)
  set_tests_properties(sweep.storage_faults_inject PROPERTIES RUN_SERIAL TRUE TIMEOUT 300
                       PASS_REGULAR_EXPRESSION "PASS \\(storage faults injected\\)")
endif()
add_test(NAME cli.progress COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/progress.sh ${HL} ${CMAKE_CURRENT_BINARY_DIR}/progress)
set_tests_properties(cli.progress PROPERTIES TIMEOUT 120 PASS_REGULAR_EXPRESSION "PASS \\(progress\\)")
add_test(NAME cli.completion COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/completion.sh ${HL})
set_tests_properties(cli.completion PROPERTIES PASS_REGULAR_EXPRESSION "PASS \\(completion\\)")
add_test(NAME cli.bad_inputs COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/bad_inputs.sh ${HL} ${CMAKE_CURRENT_BINARY_DIR}/bad_inputs)
set_tests_properties(cli.bad_inputs PROPERTIES PASS_REGULAR_EXPRESSION "bad inputs: [0-9]+ passed, 0 failed" TIMEOUT 300)

# scripts/reproduce and its plot script on shrunken copies of examples/sweeps/*.toml (needs matplotlib).
add_test(NAME reproduce.smoke COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/reproduce/reproduce_smoke.sh ${HL}
         ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/reproduce_smoke)
set_tests_properties(reproduce.smoke PROPERTIES TIMEOUT 300 PASS_REGULAR_EXPRESSION "PASS \\(reproduce\\)")
# Not a terminal: plain progress lines on stderr; --resume of a finished sweep runs nothing.
cli_test(sweep_resume_log "hybridlearn sweep: 12/12 learners done \\(12 resumed\\).*12 learners \\(12 resumed, 0 run\\)"
         sweep ${PROJECT_SOURCE_DIR}/examples/sweeps/smoke.toml --out ${CMAKE_CURRENT_BINARY_DIR}/sweep_smoke --resume)
set_tests_properties(cli.sweep_resume_log PROPERTIES FIXTURES_REQUIRED sweep_smoke_dir)

# The layers are one-way (CMakeLists.txt): a translation unit of a layer that includes the header
# of a layer it does not link does not build (WILL_FAIL); the controls, the same includes from a
# layer that does link them, build. Each probe is tests/layers/<name>.cpp, built against <layer>.
set(layer_probes
  base_includes_core:base:fails kernels_includes_core:kernels:fails core_includes_kernels:core:fails
  core_includes_integrators:core:fails core_includes_systems:core:fails integrators_includes_kernels:integrators:fails
  integrators_includes_drivers:integrators:fails systems_includes_integrators:systems:fails
  systems_includes_drivers:systems:fails systems_includes_sweep:systems:fails robot_includes_drivers:robot:fails
  drivers_includes_integrators:drivers:builds sweep_includes_systems:sweep:builds)
foreach(probe ${layer_probes})
  string(REPLACE ":" ";" probe ${probe})
  list(GET probe 0 file)
  list(GET probe 1 layer)
  list(GET probe 2 expect)
  add_library(layer_probe_${file} OBJECT EXCLUDE_FROM_ALL layers/${file}.cpp)
  target_link_libraries(layer_probe_${file} PRIVATE hybridlearn_${layer})
  add_test(NAME layers.${file} COMMAND ${CMAKE_COMMAND} --build ${CMAKE_BINARY_DIR} --target layer_probe_${file})
  # Serial: each runs ninja in this build tree, which must not run twice at once.
  set_tests_properties(layers.${file} PROPERTIES RUN_SERIAL TRUE)
  if(expect STREQUAL "fails")
    set_tests_properties(layers.${file} PROPERTIES WILL_FAIL TRUE)
  endif()
endforeach()

# train is a one-point sweep: identical rows for every system x mode (tests/cli/train_is_sweep.sh).
add_test(NAME cli.train_is_sweep COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/train_is_sweep.sh ${HL}
         ${CMAKE_CURRENT_BINARY_DIR}/train_is_sweep)
set_tests_properties(cli.train_is_sweep PROPERTIES PASS_REGULAR_EXPRESSION "train is a sweep: 12 passed, 0 failed" TIMEOUT 300)
# The key tables in docs/sweeps.md are `hybridlearn help keys`, word for word.
add_test(NAME docs.keys COMMAND bash -c "diff <('${HL}' help keys) <(sed -n '/<!-- keys:begin/,/<!-- keys:end/{//!p}' '${PROJECT_SOURCE_DIR}/docs/sweeps.md') && echo 'docs agree with the schema'")
set_tests_properties(docs.keys PROPERTIES PASS_REGULAR_EXPRESSION "docs agree with the schema")
# ... and its results table is `hybridlearn help columns` (the result list, core/result.hpp).
add_test(NAME docs.columns COMMAND bash -c "diff <('${HL}' help columns) <(sed -n '/<!-- columns:begin/,/<!-- columns:end/{//!p}' '${PROJECT_SOURCE_DIR}/docs/sweeps.md') && echo 'docs agree with the result list'")
set_tests_properties(docs.columns PROPERTIES PASS_REGULAR_EXPRESSION "docs agree with the result list")
# No flag value silently means "the default"; a mode a subcommand cannot run is refused by name;
# a key of another system is refused by name.
cli_fails(max_hits_zero "--max-hits: must be >= 1, got 0" train --max-hits 0)
cli_fails(controllers_zero "--controllers: must be >= 1, got 0" train --controllers 0)
cli_fails(foreign_system_flag "--links: unknown key for system 'brockett'" train --system brockett --links 5)
cli_fails(robot_adaptive "--mode: 'adaptive' is not supported by robot \\(supported: value, literal\\)" robot --port /dev/null --mode adaptive)
cli_test(help_keys "\\| `learner.alpha` \\| real \\| 0.75 \\|" help keys)

# import hybridlearn (python/module.cpp) under Debian's pytest, against the CLI.
if(HYBRIDLEARN_HAVE_PYTHON)
  add_test(NAME python.pytest COMMAND ${Python_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/python)
  set_tests_properties(python.pytest PROPERTIES TIMEOUT 600
    ENVIRONMENT "PYTHONPATH=${CMAKE_BINARY_DIR}/python;HL_CLI=$<TARGET_FILE:hybridlearn_cli>")
endif()
