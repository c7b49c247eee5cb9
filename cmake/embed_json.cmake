# Writes a C++ source holding each JSON file of a folder as a string, keyed by its file
# name without extension, returned by `const std::vector<EmbeddedFile>& FUNCTION()`.
# Run with -DOUTPUT=file.cc -DINPUT_DIR=folder -DFUNCTION=name.
file(GLOB INPUTS ${INPUT_DIR}/*.json)
list(SORT INPUTS)
get_filename_component(folder ${INPUT_DIR} NAME)
set(body "// Generated from ${folder} by cmake/embed_json.cmake. Do not edit.\n")
string(APPEND body "#include \"internal/embedded_files.h\"\n\nnamespace suspcal::internal {\n\n")
string(APPEND body "const std::vector<EmbeddedFile>& ${FUNCTION}() {\n")
string(APPEND body "  static const std::vector<EmbeddedFile> kFiles = {\n")
foreach(input IN LISTS INPUTS)
  get_filename_component(name ${input} NAME_WE)
  file(READ ${input} text)
  string(APPEND body "      {\"${name}\", R\"suspcal_json(${text})suspcal_json\"},\n")
endforeach()
string(APPEND body "  };\n  return kFiles;\n}\n\n}  // namespace suspcal::internal\n")
file(WRITE ${OUTPUT} "${body}")
