find_package(GTest REQUIRED)
include(GoogleTest)

set(SUSPCAL_TESTS
  baseline_test
  calibration_test
  comfort_test
  fault_test
  joint_calibration_test
  identification_test
  information_bound_test
  modal_test
  model_test
  monitor_test
  recording_test
  road_test
  simulation_test
  ssi_test
  vehicle_test)
foreach(test IN LISTS SUSPCAL_TESTS)
  add_executable(${test} ${test}.cc)
  target_link_libraries(${test} PRIVATE suspcal suspcal_problems GTest::gtest_main
                        nlohmann_json::nlohmann_json
                        suspcal_warnings)
  target_include_directories(${test} PRIVATE ${PROJECT_SOURCE_DIR}/tests ${PROJECT_SOURCE_DIR}/src
                             ${PROJECT_SOURCE_DIR})
  if(test STREQUAL identification_test)
    # The SimulatedRecording tests share one identification of one record (a static in
    # the fixture): one process for them all computes it once, not three times.
    gtest_discover_tests(${test} DISCOVERY_TIMEOUT 60 TEST_FILTER "-SimulatedRecording.*")
    add_test(NAME SimulatedRecording.All COMMAND ${test} --gtest_filter=SimulatedRecording.*)
  else()
    gtest_discover_tests(${test} DISCOVERY_TIMEOUT 60)
  endif()
endforeach()

# The residuals of problems/ and what fits them (private headers that include Ceres):
# the modal and spectral calibrations and the refinement of identified modes.
foreach(test modal_residual_test spectral_calibration_test modal_refinement_test)
  add_executable(${test} ${test}.cc)
  target_link_libraries(${test} PRIVATE suspcal suspcal_problems Ceres::ceres GTest::gtest_main
                        suspcal_warnings)
  target_include_directories(${test} PRIVATE ${PROJECT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/src
                             ${PROJECT_SOURCE_DIR}/tests)
  gtest_discover_tests(${test} DISCOVERY_TIMEOUT 60)
endforeach()

if(SUSPCAL_BUILD_APPS)
  # The command line end to end: exit statuses, messages, and no half-written files.
  add_executable(cli_test cli_test.cc)
  target_link_libraries(cli_test PRIVATE GTest::gtest_main nlohmann_json::nlohmann_json
                        suspcal_warnings)
  target_compile_definitions(cli_test PRIVATE SUSPCAL_CLI="$<TARGET_FILE:suspcal_cli>"
                             SUSPCAL_DATA="${PROJECT_SOURCE_DIR}/data")
  add_dependencies(cli_test suspcal_cli)
  gtest_discover_tests(cli_test DISCOVERY_TIMEOUT 60)
endif()

# The installed package works with find_package(suspcal). (Not under the sanitizers: the
# consumer does not link their run-time.)
if(NOT SUSPCAL_SANITIZE)
add_test(NAME install_consumer
         COMMAND ${CMAKE_COMMAND} -DBUILD=${PROJECT_BINARY_DIR}
                 -DSOURCE=${CMAKE_CURRENT_SOURCE_DIR}/install_consumer
                 -DWORK=${CMAKE_CURRENT_BINARY_DIR}/install_consumer_work
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/install_consumer/run.cmake)
endif()
