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
)
target_include_directories(hybridlearn_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(hybridlearn_tests PRIVATE hybridlearn GTest::gtest_main hybridlearn_warnings
                      SUNDIALS::cvode_shared SUNDIALS::nvecserial_shared SUNDIALS::sunnonlinsolfixedpoint_shared)
gtest_discover_tests(hybridlearn_tests DISCOVERY_TIMEOUT 60)
