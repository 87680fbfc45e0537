find_package(GTest REQUIRED)
include(GoogleTest)
add_executable(hybridlearn_tests
  core/batch_test.cpp
  core/boundary_set_test.cpp
  core/controller_set_test.cpp
  core/learner_test.cpp
  core/polytope_test.cpp
  core/rng_test.cpp
  core/brockett_test.cpp
  kernels/brockett_kernel_test.cpp
  integrators/cvode_session_test.cpp
  integrators/integrator_agreement_test.cpp
  integrators/dopri_test.cpp
  core/trainer_test.cpp
  core/serpent_test.cpp
  kernels/serpent_kernel_test.cpp
  kernels/sincos_test.cpp
  core/scooter_test.cpp
)
target_include_directories(hybridlearn_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(hybridlearn_tests PRIVATE hybridlearn GTest::gtest_main hybridlearn_warnings
                      SUNDIALS::cvode_shared SUNDIALS::nvecserial_shared SUNDIALS::sunnonlinsolfixedpoint_shared)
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
cli_test(train_default "converged after [0-9]+ iterations; greedy rate" train)
cli_test(train_serpent "system=serpent links=3 .*greedy rate" train --system serpent --links 3 --max-hits 3000 --post-hits 100)
cli_test(train_scooter "system=scooter direction=forward .*greedy rate .* cm/s" train --system scooter --max-hits 3000 --post-hits 100)
cli_test(train_scooter_backward "system=scooter direction=backward .*greedy rate" train --system scooter --direction backward --max-hits 3000 --post-hits 100)
cli_fails(unknown_direction "--direction" train --system scooter --direction sideways)
cli_fails(controllers_not_multiple_of_8 "--controllers: k must be a positive multiple of 8" train --controllers 30)
cli_fails(too_few_boundaries "--boundaries: .*at least n_I \\+ 1 = 3" train --boundaries 2)
cli_fails(nan_alpha "alpha: must be in \\(0, 1\\]" train --alpha nan)
cli_fails(gamma_out_of_range "gamma: must be in \\[0, 1\\)" train --gamma 1)
cli_fails(unknown_mode "--mode" train --mode greedy)
cli_fails(unknown_flag "--bogus" train --bogus 1)
cli_fails(non_numeric "--seed" train --seed banana)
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
