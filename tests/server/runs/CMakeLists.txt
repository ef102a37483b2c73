pealab_test(run_manager_test run_manager_test.cpp pealab_server pealab_db
  TIMING "RunManager.RealtimeIsPacedToTheWallClock:RunManager.ShutdownStopsRunningAndInterruptsQueued")
target_include_directories(run_manager_test PRIVATE ${PROJECT_SOURCE_DIR}/tests)
# Stage runs in process on a test-only backend (tests/server/stages/test_only_backend.cpp: one
# file, registered like a built-in) with misbehaving far sides and controllers. It waits on real
# time (hang limits, e-stop acknowledgement): labelled `timing`.
add_executable(stage_runner_test stage_runner_test.cpp ${PROJECT_SOURCE_DIR}/tests/server/stages/test_only_backend.cpp)
target_link_libraries(stage_runner_test PRIVATE pealab_server pealab_db GTest::gtest GTest::gtest_main)
target_include_directories(stage_runner_test PRIVATE ${PROJECT_SOURCE_DIR}/tests ${PROJECT_SOURCE_DIR}/tests/server/stages)
gtest_discover_tests(stage_runner_test DISCOVERY_TIMEOUT 60 PROPERTIES LABELS "server;timing")
