# Hardware-in-the-loop: the protocol, the UDP link against the in-process emulator, and
# `pealab plantd` as a process (its watchdog when the client stops or is killed with -9).
pealab_test(hil_protocol_test protocol_test.cpp pealab_server)
# Timing: replies on loopback within 20 ms, a 50 ms watchdog, a wait that ends before 2 s.
pealab_test(udp_link_test udp_link_test.cpp pealab_server
  TIMING "UdpLink.DroppedRepliesAreCountedLost:UdpLink.DelayedRepliesAreCountedLateAndTheirSamplesLost:UdpLink.AReplyTimeoutShorterThanTheDeadlineEndsTheWait:UdpLink.WatchdogTakesTheOutputSafeWhenCommandsStop:UdpLink.FreeModeAnswersEveryCommandWithARoundTrip")

pealab_py_test(hil.plantd_watchdog ${CMAKE_CURRENT_SOURCE_DIR}/plantd_test.py
  ENVIRONMENT "PEALAB_BIN=$<TARGET_FILE:pealab>" TIMEOUT 120)

# The hazard table end to end: pealab serve --stages -> a tampering UDP relay -> pealab plantd, one
# ctest per hazard class (hazards_test.py), with careless controller plugins (throw 42, hang).
foreach(kind throw42_create=1 throw42_step=2 hang_step=3)
  string(REPLACE "=" ";" kv ${kind})
  list(GET kv 0 name)
  list(GET kv 1 num)
  add_library(hazard_plugin_${name} MODULE hazard_plugins.cpp)
  target_compile_definitions(hazard_plugin_${name} PRIVATE HAZARD_PLUGIN_KIND=${num})
  target_include_directories(hazard_plugin_${name} PRIVATE ${PROJECT_SOURCE_DIR}/core)
  target_link_libraries(hazard_plugin_${name} PRIVATE Eigen3::Eigen)
  set_target_properties(hazard_plugin_${name} PROPERTIES PREFIX "" CXX_VISIBILITY_PRESET hidden
                        LIBRARY_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/hazard_plugins)
  list(APPEND PEALAB_HAZARD_PLUGIN_TARGETS hazard_plugin_${name})
endforeach()
# Each class is one row of the table (web/docs/guides/real-stages.md, "Hazards").
foreach(hazard FarSideSafe LinkLost AdcRail OverSlew OverVoltage EstopRace Controller ServerCrash)
  add_test(NAME hil.hazard.${hazard} COMMAND Python3::Interpreter -B ${CMAKE_CURRENT_SOURCE_DIR}/hazards_test.py -v ${hazard})
  set_tests_properties(hil.hazard.${hazard} PROPERTIES
    ENVIRONMENT "PEALAB_BIN=$<TARGET_FILE:pealab>;PEALAB_WEB_ROOT=${PROJECT_SOURCE_DIR}/web;PEALAB_HAZARD_PLUGINS=${CMAKE_CURRENT_BINARY_DIR}/hazard_plugins"
    TIMEOUT 300 LABELS server)
endforeach()
# The stage path at everybody's defaults (plantd's 100 ms watchdog, the server's memory locking,
# the walkthrough's stages file): the far side never trips, the run equals the simulation.
add_test(NAME hil.defaults COMMAND Python3::Interpreter -B ${CMAKE_CURRENT_SOURCE_DIR}/defaults_test.py -v)
set_tests_properties(hil.defaults PROPERTIES
  ENVIRONMENT "PEALAB_BIN=$<TARGET_FILE:pealab>;PEALAB_WEB_ROOT=${PROJECT_SOURCE_DIR}/web"
  TIMEOUT 180 LABELS "server;timing")
