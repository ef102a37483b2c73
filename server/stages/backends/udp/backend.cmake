# The `udp` stage backend: a far side behind the hardware-in-the-loop protocol (server/hil).
option(PEALAB_STAGE_UDP "Stage backend 'udp': the UDP hardware-in-the-loop link" ON)
if(PEALAB_STAGE_UDP)
  pealab_stage_backend(udp SOURCES
    ${CMAKE_CURRENT_LIST_DIR}/udp_backend.cpp
    ${CMAKE_CURRENT_LIST_DIR}/udp_stage_io.cpp)
endif()
