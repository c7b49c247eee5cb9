# The library's pipeline stages (docs/architecture.md). Each stage is an object library
# compiled against a view of the source tree that holds its own headers and those of
# the stages below it, and nothing else: an include of a stage above it does not
# compile. The stages' objects make the one `suspcal` library.
#
#   suspcal_add_stage(NAME [DEPENDS stage...] SOURCES file...)
#
# `core` (suspcal/error.h and src/internal/) is below every stage. DEPENDS names the
# stages directly below; the view holds their closure.

# A symbolic link at `link` to `target`, replacing a link left by an earlier configure
# (removing a link never touches what it points to).
function(suspcal_link target link)
  if(IS_SYMLINK ${link})
    file(REMOVE ${link})
  endif()
  file(CREATE_LINK ${target} ${link} SYMBOLIC)
endfunction()

function(suspcal_stage_view stage)
  set(view ${PROJECT_BINARY_DIR}/stages/${stage})
  file(MAKE_DIRECTORY ${view}/include/suspcal ${view}/src)
  suspcal_link(${PROJECT_SOURCE_DIR}/include/suspcal/error.h
               ${view}/include/suspcal/error.h)
  suspcal_link(${PROJECT_SOURCE_DIR}/src/internal ${view}/src/internal)
  foreach(seen IN LISTS SUSPCAL_STAGE_CLOSURE_${stage})
    if(NOT seen STREQUAL "core")
      suspcal_link(${PROJECT_SOURCE_DIR}/include/suspcal/${seen}
                   ${view}/include/suspcal/${seen})
      suspcal_link(${PROJECT_SOURCE_DIR}/src/${seen} ${view}/src/${seen})
    endif()
  endforeach()
  set(SUSPCAL_STAGE_VIEW_${stage} ${view} PARENT_SCOPE)
endfunction()

function(suspcal_add_stage stage)
  cmake_parse_arguments(PARSE_ARGV 1 arg "" "" "DEPENDS;SOURCES")
  set(closure ${stage} core)
  foreach(below IN LISTS arg_DEPENDS)
    if(NOT DEFINED SUSPCAL_STAGE_CLOSURE_${below})
      message(FATAL_ERROR "stage ${stage}: stage ${below} must be added before it")
    endif()
    list(APPEND closure ${SUSPCAL_STAGE_CLOSURE_${below}})
  endforeach()
  list(REMOVE_DUPLICATES closure)
  set(SUSPCAL_STAGE_CLOSURE_${stage} ${closure} CACHE INTERNAL "")
  suspcal_stage_view(${stage})
  set(view ${SUSPCAL_STAGE_VIEW_${stage}})
  set_property(GLOBAL APPEND PROPERTY SUSPCAL_STAGES ${stage})
  add_library(suspcal_${stage} OBJECT ${arg_SOURCES})
  target_include_directories(suspcal_${stage} PRIVATE ${view}/include ${view}/src)
  target_link_libraries(suspcal_${stage} PRIVATE Eigen3::Eigen Ceres::ceres
                        ${NLOPT_LIBRARIES} nlohmann_json::nlohmann_json fmt::fmt
                        suspcal_warnings)
  set_target_properties(suspcal_${stage} PROPERTIES POSITION_INDEPENDENT_CODE ON)
  if(SUSPCAL_PRECOMPILED_HEADERS)
    target_precompile_headers(suspcal_${stage} PRIVATE <Eigen/Dense> <fmt/format.h>
                              <nlohmann/json.hpp> <string> <vector> <algorithm>)
  endif()
endfunction()
