# quadftc-campaign: the fault campaign (docs/reproduction.md, campaign section). The runs are
# sim::ClosedLoop; this target builds the grid, runs it on a thread pool and writes JSON.
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(Threads REQUIRED)
add_executable(quadftc-campaign main.cpp)
target_include_directories(quadftc-campaign PRIVATE ${PROJECT_SOURCE_DIR}/tools/common)
target_link_libraries(quadftc-campaign PRIVATE quadftc::sim CLI11::CLI11 nlohmann_json::nlohmann_json Threads::Threads)
quadftc_strict_warnings(quadftc-campaign)
# Minutes of simulated flight per grid: optimised in Debug too (asserts stay on).
target_compile_options(quadftc-campaign PRIVATE $<$<CONFIG:Debug>:-O2>)

if(QUADFTC_BUILD_TESTS)
  find_package(Python3 COMPONENTS Interpreter)
  set(campaign_out ${CMAKE_CURRENT_BINARY_DIR}/ctest_out)
  add_test(NAME campaign_smoke
    COMMAND quadftc-campaign --grid smoke --out ${campaign_out}/smoke --jobs 2 --series)
  if(Python3_Interpreter_FOUND)
    # Fields present, finite where they must be, and consistent (not the issue's targets).
    add_test(NAME campaign_smoke_fields
      COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/check_campaign.py ${campaign_out}/smoke/campaign.json)
    set_tests_properties(campaign_smoke_fields PROPERTIES DEPENDS campaign_smoke)
    # The same grid with the filter given the plant's acceleration (--aided-attitude).
    add_test(NAME campaign_smoke_aided
      COMMAND quadftc-campaign --grid smoke --out ${campaign_out}/smoke_aided --jobs 2 --aided-attitude)
    add_test(NAME campaign_smoke_aided_fields
      COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/check_campaign.py
              ${campaign_out}/smoke_aided/campaign.json --aided)
    set_tests_properties(campaign_smoke_aided_fields PROPERTIES DEPENDS campaign_smoke_aided)
  endif()
  add_test(NAME campaign_bad_grid COMMAND quadftc-campaign --grid huge --out ${campaign_out}/bad)
  set_tests_properties(campaign_bad_grid PROPERTIES WILL_FAIL TRUE)
endif()
