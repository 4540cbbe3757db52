# Each examples/<name>/ with a CMakeLists.txt is a host example. The firmware example lives in
# firmware/ and the desktop tools in tools/. Their tests carry the ctest label `examples`.
set_property(DIRECTORY APPEND PROPERTY LABELS examples)
file(GLOB quadftc_example_dirs LIST_DIRECTORIES true CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*)
foreach(dir IN LISTS quadftc_example_dirs)
  get_filename_component(name ${dir} NAME)
  if(IS_DIRECTORY ${dir} AND EXISTS ${dir}/CMakeLists.txt)
    add_subdirectory(${name})
  endif()
endforeach()
