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

add_library(suspcal_warnings INTERFACE)
target_compile_options(suspcal_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow
                       $<$<BOOL:${SUSPCAL_WERROR}>:-Werror>)
if(SUSPCAL_SANITIZE)
  target_compile_options(suspcal_warnings INTERFACE -fsanitize=address,undefined
                         -fno-omit-frame-pointer -fno-sanitize-recover=all)
  target_link_options(suspcal_warnings INTERFACE -fsanitize=address,undefined)
endif()

# The shipped vehicles and the calibration problem instances are compiled into the
# library so that `--vehicle reference` and instance names work from any directory and
# after installation.
set(SUSPCAL_GENERATED_SOURCES)
foreach(embedded IN ITEMS "data/vehicles;ShippedVehicles;shipped_vehicles"
                          "problems/instances;ProblemInstanceFiles;problem_instances")
  list(GET embedded 0 folder)
  list(GET embedded 1 function)
  list(GET embedded 2 stem)
  file(GLOB files CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/${folder}/*.json)
  set(output ${PROJECT_BINARY_DIR}/generated/${stem}.cc)
  add_custom_command(
    OUTPUT ${output}
    COMMAND ${CMAKE_COMMAND} -DOUTPUT=${output} -DINPUT_DIR=${PROJECT_SOURCE_DIR}/${folder}
            -DFUNCTION=${function} -P ${PROJECT_SOURCE_DIR}/cmake/embed_json.cmake
    DEPENDS ${files} ${PROJECT_SOURCE_DIR}/cmake/embed_json.cmake
    COMMENT "Embedding ${folder}" VERBATIM)
  list(APPEND SUSPCAL_GENERATED_SOURCES ${output})
endforeach()

add_library(suspcal
  src/baseline.cc
  src/calibration.cc
  src/comfort.cc
  src/correlation.cc
  src/error.cc
  src/fault.cc
  src/fleet.cc
  src/health.cc
  src/identification.cc
  src/information_bound.cc
  src/layout.cc
  src/modal.cc
  src/modal_refinement.cc
  src/monitor.cc
  src/monitor_reference_io.cc
  src/preprocessing.cc
  src/model.cc
  src/recording.cc
  src/recording_reader.cc
  src/road.cc
  src/simulation.cc
  src/spectral_calibration.cc
  src/spectrum.cc
  src/ssi.cc
  src/ssi_core.cc
  src/vehicle.cc
  src/joint_calibration.cc
  src/internal/assignment.cc
  src/internal/atomic_file.cc
  src/internal/hessenberg_qr.cc
  src/internal/json_io.cc
  src/internal/model_correlations.cc
  src/internal/vehicle_spectrum.cc
  src/internal/whittle.cc
  problems/modal_residual.cc
  problems/modal_spectrum_residual.cc
  problems/problem_instance.cc
  problems/projected_modal_spectrum_residual.cc
  problems/random_effect_residual.cc
  problems/spectral_residual.cc
  ${SUSPCAL_GENERATED_SOURCES})
add_library(suspcal::suspcal ALIAS suspcal)
target_include_directories(suspcal
  PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>
  PRIVATE ${PROJECT_SOURCE_DIR}/src ${PROJECT_SOURCE_DIR})
target_link_libraries(suspcal
  PUBLIC Eigen3::Eigen
  PRIVATE Ceres::ceres ${NLOPT_LIBRARIES} nlohmann_json::nlohmann_json fmt::fmt
          $<BUILD_INTERFACE:suspcal_warnings>)
set_target_properties(suspcal PROPERTIES POSITION_INDEPENDENT_CODE ON)

if(SUSPCAL_BUILD_APPS)
  find_package(CLI11 2.1 REQUIRED)
  add_executable(suspcal_cli
    apps/calibrate_command.cc
    apps/fleet_commands.cc
    apps/monitor_command.cc
    apps/identify_command.cc
    apps/main.cc
    apps/modes_command.cc
    apps/simulate_command.cc)
  set_target_properties(suspcal_cli PROPERTIES OUTPUT_NAME suspcal)
  target_include_directories(suspcal_cli PRIVATE ${PROJECT_SOURCE_DIR})
  target_link_libraries(suspcal_cli PRIVATE suspcal CLI11::CLI11 fmt::fmt suspcal_warnings)
endif()

if(SUSPCAL_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

if(SUSPCAL_BUILD_BENCHMARKS)
  add_subdirectory(bench)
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
