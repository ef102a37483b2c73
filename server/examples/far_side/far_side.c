/* far_side.c: the far side's protocol, watchdog and status flags (far_side.h). Portable C99; it
 * calls only the port layer (far_side_port.h): no allocation, no OS call, no library function. */
#include "far_side.h"

#include "far_side_port.h"

/* ---- wire format: little-endian, byte by byte -------------------------------------------------- */

static void put_u16(uint8_t* p, uint16_t v) {
  p[0] = (uint8_t)v;
  p[1] = (uint8_t)(v >> 8);
}
static void put_u32(uint8_t* p, uint32_t v) {
  int i;
  for (i = 0; i < 4; ++i) p[i] = (uint8_t)(v >> (8 * i));
}
static void put_u64(uint8_t* p, uint64_t v) {
  int i;
  for (i = 0; i < 8; ++i) p[i] = (uint8_t)(v >> (8 * i));
}
static uint16_t get_u16(const uint8_t* p) { return (uint16_t)(p[0] | (p[1] << 8)); }
static uint32_t get_u32(const uint8_t* p) {
  uint32_t v = 0;
  int i;
  for (i = 0; i < 4; ++i) v |= (uint32_t)p[i] << (8 * i);
  return v;
}
static uint64_t get_u64(const uint8_t* p) {
  uint64_t v = 0;
  int i;
  for (i = 0; i < 8; ++i) v |= (uint64_t)p[i] << (8 * i);
  return v;
}
/* An IEEE-754 binary64's bit pattern and back (C99 allows reading another union member). */
static uint64_t f64_bits(double d) {
  union {
    double d;
    uint64_t u;
  } x;
  x.d = d;
  return x.u;
}
static double f64_of(uint64_t u) {
  union {
    double d;
    uint64_t u;
  } x;
  x.u = u;
  return x.d;
}

void fs_encode(const struct fs_packet* m, uint8_t out[FS_PACKET_SIZE]) {
  put_u32(out + 0, FS_MAGIC);
  put_u16(out + 4, (uint16_t)FS_VERSION);
  out[6] = m->type;
  out[7] = 0;
  put_u32(out + 8, m->seq);
  put_u32(out + 12, m->status);
  put_u64(out + 16, (uint64_t)m->t_host_ns);
  put_u64(out + 24, (uint64_t)m->t_far_ns);
  put_u32(out + 32, m->dac_code);
  put_u32(out + 36, m->adc_code);
  put_u64(out + 40, m->seed);
  put_u64(out + 48, f64_bits(m->dt_s));
}

enum fs_decode_error fs_decode(const uint8_t* b, size_t n, struct fs_packet* m) {
  uint8_t t;
  if (n != FS_PACKET_SIZE) return FS_ERR_SIZE;
  if (get_u32(b) != FS_MAGIC) return FS_ERR_MAGIC;
  if (get_u16(b + 4) != FS_VERSION) return FS_ERR_VERSION;
  t = b[6];
  if (t != FS_BEGIN && t != FS_COMMAND && t != FS_SAFE && t != FS_BEGIN_ACK && t != FS_REPLY && t != FS_SAFE_ACK)
    return FS_ERR_TYPE;
  m->type = t;
  m->seq = get_u32(b + 8);
  m->status = get_u32(b + 12);
  m->t_host_ns = (int64_t)get_u64(b + 16);
  m->t_far_ns = (int64_t)get_u64(b + 24);
  m->dac_code = get_u32(b + 32);
  m->adc_code = get_u32(b + 36);
  m->seed = get_u64(b + 40);
  m->dt_s = f64_of(get_u64(b + 48));
  return FS_OK;
}

/* ---- the far side ------------------------------------------------------------------------------ */

int far_side_init(struct far_side* fs, const struct fs_config* cfg) {
  if (cfg->dac_max_code == 0 || cfg->adc_max_code == 0 || cfg->safe_code > cfg->dac_max_code || cfg->watchdog_ns < 0)
    return -1;
  fs->cfg = *cfg;
  fs->running = fs->armed = fs->tripped = fs->safe = fs->ramping = 0;
  fs->dt_ns = 0;
  fs->next_tick_ns = fs->last_command_ns = fs->next_ramp_ns = 0;
  fs->dac_code = cfg->safe_code;
  fs->adc_code = 0;
  fs->counters.begins = fs->counters.commands = fs->counters.safes = 0;
  fs->counters.replies = fs->counters.rejected = fs->counters.watchdog_trips = 0;
  return 0;
}

/* Holds `code` on the DAC (clamped to its last code). */
static void apply(struct far_side* fs, uint32_t code) {
  fs->dac_code = code > fs->cfg.dac_max_code ? fs->cfg.dac_max_code : code;
  fs_port_dac_write(fs->dac_code);
}

/* A new sample: the plant (or time) moves one period on, the ADC converts. */
static void sample(struct far_side* fs) {
  fs_port_plant_tick();
  fs->adc_code = fs_port_adc_read();
}

uint32_t far_side_status(const struct far_side* fs, uint32_t commanded_code) {
  uint32_t s = 0;
  if (fs->running) s |= FS_BEGUN;
  if (fs->tripped) s |= FS_WATCHDOG_SAFE;
  if (fs->safe) s |= FS_SAFE_FLAG;
  if (fs->cfg.lockstep) s |= FS_LOCKSTEP;
  if (fs->adc_code == 0 || fs->adc_code >= fs->cfg.adc_max_code) s |= FS_ADC_OVERRANGE;
  if (commanded_code > fs->cfg.dac_max_code) s |= FS_DAC_CLAMPED;
  return s;
}

static void reply(struct far_side* fs, uint8_t type, const struct fs_packet* in) {
  struct fs_packet m;
  uint8_t out[FS_PACKET_SIZE];
  m.type = type;
  m.seq = in->seq;
  m.status = far_side_status(fs, in->dac_code);
  m.t_host_ns = in->t_host_ns; /* echoed: the host computes the round trip on its own clock */
  m.dac_code = fs->dac_code;
  m.adc_code = fs->adc_code;
  m.seed = 0;
  m.dt_s = 0.0;
  m.t_far_ns = fs_port_now_ns();
  fs_encode(&m, out);
  fs_port_send(out, FS_PACKET_SIZE);
  ++fs->counters.replies;
}

void far_side_handle(struct far_side* fs, const uint8_t* bytes, size_t n, int64_t now) {
  struct fs_packet in;
  if (fs_decode(bytes, n, &in) != FS_OK) {
    ++fs->counters.rejected; /* never answered: a wrong size, magic, version or type */
    return;
  }
  switch (in.type) {
    case FS_BEGIN: {
      uint32_t code;
      /* A begin without a usable period starts nothing (NaN fails both comparisons). */
      if (!(in.dt_s > 0.0 && in.dt_s <= 10.0)) {
        ++fs->counters.rejected;
        return;
      }
      ++fs->counters.begins;
      code = in.dac_code > fs->cfg.dac_max_code ? fs->cfg.dac_max_code : in.dac_code;
      fs->dt_ns = (int64_t)(in.dt_s * 1e9 + 0.5);
      fs->dac_code = code;
      fs_port_begin(in.seed, code, in.dt_s); /* the output goes to the hold code now */
      fs->adc_code = fs_port_adc_read();      /* sample 0 */
      fs->running = fs->armed = 1;
      fs->tripped = fs->safe = fs->ramping = 0;
      fs->last_command_ns = now;
      fs->next_tick_ns = now + fs->dt_ns;
      reply(fs, FS_BEGIN_ACK, &in);
      return;
    }
    case FS_COMMAND:
      if (!fs->running) return; /* no run: nothing to command (the host's begin will come) */
      ++fs->counters.commands;
      if (!fs->tripped && !fs->safe) { /* after a trip or a safe message the output stays safe */
        fs->last_command_ns = now;
        apply(fs, in.dac_code);
      }
      if (fs->cfg.lockstep) sample(fs); /* DAC, one sample of dt, measure: the reply is sample k+1 */
      reply(fs, FS_REPLY, &in);
      return;
    case FS_SAFE:
      ++fs->counters.safes;
      apply(fs, in.dac_code);
      fs->safe = 1;
      fs->ramping = 0; /* the host's own safe value wins over the watchdog's ramp */
      fs->armed = 0; /* the host ended the run: silence from now on is not a fault */
      reply(fs, FS_SAFE_ACK, &in);
      return;
    default:
      ++fs->counters.rejected; /* a reply type sent to the far side */
      return;
  }
}

void far_side_service(struct far_side* fs, int64_t now) {
  if (!fs->cfg.lockstep && fs->running && fs->dt_ns > 0) {
    /* Far behind (the board was stalled): resynchronise instead of replaying the missed ticks. */
    if (now - fs->next_tick_ns > 100 * fs->dt_ns) fs->next_tick_ns = now;
    while (fs->next_tick_ns <= now) {
      sample(fs);
      fs->next_tick_ns += fs->dt_ns;
    }
  }
  if (fs->armed && fs->cfg.watchdog_ns > 0 && now - fs->last_command_ns >= fs->cfg.watchdog_ns) {
    fs->armed = 0;
    fs->tripped = 1;
    ++fs->counters.watchdog_trips;
    if (fs->cfg.watchdog_ramp_codes == 0 || fs->dt_ns <= 0) {
      apply(fs, fs->cfg.safe_code);
    } else {
      fs->ramping = 1;
      fs->next_ramp_ns = now;
    }
    fs_port_event(FS_EVENT_WATCHDOG, fs);
  }
  /* One step of the ramp per period at most, even after a stall: never faster than the slew. */
  if (fs->ramping && now >= fs->next_ramp_ns) {
    const uint32_t to = fs->cfg.safe_code, step = fs->cfg.watchdog_ramp_codes;
    const uint32_t at = fs->dac_code;
    const uint32_t next = at > to ? (at - to > step ? at - step : to) : (to - at > step ? at + step : to);
    apply(fs, next);
    fs->next_ramp_ns = now + fs->dt_ns;
    if (next == to) fs->ramping = 0;
  }
}

void far_side_poll(struct far_side* fs, int64_t idle_ns) {
  uint8_t buf[FS_PACKET_SIZE + 1]; /* one byte more: a longer datagram shows as too long */
  int64_t now = fs_port_now_ns();
  int64_t until = now + idle_ns;
  long n;
  if (!fs->cfg.lockstep && fs->running && fs->next_tick_ns < until) until = fs->next_tick_ns;
  if (fs->armed && fs->cfg.watchdog_ns > 0 && fs->last_command_ns + fs->cfg.watchdog_ns < until)
    until = fs->last_command_ns + fs->cfg.watchdog_ns;
  if (fs->ramping && fs->next_ramp_ns < until) until = fs->next_ramp_ns;
  n = fs_port_receive(buf, sizeof buf, until);
  now = fs_port_now_ns();
  if (n >= 0) far_side_handle(fs, buf, (size_t)n, now);
  far_side_service(fs, now);
}
