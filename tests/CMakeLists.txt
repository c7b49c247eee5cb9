find_package(GTest REQUIRED)

# suspcal_add_test(NAME [PRIVATE_CERES] [LONG test...] [STUDY test...] [LINK lib...])
#
# NAME.cc as one test program, run by ctest as one process per label so that a file's
# shared fixtures are built once:
#   NAME        its unit tests (label unit): fast and focused, run in both passes;
#   NAME.long   the tests named LONG (label long): whole 10-minute records or several
#               fits, run in the Release pass only;
#   NAME.study  the tests named STUDY (label study): Monte Carlo over many records, not
#               in CI; scripts/run_studies.sh runs them.
# Test names are gtest patterns ("Suite.Name" or "Suite.*").
function(suspcal_add_test name)
  cmake_parse_arguments(PARSE_ARGV 1 arg "PRIVATE_CERES" "" "LONG;STUDY;LINK")
  add_executable(${name} ${name}.cc)
  target_link_libraries(${name} PRIVATE suspcal suspcal_problems GTest::gtest_main
                        nlohmann_json::nlohmann_json suspcal_warnings ${arg_LINK})
  if(SUSPCAL_SANITIZE)
    # The tests' own code under AddressSanitizer alone (the library keeps both): UBSan
    # doubles the build of an Eigen-heavy test file.
    target_compile_options(${name} PRIVATE -fno-sanitize=undefined)
  endif()
  if(arg_PRIVATE_CERES)
    # Residuals and fits of the library's private headers, which include Ceres.
    target_link_libraries(${name} PRIVATE Ceres::ceres)
  endif()
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/tests
                             ${PROJECT_SOURCE_DIR}/src ${PROJECT_SOURCE_DIR})
  set(excluded ${arg_LONG} ${arg_STUDY})
  list(JOIN excluded ":" excluded)
  add_test(NAME ${name} COMMAND ${name} --gtest_filter=-${excluded})
  set_tests_properties(${name} PROPERTIES LABELS unit TIMEOUT 900)
  foreach(label IN ITEMS LONG STUDY)
    if(arg_${label})
      string(TOLOWER ${label} lower)
      list(JOIN arg_${label} ":" filter)
      add_test(NAME ${name}.${lower} COMMAND ${name} --gtest_filter=${filter})
      set_tests_properties(${name}.${lower} PROPERTIES LABELS ${lower} TIMEOUT 1800)
    endif()
  endforeach()
endfunction()

suspcal_add_test(baseline_test LONG Fleet.GeneratesCalibrationsAndABaselineAndResumes)
suspcal_add_test(calibration_test
  LONG Calibration.FindsTheWornDamperOnSimulatedRecords
       Calibration.ReportsTheMirrorAmbiguityWhenShapesCarryNoInformation)
suspcal_add_test(comfort_test)
suspcal_add_test(fault_test)
suspcal_add_test(field_recording_test LONG FieldRecording.*)
suspcal_add_test(identification_test
  LONG SimulatedRecording.*
       Identification.TheVehicleModelStartsTheRefinementWhereSsiFallsShort
       Identification.TheRefinementStartsFromSsisWeakModes
       Identification.WheelSensorsSeparateTheFourHops*
       Identification.HigherRatesGiveTheBodyModesOf100Hz)
suspcal_add_test(information_bound_test)
suspcal_add_test(joint_calibration_test
  LONG JointCalibration.LeavesAWornPartUntiedWithItsOwnEstimate
       JointCalibration.IsMoreAccurateThanSeparateFitsAndEstimatesTheFleet)
suspcal_add_test(modal_test)
suspcal_add_test(model_test)
suspcal_add_test(monitor_test
  LONG MonitorRideBand.SeesAndLocatesAHalfWornDamper MonitorAtSpeed.*
       Monitor.PointsToTheWornCornerAndEstimatesTheLoss Monitor.MinMaxPointsToTheWornCorner
  STUDY Monitor.HealthyRecordsFollowTheirChiSquareDistribution)
suspcal_add_test(recording_test LINK ${SUSPCAL_MATIO_LIBRARY} ZLIB::ZLIB)
target_include_directories(recording_test SYSTEM PRIVATE ${SUSPCAL_MATIO_INCLUDE})
suspcal_add_test(road_delay_test
  LONG RoadDelay.IsFoundAtTwoSpeedsWithinItsSigma RoadDelay.IsNotFoundOnAStandingRecord
       RoadDelay.TheSpectralFitFreesTheDelay RoadDelay.TheSpreadOfASpeedNotQuiteSteadyIsFitted)
suspcal_add_test(road_test)
suspcal_add_test(simulation_test LONG Simulation.TheEquivalentLinearValuesFollowTheForceCurves)
suspcal_add_test(ssi_test)
suspcal_add_test(vehicle_test)
# The verdict tests that simulate and calibrate records are long (under the sanitizers
# they took 33 s of CPU); the hand-made ones are unit tests.
suspcal_add_test(verdict_test LONG Verdict.ARoadRecordWithoutItsSpeedGetsNoVerdict
  Verdict.PotholesAreLeftOutOfTheFit Verdict.TheSuspensionForcesExplainANonlinearCarAtSpeed
  Verdict.AHealthyCarIsHealthyAndAWornDamperIsFoundAlone
  Verdict.AVehicleFileWithTheWrongMassGetsNoVerdict Verdict.AShortRecordNamesTheLengthItNeeds
  Verdict.ChannelsSwappedLeftForRightGetNoVerdict)
suspcal_add_test(modal_residual_test PRIVATE_CERES)
suspcal_add_test(spectral_calibration_test PRIVATE_CERES
  LONG SpectralCalibration.ModelsTheWheelbaseDelayAtSpeed
       SpectralCalibration.FreesTheMassesOfACarWhoseLoadIsNotKnown
       SpectralCalibration.WheelSensorsDetermineEachCornerAndTheTyres
  STUDY SpectralCalibration.SigmaAtSpeedIsTheScatterOverRecords)
suspcal_add_test(modal_refinement_test PRIVATE_CERES
  LONG ModalRefinement.StartsFromTheModelsModesWhenSsiHasNone
       ModalRefinement.TiesTheDelayTermsToTwoTracks
       ModalRefinement.RefinesTheBodyModesAndRemovesSpuriousOnes
       ModalRefinement.KeepsARepeatedPairOfDistinctShapes
       ModalRefinement.DropsAStartModeTheFitMovesOutOfTheBand
       ModalRefinement.ProjectingTheLinearUnknownsGivesTheSameFit)

if(SUSPCAL_BUILD_APPS)
  # The command line end to end: exit statuses, messages, and no half-written files.
  suspcal_add_test(cli_test
    LONG CliMonitor.* Cli.IdentifyPrintsModesAndWritesJson
         Cli.CalibrateAtSpeedFreesTheMassesByDefault Cli.CalibrateFindsTheRoadDelayWithoutASpeed
         Cli.CalibratePrintsTheCornerTableAndWritesJson
         Cli.FleetBaselineAndCalibrateAgainstIt Cli.CalibrateWithoutBodyModesGivesNoVerdict)
  target_compile_definitions(cli_test PRIVATE SUSPCAL_CLI="$<TARGET_FILE:suspcal_cli>"
                             SUSPCAL_DATA="${PROJECT_SOURCE_DIR}/data")
  add_dependencies(cli_test suspcal_cli)
endif()

# ctest starts the tests by decreasing COST, so that a long one is not left running
# alone at the end: seconds on 2 cores, of the sanitized build for the unit tests and
# of the Release build for the long ones.
foreach(cost IN ITEMS cli_test:30 monitor_test:35 spectral_calibration_test:26
                      modal_refinement_test:20 identification_test:10 calibration_test:10
                      cli_test.long:55 identification_test.long:32 monitor_test.long:26
                      verdict_test.long:25 field_recording_test.long:23
                      modal_refinement_test.long:16 road_delay_test.long:10)
  string(REPLACE ":" ";" cost ${cost})
  list(GET cost 0 test)
  list(GET cost 1 seconds)
  if(TEST ${test})
    set_tests_properties(${test} PROPERTIES COST ${seconds})
  endif()
endforeach()

# The installed package works with find_package(suspcal). (Not under the sanitizers: the
# consumer does not link their run-time.)
if(NOT SUSPCAL_SANITIZE)
add_test(NAME install_consumer
         COMMAND ${CMAKE_COMMAND} -DBUILD=${PROJECT_BINARY_DIR}
                 -DSOURCE=${CMAKE_CURRENT_SOURCE_DIR}/install_consumer
                 -DWORK=${CMAKE_CURRENT_BINARY_DIR}/install_consumer_work
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/install_consumer/run.cmake)
set_tests_properties(install_consumer PROPERTIES LABELS unit)
endif()

# The stages' layering (cmake/stages.cmake): compiled in the vehicle stage's view, its
# own and the core's headers are found and a header of the calibration stage above it
# is not.
get_target_property(eigen_includes Eigen3::Eigen INTERFACE_INCLUDE_DIRECTORIES)
get_target_property(json_includes nlohmann_json::nlohmann_json INTERFACE_INCLUDE_DIRECTORIES)
set(vehicle_view ${PROJECT_BINARY_DIR}/stages/vehicle)
set(view_flags -fsyntax-only -std=c++17 -I${vehicle_view}/include -I${vehicle_view}/src)
foreach(dir IN LISTS eigen_includes json_includes)
  if(NOT dir IN_LIST CMAKE_CXX_IMPLICIT_INCLUDE_DIRECTORIES)
    list(APPEND view_flags -isystem ${dir})
  endif()
endforeach()
foreach(check IN ITEMS own_include upward_include)
  add_test(NAME layering.${check}
           COMMAND ${CMAKE_CXX_COMPILER} ${view_flags}
                   ${CMAKE_CURRENT_SOURCE_DIR}/layering/${check}.cc)
  set_tests_properties(layering.${check} PROPERTIES LABELS unit)
endforeach()
set_tests_properties(layering.upward_include PROPERTIES
  PASS_REGULAR_EXPRESSION "suspcal/calibration/calibration.h'?:? ?(No such file|file not found)")
