/* far_side.h: the far side of the pealab hardware-in-the-loop protocol, version 1, in portable C
 * (C99 or later; freestanding: only <stddef.h> and <stdint.h>).
 *
 * This is what runs next to a stage, on a microcontroller or a small Linux board: it answers the
 * host (`pealab serve --stages`, the `udp` stage backend) over UDP, holds the DAC code it was last
 * commanded, reports the ADC code of its latest sample, and takes the output to its safe code on
 * its own when the host goes silent (the watchdog). The wire format is server/hil/protocol.hpp;
 * the constants below repeat it, and far_side_test checks them against that header.
 *
 * What a lab writes for its board is far_side_port.h's handful of functions (DAC, ADC, clock,
 * datagrams). Everything here is in codes and nanoseconds: no floating point in the loop except
 * the begin message's dt, no allocation, no OS call other than through the port.
 *
 * The loop: call far_side_poll() forever. Each call waits (fs_port_receive) until the next thing
 * to do (a datagram, the next sample tick when free-running, the watchdog deadline), handles it,
 * and returns. State lives in one `struct far_side` the caller owns (static storage is fine). */
#ifndef PEALAB_FAR_SIDE_H
#define PEALAB_FAR_SIDE_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* ---- the wire format (server/hil/protocol.hpp) ------------------------------------------------ */
#define FS_MAGIC 0x4C414550u /* the bytes 'P' 'E' 'A' 'L' */
#define FS_VERSION 1u
#define FS_PACKET_SIZE 56u

/* Message types: host -> far side below 0x80, replies with the high bit set. */
enum fs_type {
  FS_BEGIN = 0x01,     /* reset the run, hold dac_code; ack carries the ADC code of sample 0 */
  FS_COMMAND = 0x02,   /* hold dac_code from now on; the reply carries the next measurement */
  FS_SAFE = 0x03,      /* take the output to dac_code now and stay there until the next begin */
  FS_BEGIN_ACK = 0x81,
  FS_REPLY = 0x82,
  FS_SAFE_ACK = 0x83
};

/* Status flags of a reply. */
enum fs_status {
  FS_BEGUN = 1u << 0,         /* a run is active: begin was acknowledged */
  FS_WATCHDOG_SAFE = 1u << 1, /* the watchdog tripped: the output went to the safe code on its own */
  FS_SAFE_FLAG = 1u << 2,     /* the output is at the code of a safe message */
  FS_ADC_OVERRANGE = 1u << 3, /* the measurement is the ADC's first or last code (clipped) */
  FS_DAC_CLAMPED = 1u << 4,   /* the commanded code was beyond the DAC's codes and was clamped */
  FS_LOCKSTEP = 1u << 5       /* the far side advances one sample per command (an emulator) */
};

/* One message, decoded. */
struct fs_packet {
  uint8_t type;
  uint32_t seq;       /* sample index k of the command; replies: the k answered */
  uint32_t status;    /* enum fs_status bits (0 from the host) */
  int64_t t_host_ns;  /* host's clock at sending; replies echo it */
  int64_t t_far_ns;   /* far side's clock when it replied (any epoch) */
  uint32_t dac_code;  /* command/begin/safe: the code to hold; replies: the code applied now */
  uint32_t adc_code;  /* replies: the measurement */
  uint64_t seed;      /* begin: noise seed (an emulator uses it; hardware ignores it) */
  double dt_s;        /* begin: sample period (s) */
};

/* Why a datagram was refused. */
enum fs_decode_error { FS_OK = 0, FS_ERR_SIZE, FS_ERR_MAGIC, FS_ERR_VERSION, FS_ERR_TYPE };

/* Encodes `m` into its 56 bytes, little-endian byte by byte (independent of the CPU's endianness). */
void fs_encode(const struct fs_packet* m, uint8_t out[FS_PACKET_SIZE]);
/* Decodes one datagram of `n` bytes; FS_OK or why not (then `m` is unspecified). */
enum fs_decode_error fs_decode(const uint8_t* bytes, size_t n, struct fs_packet* m);

/* ---- the far side ----------------------------------------------------------------------------- */

/* What the board is; fixed for the far side's life. */
struct fs_config {
  uint32_t dac_max_code; /* the DAC's last code, 2^bits - 1 (a larger command is clamped and flagged) */
  uint32_t adc_max_code; /* the ADC's last code, 2^bits - 1 (0 and this are "at the rail") */
  uint32_t safe_code;    /* the DAC code the watchdog takes the output to */
  int64_t watchdog_ns;   /* no begin/command for this long during a run: output safe; 0 = off */
  uint32_t watchdog_ramp_codes; /* after a trip the output moves to safe_code by at most this many
                                   codes per period (the last begin's dt), like the host's own ramp
                                   (max_slew dt / LSB); 0 = in one step */
  int lockstep;          /* 1: each command advances an emulated plant one sample (fs_port_plant_tick);
                            0: free-running, a sample every dt on the far side's own clock (hardware) */
};

/* Counters since far_side_init (for a status LED, a debug console, the host port's exit line). */
struct fs_counters {
  uint64_t begins, commands, safes, replies, rejected, watchdog_trips;
};

/* The far side's whole state. Treat the fields as read-only outside far_side.c. */
struct far_side {
  struct fs_config cfg;
  int running;  /* a begin arrived: a run is active */
  int armed;    /* the watchdog watches (cleared by a trip or a safe message) */
  int tripped;  /* the watchdog took the output safe; commands are ignored until a begin */
  int safe;     /* a safe message took the output safe */
  int ramping;  /* the watchdog's ramp to safe_code is under way */
  int64_t dt_ns, next_tick_ns, last_command_ns, next_ramp_ns;
  uint32_t dac_code; /* applied now */
  uint32_t adc_code; /* latest sample */
  struct fs_counters counters;
};

/* Returns 0, or -1 when the configuration is unusable (a max code of 0, a safe code beyond the DAC,
 * a negative watchdog). Does not touch the board: call fs_port_dac_write(cfg->safe_code) at power-up
 * yourself, before the first poll, so the output starts safe. */
int far_side_init(struct far_side* fs, const struct fs_config* cfg);

/* One pass of the loop: waits until the next datagram or deadline (at most `idle_ns`, so a caller
 * can check a stop flag), handles what arrived, runs due sample ticks and the watchdog. */
void far_side_poll(struct far_side* fs, int64_t idle_ns);

/* Handles one datagram received at `now_ns` (far_side_poll calls it; exposed for ports whose
 * datagrams arrive by interrupt). Replies through fs_port_send. */
void far_side_handle(struct far_side* fs, const uint8_t* bytes, size_t n, int64_t now_ns);

/* Runs due free-running sample ticks and the watchdog at `now_ns` (far_side_poll calls it). */
void far_side_service(struct far_side* fs, int64_t now_ns);

/* The status bits a reply would carry now, for a command of `dac_code`. */
uint32_t far_side_status(const struct far_side* fs, uint32_t commanded_code);

#ifdef __cplusplus
}
#endif

#endif /* PEALAB_FAR_SIDE_H */
