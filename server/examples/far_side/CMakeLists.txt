# The far side of the hardware-in-the-loop protocol in portable C (far_side.c: C99, freestanding)
# and its POSIX host port (ports/host: UDP, the monotonic clock, pealab's reference plant as the
# "DAC/ADC"). Inside pealab's build the host port is built with the tests and tested against
# `pealab serve --stages`. A lab's own build needs only far_side.c, far_side.h, far_side_port.h
# and a port file of its own: `cmake -S server/examples/far_side -B build-far` builds the library.
cmake_minimum_required(VERSION 3.25)
if(NOT DEFINED PROJECT_NAME)
  project(pealab_far_side LANGUAGES C)
endif()
enable_language(C)

add_library(pealab_far_side STATIC far_side.c)
target_include_directories(pealab_far_side PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
set_target_properties(pealab_far_side PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
# Freestanding: no C library is assumed (a bare-metal toolchain has <stdint.h> and <stddef.h>).
target_compile_options(pealab_far_side PRIVATE -ffreestanding -Wall -Wextra -Wpedantic -Wconversion)

if(TARGET pealab_core)
  add_executable(far_side_host ports/host/port_host.c ports/host/host_plant.cpp)
  target_link_libraries(far_side_host PRIVATE pealab_far_side pealab_core)
  set_source_files_properties(ports/host/port_host.c PROPERTIES COMPILE_OPTIONS "-std=gnu11")
  set_target_properties(far_side_host PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
endif()
