find_package(GTest REQUIRED)
include(GoogleTest)

# One executable per test file, mirroring the source tree.
function(pealab_test name src)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE ${ARGN} GTest::gtest GTest::gtest_main)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60)
endfunction()

add_subdirectory(core)
add_subdirectory(bench)
add_subdirectory(server/json)
add_subdirectory(server/cli)
add_subdirectory(db)
add_subdirectory(e2e)
