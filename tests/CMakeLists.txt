find_package(GTest REQUIRED)
include(GoogleTest)

set(SUSPCAL_TESTS
  comfort_test
  fault_test
  modal_test
  model_test
  road_test
  simulation_test
  vehicle_test)
foreach(test IN LISTS SUSPCAL_TESTS)
  add_executable(${test} ${test}.cc)
  target_link_libraries(${test} PRIVATE suspcal GTest::gtest_main suspcal_warnings)
  target_include_directories(${test} PRIVATE ${PROJECT_SOURCE_DIR}/tests)
  gtest_discover_tests(${test} DISCOVERY_TIMEOUT 60)
endforeach()

if(SUSPCAL_BUILD_APPS)
  # The command line, end to end: exit statuses, messages, and no half-written files.
  add_test(NAME cli_test
           COMMAND ${CMAKE_COMMAND} -DSUSPCAL=$<TARGET_FILE:suspcal_cli>
                   -DDATA=${PROJECT_SOURCE_DIR}/data -DWORK=${CMAKE_CURRENT_BINARY_DIR}/cli_work
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/cli_test.cmake)
endif()
