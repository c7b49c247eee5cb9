find_package(benchmark REQUIRED)
foreach(bench simulation_benchmark identification_benchmark calibration_benchmark)
  add_executable(${bench} ${bench}.cc)
  target_link_libraries(${bench} PRIVATE suspcal suspcal_problems benchmark::benchmark suspcal_warnings)
  target_include_directories(${bench} PRIVATE ${PROJECT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/src)
endforeach()
# Its residual header includes Ceres.
target_link_libraries(calibration_benchmark PRIVATE Ceres::ceres)

# Accuracy study (a plain program: many seeds, prints Markdown tables).
add_executable(identification_accuracy identification_accuracy.cc)
target_link_libraries(identification_accuracy PRIVATE suspcal suspcal_problems fmt::fmt suspcal_warnings)
target_include_directories(identification_accuracy PRIVATE ${PROJECT_SOURCE_DIR}
                           ${PROJECT_SOURCE_DIR}/src)

add_executable(calibration_accuracy calibration_accuracy.cc)
target_link_libraries(calibration_accuracy PRIVATE suspcal suspcal_problems fmt::fmt Threads::Threads
                      suspcal_warnings)
target_include_directories(calibration_accuracy PRIVATE ${PROJECT_SOURCE_DIR}
                           ${PROJECT_SOURCE_DIR}/src)

# Detection performance of calibrate + baseline and of monitor over a fleet (a plain program).
add_executable(fault_detection fault_detection.cc)
target_link_libraries(fault_detection PRIVATE suspcal suspcal_problems fmt::fmt Threads::Threads suspcal_warnings)
target_include_directories(fault_detection PRIVATE ${PROJECT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/src)

# The subspace test over seeds (a plain program).
add_executable(monitor_study monitor_study.cc)
target_link_libraries(monitor_study PRIVATE suspcal suspcal_problems Threads::Threads suspcal_warnings)
target_include_directories(monitor_study PRIVATE ${PROJECT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/src)

# The joint fleet fit against separate fits, and its scaling (a plain program).
add_executable(joint_fleet joint_fleet.cc)
target_link_libraries(joint_fleet PRIVATE suspcal suspcal_problems fmt::fmt nlohmann_json::nlohmann_json
                      suspcal_warnings)
target_include_directories(joint_fleet PRIVATE ${PROJECT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/src)

# The Cramér-Rao bound of the per-corner parameters (a plain program).
add_executable(information_bound information_bound.cc)
target_link_libraries(information_bound PRIVATE suspcal suspcal_problems fmt::fmt suspcal_warnings)

# The subspace test's power against its residual's information (a plain program).
add_executable(monitor_power monitor_power.cc)
target_link_libraries(monitor_power PRIVATE suspcal suspcal_problems fmt::fmt Threads::Threads suspcal_warnings)
target_include_directories(monitor_power PRIVATE ${PROJECT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/src)

# The verdict's adequacy test and verdicts over seeds (a plain program).
add_executable(verdict_study verdict_study.cc)
target_link_libraries(verdict_study PRIVATE suspcal suspcal_problems fmt::fmt Threads::Threads suspcal_warnings)
target_include_directories(verdict_study PRIVATE ${PROJECT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/src)

# Which sensors a calibration needs: one IMU against four body accelerometers.
add_executable(sensor_sets sensor_sets.cc)
target_link_libraries(sensor_sets PRIVATE suspcal suspcal_problems fmt::fmt Threads::Threads
                      suspcal_warnings)
target_include_directories(sensor_sets PRIVATE ${PROJECT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/src)

# The road's delay found from the record, against the simulated truth (a plain program).
add_executable(road_delay road_delay.cc)
target_link_libraries(road_delay PRIVATE suspcal suspcal_problems fmt::fmt suspcal_warnings)
target_include_directories(road_delay PRIVATE ${PROJECT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/src)

# The wheel hops identify finds with wheel-hub accelerometers (a plain program).
add_executable(wheel_hops wheel_hops.cc)
target_link_libraries(wheel_hops PRIVATE suspcal fmt::fmt suspcal_warnings)
target_include_directories(wheel_hops PRIVATE ${PROJECT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/src)
