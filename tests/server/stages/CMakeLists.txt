pealab_test(hardware_stage_test hardware_stage_test.cpp pealab_server)

pealab_test(stage_registry_test stage_registry_test.cpp pealab_server)

# Backends. comedi: clear errors without a board; comedi_board_test skips (with the reason)
# where /dev/comedi0 is absent.
if(PEALAB_STAGE_COMEDI)
  pealab_test(comedi_stage_io_test backends/comedi_stage_io_test.cpp pealab_server)
endif()
