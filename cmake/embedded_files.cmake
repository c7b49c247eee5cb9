# suspcal_embed_json(FOLDER FUNCTION STEM OUTPUT_VARIABLE): a generated source that
# holds each JSON file of FOLDER as a string, returned by
# `const std::vector<internal::EmbeddedFile>& FUNCTION()` (cmake/embed_json.cmake); its
# path is set in OUTPUT_VARIABLE.
function(suspcal_embed_json folder function stem output_variable)
  file(GLOB files CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/${folder}/*.json)
  set(output ${PROJECT_BINARY_DIR}/generated/${stem}.cc)
  add_custom_command(
    OUTPUT ${output}
    COMMAND ${CMAKE_COMMAND} -DOUTPUT=${output} -DINPUT_DIR=${PROJECT_SOURCE_DIR}/${folder}
            -DFUNCTION=${function} -P ${PROJECT_SOURCE_DIR}/cmake/embed_json.cmake
    DEPENDS ${files} ${PROJECT_SOURCE_DIR}/cmake/embed_json.cmake
    COMMENT "Embedding ${folder}" VERBATIM)
  set(${output_variable} ${output} PARENT_SCOPE)
endfunction()
