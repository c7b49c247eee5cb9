# libFuzzer targets of suspcal's readers (docs/fuzzing.md): each fuzz_NAME takes the
# fuzzer's bytes as one kind of input file. Built with clang in the sanitized build
# (SUSPCAL_FUZZ needs SUSPCAL_SANITIZE); ctest runs each for a few seconds from its
# seed corpus in corpus/NAME (label fuzz), and scripts/fuzz.sh runs them longer.
set(SUSPCAL_FUZZ_SECONDS 8 CACHE STRING "Seconds of each fuzz target's run under ctest")

# An allocation above 2 GB fails (new throws, malloc returns null) instead of ending
# the run: libmatio allocates what a malformed header claims before it reads it (4.9 GB
# for one dims tag seen, fuzz/corpus/recording_mat/oversized_dims_tag.mat), which the
# tool's lazily mapped memory never touches.
set(SUSPCAL_FUZZ_ASAN_OPTIONS "allocator_may_return_null=1:max_allocation_size_mb=2048")

# suspcal_add_fuzzer(NAME SOURCE [DEFINES def...])
function(suspcal_add_fuzzer name source)
  cmake_parse_arguments(PARSE_ARGV 2 arg "" "" "DEFINES")
  add_executable(fuzz_${name} ${source})
  target_compile_definitions(fuzz_${name} PRIVATE ${arg_DEFINES})
  target_compile_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  target_include_directories(fuzz_${name} PRIVATE ${PROJECT_SOURCE_DIR})
  target_link_libraries(fuzz_${name} PRIVATE suspcal suspcal_warnings)
  # New inputs go to the build tree; the seeds in the repository are only read.
  set(work ${CMAKE_CURRENT_BINARY_DIR}/${name})
  file(MAKE_DIRECTORY ${work}/corpus)
  add_test(NAME fuzz.${name}
           COMMAND fuzz_${name} -max_total_time=${SUSPCAL_FUZZ_SECONDS} -seed=1
                   -timeout=25 -rss_limit_mb=2560 -print_final_stats=1
                   -artifact_prefix=${work}/ ${work}/corpus
                   ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name})
  set_tests_properties(fuzz.${name} PROPERTIES LABELS fuzz TIMEOUT 300
                       ENVIRONMENT "ASAN_OPTIONS=${SUSPCAL_FUZZ_ASAN_OPTIONS}")
endfunction()

suspcal_add_fuzzer(recording_csv recording_fuzzer.cc)
suspcal_add_fuzzer(recording_mat recording_fuzzer.cc DEFINES SUSPCAL_FUZZ_MAT)
suspcal_add_fuzzer(vehicle vehicle_fuzzer.cc)
suspcal_add_fuzzer(layout layout_fuzzer.cc)
suspcal_add_fuzzer(baseline baseline_fuzzer.cc)
suspcal_add_fuzzer(calibration calibration_fuzzer.cc)
suspcal_add_fuzzer(monitor_reference monitor_reference_fuzzer.cc)
