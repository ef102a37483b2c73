/* port_host.c: the far side on a POSIX host (Linux), for testing it against pealab: UDP on a
 * socket, the monotonic clock, and a "DAC/ADC" wired to pealab's reference plant (host_plant.h).
 * A Linux board next to a stage would keep the socket, clock and main() of this file and replace
 * the four host_plant_* calls with its converters' driver.
 *
 *   far_side_host --listen HOST:PORT [--mode lockstep|free] [--watchdog-ms W] [--watchdog-ramp-codes N] [--safe-u V]
 *                 [--noise UM] [--delay-samples N] [--resonance-hz F] [--resonance-damping Z]
 *                 [--rt-priority P] [--rt-cpu C] [--no-mlock]
 *
 * Output: one "listening on HOST:PORT" line, one line per watchdog trip, one "stopped" line with
 * the counters at SIGINT/SIGTERM (the same lines as `pealab plantd`, so one test checks both). */
#define _GNU_SOURCE
#include <arpa/inet.h>
#include <errno.h>
#include <netdb.h>
#include <poll.h>
#include <sched.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <stdint.h>
#include <sys/prctl.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <sys/syscall.h>
#include <time.h>
#include <unistd.h>

#include "far_side.h"
#include "far_side_port.h"
#include "host_plant.h"

/* ---- the port ---------------------------------------------------------------------------------- */

static int g_fd = -1;
static struct sockaddr_storage g_peer;
static socklen_t g_peer_len = 0;
static volatile sig_atomic_t g_stop = 0;
static int g_stop_signal = 0;
static int g_watchdog_ms = 100;

int64_t fs_port_now_ns(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (int64_t)ts.tv_sec * 1000000000 + ts.tv_nsec;
}

long fs_port_receive(uint8_t* buf, size_t capacity, int64_t until_ns) {
  for (;;) {
    struct sockaddr_storage from;
    socklen_t from_len = sizeof from;
    const ssize_t n = recvfrom(g_fd, buf, capacity, MSG_DONTWAIT, (struct sockaddr*)&from, &from_len);
    if (n >= 0) {
      memcpy(&g_peer, &from, from_len);
      g_peer_len = from_len;
      return (long)n;
    }
    if (errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR && errno != ECONNREFUSED) return -1;
    if (g_stop) return -1;
    {
      const int64_t left = until_ns - fs_port_now_ns();
      struct pollfd p;
      struct timespec ts;
      int rc;
      if (left <= 0) return -1;
      p.fd = g_fd;
      p.events = POLLIN;
      p.revents = 0;
      ts.tv_sec = (time_t)(left / 1000000000);
      ts.tv_nsec = (long)(left % 1000000000);
      rc = ppoll(&p, 1, &ts, NULL);
      if (rc == 0) return -1;
      if (rc < 0 && errno == EINTR) return -1; /* a signal: let main() look at the stop flag */
    }
  }
}

void fs_port_send(const uint8_t* buf, size_t n) {
  if (g_peer_len == 0) return;
  (void)sendto(g_fd, buf, n, MSG_DONTWAIT, (const struct sockaddr*)&g_peer, g_peer_len);
}

void fs_port_dac_write(uint32_t code) { host_plant_write(code); }
uint32_t fs_port_adc_read(void) { return host_plant_adc_code(); }
void fs_port_begin(uint64_t seed, uint32_t dac_code, double dt_s) { host_plant_begin(seed, dac_code, dt_s); }
void fs_port_plant_tick(void) { host_plant_tick(); }

void fs_port_event(enum fs_event event, const struct far_side* fs) {
  if (event == FS_EVENT_WATCHDOG) {
    printf("far_side: watchdog: no command for %d ms, output %s at %g V (DAC code %u)\n", g_watchdog_ms,
           fs->ramping ? "ramping to safe" : "safe", host_plant_dac_volts(fs->cfg.safe_code), (unsigned)fs->cfg.safe_code);
    fflush(stdout); /* one line, flushed: scripts wait for it */
  }
}

/* ---- setup (all before the first datagram) ------------------------------------------------------ */

static void on_signal(int sig) {
  g_stop_signal = sig;
  g_stop = 1;
}

static int usage(const char* why, const char* arg) {
  fprintf(stderr, "far_side_host: %s%s%s\n", why, arg ? ": " : "", arg ? arg : "");
  fprintf(stderr,
          "usage: far_side_host --listen HOST:PORT [--mode lockstep|free] [--watchdog-ms W] [--watchdog-ramp-codes N]\n"
          "                     [--safe-u V]\n"
          "                     [--noise UM] [--delay-samples N] [--resonance-hz F] [--resonance-damping Z]\n"
          "                     [--rt-priority P] [--rt-cpu C] [--no-mlock]\n");
  return 2;
}

/* A number in [lo, hi], the whole argument; else exit 2 naming the flag. */
static int number(const char* flag, const char* text, double lo, double hi, double* out) {
  char* end = NULL;
  double v;
  errno = 0;
  v = strtod(text, &end);
  if (errno != 0 || end == text || *end != '\0' || !(v >= lo && v <= hi)) {
    fprintf(stderr, "far_side_host: %s: '%s' is not a number in [%g, %g]\n", flag, text, lo, hi);
    return -1;
  }
  *out = v;
  return 0;
}

static int open_socket(const char* listen, char* shown, size_t shown_len) {
  char host[256];
  const char* colon;
  const char* port;
  struct addrinfo hints, *res = NULL;
  size_t host_len;
  int fd;
  if (listen[0] == '[') { /* [v6]:PORT */
    const char* close = strchr(listen, ']');
    if (!close || close[1] != ':') return -1;
    host_len = (size_t)(close - listen - 1);
    if (host_len >= sizeof host) return -1;
    memcpy(host, listen + 1, host_len);
    port = close + 2;
  } else {
    colon = strrchr(listen, ':');
    if (!colon || colon == listen) return -1;
    host_len = (size_t)(colon - listen);
    if (host_len >= sizeof host) return -1;
    memcpy(host, listen, host_len);
    port = colon + 1;
  }
  host[host_len] = '\0';
  if (*port == '\0' || strspn(port, "0123456789") != strlen(port) || strlen(port) > 5 || atol(port) > 65535) return -1;
  memset(&hints, 0, sizeof hints);
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_DGRAM;
  hints.ai_flags = AI_NUMERICSERV | AI_PASSIVE;
  if (getaddrinfo(host, port, &hints, &res) != 0 || !res) return -1;
  fd = socket(res->ai_family, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (fd < 0 || bind(fd, res->ai_addr, res->ai_addrlen) != 0) {
    fprintf(stderr, "far_side_host: cannot listen on %s: %s\n", listen, strerror(errno));
    freeaddrinfo(res);
    if (fd >= 0) close(fd);
    return -2;
  }
  freeaddrinfo(res);
  {
    struct sockaddr_storage a;
    socklen_t len = sizeof a;
    char text[INET6_ADDRSTRLEN] = "";
    getsockname(fd, (struct sockaddr*)&a, &len);
    if (a.ss_family == AF_INET) {
      const struct sockaddr_in* s = (const struct sockaddr_in*)&a;
      inet_ntop(AF_INET, &s->sin_addr, text, sizeof text);
      snprintf(shown, shown_len, "%s:%u", text, (unsigned)ntohs(s->sin_port));
    } else {
      const struct sockaddr_in6* s = (const struct sockaddr_in6*)&a;
      inet_ntop(AF_INET6, &s->sin6_addr, text, sizeof text);
      snprintf(shown, shown_len, "[%s]:%u", text, (unsigned)ntohs(s->sin6_port));
    }
  }
  return fd;
}

/* Without SCHED_FIFO: the fair scheduler's shortest slice, 0.1 ms (Linux 6.12 on; older kernels
 * ignore it), so a far side that works a few microseconds per command preempts a neighbour's long
 * slice when a command wakes it. struct sched_attr version 0, by hand: glibc has no wrapper. */
static void short_slice(void) {
  struct {
    uint32_t size, sched_policy;
    uint64_t sched_flags;
    int32_t sched_nice;
    uint32_t sched_priority;
    uint64_t sched_runtime, sched_deadline, sched_period;
  } attr;
  memset(&attr, 0, sizeof attr);
  attr.size = sizeof attr;
  attr.sched_policy = SCHED_OTHER;
  attr.sched_nice = getpriority(PRIO_PROCESS, 0);
  attr.sched_runtime = 100000;
  (void)syscall(SYS_sched_setattr, 0, &attr, 0U);
}

/* Real-time setup: memory locked and stack touched, SCHED_FIFO, CPU pinning; each refusal is one
 * line on stderr and the far side goes on without it. */
static void realtime_setup(int lock, int priority, int cpu) {
  volatile char stack[64 * 1024];
  size_t i;
  if (lock && mlockall(MCL_CURRENT | MCL_FUTURE) != 0)
    fprintf(stderr, "far_side_host: mlockall refused (%s): memory not locked\n", strerror(errno));
  if (cpu >= 0) {
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(cpu, &set);
    if (sched_setaffinity(0, sizeof set, &set) != 0)
      fprintf(stderr, "far_side_host: pinning to CPU %d refused (%s)\n", cpu, strerror(errno));
  }
  if (priority > 0) {
    struct sched_param sp;
    memset(&sp, 0, sizeof sp);
    sp.sched_priority = priority;
    if (sched_setscheduler(0, SCHED_FIFO, &sp) != 0) {
      fprintf(stderr, "far_side_host: SCHED_FIFO %d refused (%s): running SCHED_OTHER\n", priority, strerror(errno));
      priority = 0;
    }
  }
  if (priority <= 0) short_slice();
  (void)prctl(PR_SET_TIMERSLACK, 1UL, 0UL, 0UL, 0UL); /* sleeps end when asked, not 50 us later */
  for (i = 0; i < sizeof stack; i += 4096) stack[i] = 0;
}

int main(int argc, char** argv) {
  const char* listen = NULL;
  int lockstep = 1, lock = 1, priority = 0, cpu = -1, i, rc;
  double ramp_codes = 0;
  double watchdog_ms = 100, safe_u = 0, v;
  struct host_plant_options po = {0.0, 0, 0.0, 0.02};
  struct fs_config cfg;
  static struct far_side fs; /* static: no allocation anywhere */
  const char* why = NULL;
  char shown[128];
  struct sigaction sa;

  for (i = 1; i < argc; ++i) {
    const char* a = argv[i];
    const char* val = i + 1 < argc ? argv[i + 1] : NULL;
    if (strcmp(a, "--no-mlock") == 0) {
      lock = 0;
      continue;
    }
    if (strncmp(a, "--", 2) != 0) return usage("unexpected argument", a);
    if (!val) return usage("missing value for", a);
    ++i;
    if (strcmp(a, "--listen") == 0) {
      listen = val;
    } else if (strcmp(a, "--mode") == 0) {
      if (strcmp(val, "lockstep") == 0) lockstep = 1;
      else if (strcmp(val, "free") == 0) lockstep = 0;
      else return usage("--mode must be lockstep or free, not", val);
    } else if (strcmp(a, "--watchdog-ms") == 0) {
      if (number(a, val, 0, 600000, &watchdog_ms) != 0) return 2;
    } else if (strcmp(a, "--watchdog-ramp-codes") == 0) {
      if (number(a, val, 0, 4294967295.0, &ramp_codes) != 0) return 2;
    } else if (strcmp(a, "--safe-u") == 0) {
      if (number(a, val, -1e3, 1e3, &safe_u) != 0) return 2;
    } else if (strcmp(a, "--noise") == 0) {
      if (number(a, val, 0, 1e3, &po.noise_std_um) != 0) return 2;
    } else if (strcmp(a, "--delay-samples") == 0) {
      if (number(a, val, 0, 1000, &v) != 0) return 2;
      po.delay_samples = (int)v;
    } else if (strcmp(a, "--resonance-hz") == 0) {
      if (number(a, val, 0, 1e5, &po.resonance_hz) != 0) return 2;
    } else if (strcmp(a, "--resonance-damping") == 0) {
      if (number(a, val, 1e-4, 10, &po.resonance_damping) != 0) return 2;
    } else if (strcmp(a, "--rt-priority") == 0) {
      if (number(a, val, 0, 99, &v) != 0) return 2;
      priority = (int)v;
    } else if (strcmp(a, "--rt-cpu") == 0) {
      if (number(a, val, -1, 4095, &v) != 0) return 2;
      cpu = (int)v;
    } else {
      return usage("unknown option", a);
    }
  }
  if (!listen) return usage("--listen HOST:PORT is required", NULL);
  if (host_plant_init(&po, &why) != 0) return usage(why, NULL);
  g_fd = open_socket(listen, shown, sizeof shown);
  if (g_fd == -1) {
    fprintf(stderr, "far_side_host: --listen: '%s' is not HOST:PORT (e.g. 127.0.0.1:9750)\n", listen);
    return 2;
  }
  if (g_fd < 0) return 1;
  g_watchdog_ms = (int)watchdog_ms;
  cfg.dac_max_code = host_plant_dac_max_code();
  cfg.adc_max_code = host_plant_adc_max_code();
  cfg.safe_code = host_plant_dac_code(safe_u);
  cfg.watchdog_ns = (int64_t)(watchdog_ms * 1e6 + 0.5);
  cfg.watchdog_ramp_codes = (uint32_t)ramp_codes;
  cfg.lockstep = lockstep;
  if (far_side_init(&fs, &cfg) != 0) return usage("unusable converter configuration", NULL);
  fs_port_dac_write(cfg.safe_code); /* power-up: the output starts safe */

  memset(&sa, 0, sizeof sa);
  sa.sa_handler = on_signal; /* no SA_RESTART: ppoll returns EINTR and the loop sees the flag */
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, NULL);
  sigaction(SIGTERM, &sa, NULL);
  realtime_setup(lock, priority, cpu);

  printf("far_side: listening on %s (udp, protocol v1), mode %s, watchdog %d ms, safe %g V\n", shown,
         lockstep ? "lockstep" : "free", g_watchdog_ms, host_plant_dac_volts(cfg.safe_code));
  fflush(stdout);
  while (!g_stop) far_side_poll(&fs, 20000000); /* the stop flag is checked at least every 20 ms */
  rc = printf("far_side: stopped (%s): %llu begins, %llu commands, %llu replies, 0 dropped, %llu rejected, "
              "%llu watchdog trips\n",
              g_stop_signal == SIGTERM ? "SIGTERM" : "SIGINT", (unsigned long long)fs.counters.begins,
              (unsigned long long)fs.counters.commands, (unsigned long long)fs.counters.replies,
              (unsigned long long)fs.counters.rejected, (unsigned long long)fs.counters.watchdog_trips);
  fflush(stdout);
  close(g_fd);
  return rc < 0 ? 1 : 0;
}
