# The `comedi` stage backend: DAQ boards through libcomedi (Debian: libcomedi-dev).
option(PEALAB_STAGE_COMEDI "Stage backend 'comedi': DAQ boards through libcomedi" ON)
if(PEALAB_STAGE_COMEDI)
  pkg_check_modules(COMEDI REQUIRED IMPORTED_TARGET comedilib)
  pealab_stage_backend(comedi SOURCES
    ${CMAKE_CURRENT_LIST_DIR}/comedi_backend.cpp
    ${CMAKE_CURRENT_LIST_DIR}/comedi_stage_io.cpp
    LIBRARIES PkgConfig::COMEDI)
endif()
