cmake_minimum_required(VERSION 3.20)
project(suspcal VERSION 0.1.0 LANGUAGES CXX)

# Options follow fmt's habit: prefixed, defaulting to "is this the top-level project".
if(CMAKE_SOURCE_DIR STREQUAL PROJECT_SOURCE_DIR)
  set(SUSPCAL_MASTER_PROJECT ON)
else()
  set(SUSPCAL_MASTER_PROJECT OFF)
endif()
option(SUSPCAL_BUILD_TESTS "Build the GoogleTest suite" ${SUSPCAL_MASTER_PROJECT})
option(SUSPCAL_BUILD_BENCHMARKS "Build the Google Benchmark programs" ${SUSPCAL_MASTER_PROJECT})
option(SUSPCAL_BUILD_APPS "Build the suspcal command-line tool" ON)
option(SUSPCAL_WERROR "Treat compiler warnings as errors" OFF)
option(SUSPCAL_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(SUSPCAL_FUZZ "Build the libFuzzer targets of the readers (clang, with SUSPCAL_SANITIZE)" OFF)
option(SUSPCAL_PRECOMPILED_HEADERS "Precompile the library stages' common headers (Eigen, fmt, nlohmann-json)" ON)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# Every dependency is a Debian 12 package; nothing is downloaded at build time.
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(Ceres 2.1 REQUIRED)
find_package(NLopt 2.7 REQUIRED)
find_package(nlohmann_json 3.11 REQUIRED)
find_package(fmt 9 REQUIRED)
find_package(Threads REQUIRED)
find_package(ZLIB REQUIRED)

add_library(suspcal_warnings INTERFACE)
target_compile_options(suspcal_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow
                       $<$<BOOL:${SUSPCAL_WERROR}>:-Werror>)
if(SUSPCAL_SANITIZE)
  # UBSan's object-size and null checks repeat what AddressSanitizer reports (an access
  # out of bounds or at address 0), and with pointer-overflow they cost a fifth of the
  # sanitized build of an Eigen-heavy file: left to ASan.
  target_compile_options(suspcal_warnings INTERFACE -fsanitize=address,undefined
                         -fno-sanitize=object-size,null,pointer-overflow
                         -fno-omit-frame-pointer -fno-sanitize-recover=all)
  target_link_options(suspcal_warnings INTERFACE -fsanitize=address,undefined)
endif()

include(cmake/stages.cmake)
include(cmake/embedded_files.cmake)

# The shipped vehicles are compiled into the library so that `--vehicle reference` works
# from any directory and after installation.
suspcal_embed_json(data/vehicles ShippedVehicles shipped_vehicles SHIPPED_VEHICLES_SOURCE)

# The pipeline's stages, from the bottom up (docs/architecture.md).
suspcal_add_stage(core SOURCES
  src/error.cc
  src/internal/atomic_file.cc
  src/internal/json_io.cc
  src/internal/statistics.cc)
suspcal_add_stage(vehicle SOURCES
  src/vehicle/fault.cc
  src/vehicle/layout.cc
  src/vehicle/modal.cc
  src/vehicle/mode_pairing.cc
  src/vehicle/model.cc
  src/vehicle/parameters.cc
  src/vehicle/vehicle.cc
  src/vehicle/vehicle_io.cc
  src/vehicle/internal/assignment.cc
  ${SHIPPED_VEHICLES_SOURCE})
suspcal_add_stage(recording DEPENDS vehicle SOURCES
  src/recording/correlation.cc
  src/recording/preprocessing.cc
  src/recording/mat_recording.cc
  src/recording/recording.cc
  src/recording/recording_info.cc
  src/recording/recording_reader.cc
  src/recording/spectrum.cc
  src/recording/transients.cc
  src/recording/internal/columns.cc
  src/recording/internal/csv_source.cc
  src/recording/internal/mat_structure.cc
  src/recording/internal/record_json.cc
  src/recording/internal/resampler.cc)
# MATLAB files through libmatio (v7.3 through its HDF5 support).
find_library(SUSPCAL_MATIO_LIBRARY matio REQUIRED)
find_path(SUSPCAL_MATIO_INCLUDE matio.h REQUIRED)
target_include_directories(suspcal_recording SYSTEM PRIVATE ${SUSPCAL_MATIO_INCLUDE})
suspcal_add_stage(simulation DEPENDS recording SOURCES
  src/simulation/comfort.cc
  src/simulation/logger.cc
  src/simulation/road.cc
  src/simulation/simulated_record.cc
  src/simulation/simulation.cc
  src/simulation/internal/vehicle_spectrum.cc
  src/simulation/internal/whittle.cc)
suspcal_add_stage(identification DEPENDS recording SOURCES
  src/identification/identification.cc
  src/identification/identification_io.cc
  src/identification/modal_refinement.cc
  src/identification/ssi.cc
  src/identification/internal/hessenberg_qr.cc
  src/identification/internal/modal_spectrum_residual.cc
  src/identification/internal/projected_modal_spectrum_residual.cc
  src/identification/internal/ssi_core.cc)
suspcal_add_stage(calibration DEPENDS identification simulation SOURCES
  src/calibration/adequacy.cc
  src/calibration/calibrate_recording.cc
  src/calibration/calibration.cc
  src/calibration/information_bound.cc
  src/calibration/road_delay.cc
  src/calibration/spectral_calibration.cc
  src/calibration/speed_stretches.cc
  src/calibration/internal/estimates.cc
  src/calibration/internal/modal_residual.cc
  src/calibration/internal/spectral_residual.cc)
suspcal_add_stage(health DEPENDS calibration SOURCES
  src/health/baseline.cc
  src/health/baseline_io.cc
  src/health/calibration_io.cc
  src/health/health.cc
  src/health/internal/verdict.cc)
suspcal_add_stage(fleet DEPENDS health SOURCES
  src/fleet/fleet.cc
  src/fleet/fleet_io.cc
  src/fleet/joint_calibration.cc
  src/fleet/internal/random_effect_residual.cc)
suspcal_add_stage(monitor DEPENDS simulation SOURCES
  src/monitor/change_location.cc
  src/monitor/distributions.cc
  src/monitor/monitor.cc
  src/monitor/monitor_io.cc
  src/monitor/multi_order.cc
  src/monitor/speed_shift.cc
  src/monitor/subspace_test.cc
  src/monitor/internal/hankel.cc
  src/monitor/internal/model_correlations.cc
  src/monitor/internal/model_hankel.cc)

if(SUSPCAL_FUZZ)
  if(NOT SUSPCAL_SANITIZE OR NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "SUSPCAL_FUZZ needs clang and SUSPCAL_SANITIZE")
  endif()
  # Coverage feedback from the code that parses input files (fuzz/CMakeLists.txt).
  set_source_files_properties(
    src/internal/json_io.cc src/vehicle/layout.cc src/vehicle/vehicle.cc
    src/vehicle/vehicle_io.cc src/recording/mat_recording.cc
    src/recording/recording_info.cc src/recording/recording_reader.cc
    src/recording/internal/columns.cc src/recording/internal/csv_source.cc
    src/recording/internal/mat_structure.cc
    src/recording/internal/resampler.cc src/recording/transients.cc
    src/health/baseline_io.cc src/health/calibration_io.cc src/monitor/monitor_io.cc
    PROPERTIES COMPILE_OPTIONS -fsanitize=fuzzer-no-link SKIP_PRECOMPILE_HEADERS ON)
endif()

get_property(stages GLOBAL PROPERTY SUSPCAL_STAGES)
set(stage_objects)
foreach(stage IN LISTS stages)
  list(APPEND stage_objects $<TARGET_OBJECTS:suspcal_${stage}>)
endforeach()
add_library(suspcal ${stage_objects})
add_library(suspcal::suspcal ALIAS suspcal)
target_include_directories(suspcal
  PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
target_link_libraries(suspcal
  PUBLIC Eigen3::Eigen
  PRIVATE Ceres::ceres ${NLOPT_LIBRARIES} nlohmann_json::nlohmann_json fmt::fmt
          ${SUSPCAL_MATIO_LIBRARY} ZLIB::ZLIB Threads::Threads)
set_target_properties(suspcal PROPERTIES POSITION_INDEPENDENT_CODE ON LINKER_LANGUAGE CXX)

# The named calibration problems above the library: the problem instances (compiled in,
# so that `simulate --problem NAME` works anywhere) and the record harnesses of the
# tests, the benchmarks and the tool. The library never uses them.
suspcal_embed_json(problems/instances ProblemInstanceFiles problem_instances
                   PROBLEM_INSTANCES_SOURCE)
add_library(suspcal_problems STATIC problems/problem_instance.cc ${PROBLEM_INSTANCES_SOURCE})
target_include_directories(suspcal_problems PUBLIC ${PROJECT_SOURCE_DIR}
                           PRIVATE ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(suspcal_problems PUBLIC suspcal
                      PRIVATE nlohmann_json::nlohmann_json fmt::fmt suspcal_warnings)

if(SUSPCAL_BUILD_APPS)
  find_package(CLI11 2.1 REQUIRED)
  add_executable(suspcal_cli
    apps/calibrate_command.cc
    apps/files.cc
    apps/fleet_commands.cc
    apps/monitor_command.cc
    apps/identify_command.cc
    apps/main.cc
    apps/modes_command.cc
    apps/simulate_command.cc)
  set_target_properties(suspcal_cli PROPERTIES OUTPUT_NAME suspcal)
  if(SUSPCAL_SANITIZE)
    target_compile_options(suspcal_cli PRIVATE -O0)  # parse-call-print: as the tests
  endif()
  target_include_directories(suspcal_cli PRIVATE ${PROJECT_SOURCE_DIR})
  target_link_libraries(suspcal_cli PRIVATE suspcal suspcal_problems CLI11::CLI11 fmt::fmt
                        suspcal_warnings)
endif()

if(SUSPCAL_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

if(SUSPCAL_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()

if(SUSPCAL_FUZZ)
  add_subdirectory(fuzz)
endif()

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
install(TARGETS suspcal EXPORT suspcalTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/suspcal DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
if(SUSPCAL_BUILD_APPS)
  install(TARGETS suspcal_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()
install(EXPORT suspcalTargets NAMESPACE suspcal::
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/suspcal)
configure_package_config_file(cmake/suspcalConfig.cmake.in
  ${PROJECT_BINARY_DIR}/suspcalConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/suspcal)
write_basic_package_version_file(${PROJECT_BINARY_DIR}/suspcalConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/suspcalConfig.cmake
              ${PROJECT_BINARY_DIR}/suspcalConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/suspcal)
