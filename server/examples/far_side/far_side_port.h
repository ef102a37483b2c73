/* far_side_port.h: the port layer, the only part of the far side a lab writes for its board.
 *
 * far_side.c calls these and nothing else. Implement them once per board (ports/host/ is the POSIX
 * one this repository tests with; its "DAC" and "ADC" are pealab's reference plant). Every function
 * is called from the far side's loop: none may block for longer than it says, and none should
 * allocate. Codes are the converters' raw codes, 0 .. 2^bits - 1; times are nanoseconds on one
 * monotonic clock (any epoch, never set back). */
#ifndef PEALAB_FAR_SIDE_PORT_H
#define PEALAB_FAR_SIDE_PORT_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* The monotonic clock, ns (a free-running timer; 64 bits so it never wraps in practice). */
int64_t fs_port_now_ns(void);

/* Waits until a datagram has arrived or the clock reaches `until_ns`, whichever is first. Returns
 * the datagram's length (copying at most `capacity` bytes into `buf`; a longer datagram returns a
 * length above FS_PACKET_SIZE so it is refused), or -1 when none arrived by then. The sender's
 * address is remembered for fs_port_send. A zero-length datagram returns 0. */
long fs_port_receive(uint8_t* buf, size_t capacity, int64_t until_ns);

/* Sends `n` bytes as one datagram to the sender of the last datagram received. Must not block
 * (drop it if the network cannot take it now: the host counts a missing reply). */
void fs_port_send(const uint8_t* buf, size_t n);

/* Sets the DAC (the amplifier's input) to `code`, already within 0 .. dac_max_code. */
void fs_port_dac_write(uint32_t code);

/* The ADC code of the sensor now (starts a conversion and waits for it: a few microseconds). */
uint32_t fs_port_adc_read(void);

/* A run begins: the output goes to `dac_code` now. Hardware: write the DAC (and start a sample
 * timer at dt_s if the port samples by interrupt); `seed` is for emulators and ignored here. An
 * emulator resets its plant at rest at that output, with its noise seeded by `seed`. */
void fs_port_begin(uint64_t seed, uint32_t dac_code, double dt_s);

/* One sample period of dt has passed: an emulated plant advances one sample (lockstep: after
 * each command's DAC write; free-running: at each tick). Hardware: nothing (time passed already). */
void fs_port_plant_tick(void);

/* Something a person should know: FS_EVENT_WATCHDOG (the output went safe on its own). Called
 * outside the time-critical path; a port may log it, light an LED, or ignore it. */
enum fs_event { FS_EVENT_WATCHDOG = 1 };
struct far_side;
void fs_port_event(enum fs_event event, const struct far_side* fs);

#ifdef __cplusplus
}
#endif

#endif /* PEALAB_FAR_SIDE_PORT_H */
