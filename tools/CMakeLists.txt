# Desktop command-line tools: each tools/<name>/ with a CMakeLists.txt is one tool.
# Argument parsing and JSON are Debian's libcli11-dev and nlohmann-json3-dev; only the tools
# use them (the flight target stays Eigen-only).
find_package(CLI11 CONFIG REQUIRED)
find_package(nlohmann_json 3 CONFIG REQUIRED)

# Every test of a tool carries the ctest label `tools` (ctest -L tools).
set_property(DIRECTORY APPEND PROPERTY LABELS tools)

file(GLOB quadftc_tool_dirs LIST_DIRECTORIES true CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*)
foreach(dir IN LISTS quadftc_tool_dirs)
  get_filename_component(name ${dir} NAME)
  if(IS_DIRECTORY ${dir} AND EXISTS ${dir}/CMakeLists.txt)
    add_subdirectory(${name})
  endif()
endforeach()
