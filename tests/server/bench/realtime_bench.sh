#!/usr/bin/env bash
# Real-time figures (a benchmark, not a test): `pealab bench realtime` (RealtimeLoop + UdpStageIo
# + a PID+DOB step, SCHED_FIFO 80, mlockall) through `pealab plantd --mode free` on loopback,
# beside cyclictest at the same rate with SCHED_FIFO and mlockall, idle and then with one
# busy-loop process keeping the other core busy. Prints a Markdown table.
# usage: tests/server/bench/realtime_bench.sh [BUILD_DIR] [SECONDS=60] [RATE=5000]
set -euo pipefail
build="${1:-build}"
seconds="${2:-60}"
rate="${3:-5000}"
interval_us=$((1000000 / rate))
dir="$(mktemp -d)"
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; wait "$p" 2>/dev/null || true; done
  rm -rf "$dir"
}
trap cleanup EXIT

if ! command -v cyclictest >/dev/null 2>&1; then  # Debian's rt-tests (not a build dependency)
  echo "installing rt-tests for cyclictest" >&2
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends rt-tests >&2
fi

# The far side (plantd) runs SCHED_OTHER on any CPU by default; PLANTD_FIFO=70 runs it at
# SCHED_FIFO 70 and PLANTD_CPU=1 pins it (plantd --rt-priority/--rt-cpu); LOOP_CPU=1 pins the
# loop (bench realtime --cpu). web/docs/guides/real-stages.md "Real-time setup" says why a
# loopback test wants both on one CPU.
far_opts=(--rt-priority "${PLANTD_FIFO:-0}" --rt-cpu "${PLANTD_CPU:--1}")
"$build/pealab" plantd --listen 127.0.0.1:0 --mode free --watchdog-ms 500 "${far_opts[@]}" > "$dir/plantd" 2>&1 &
pids+=($!)
port=""
for _ in $(seq 100); do
  port=$(sed -n 's/.*listening on 127\.0\.0\.1:\([0-9]*\).*/\1/p' "$dir/plantd")
  [ -n "$port" ] && break
  sleep 0.1
done
[ -n "$port" ] || { echo "plantd did not start"; cat "$dir/plantd"; exit 1; }

# cyclictest's histogram (1 us bins) -> p50 p99 max, like RealtimeLoop's report.
cyclic() {
  cyclictest -m -p 80 -i "$interval_us" -D "$seconds" -q -h 20000 > "$dir/cyclic" 2>&1 || true
  awk '/^[0-9]/ { n[$1 + 0] = $2; total += $2 }
       /# Histogram Overflows/ { over = $4 + 0 }
       /# Max Latencies/ { max = $4 + 0 }
       END {
         total += over; p50 = -1; p99 = -1; seen = 0
         for (i = 0; i < 20000; i++) { seen += n[i]; if (p50 < 0 && seen >= 0.5 * total) p50 = i; if (p99 < 0 && seen >= 0.99 * total) p99 = i }
         if (p99 < 0) p99 = max
         printf "%d %d %d %d\n", p50, p99, max, total }' "$dir/cyclic"
}

bench() {
  "$build/pealab" bench realtime --address "127.0.0.1:$port" --seconds "$seconds" --rate "$rate" --label "$1" \
    --cpu "${LOOP_CPU:--1}" \
    > "$dir/bench" 2> "$dir/bench.err"
  cat "$dir/bench.err" >&2
  sed -n 's/^JSON //p' "$dir/bench"
}

row() {  # label cyclic-figures bench-json
  read -r c50 c99 cmax ctotal <<< "$2"
  python3 - "$1" "$c50" "$c99" "$cmax" "$3" <<'PY'
import json, sys
label, c50, c99, cmax, j = sys.argv[1], *map(int, sys.argv[2:5]), json.loads(sys.argv[5])
w, e, r = j["wake_latency_us"], j["exec_us"], j["round_trip_us"]
print(f"| {label} | {c50} / {c99} / {cmax} | {w['p50']:.1f} / {w['p99']:.1f} / {w['max']:.0f} | "
      f"{e['p50']:.1f} / {e['p99']:.1f} / {e['max']:.0f} | {r['p50']:.1f} / {r['p99']:.1f} / {r['max']:.0f} | "
      f"{j['overruns']} | {j['lost']} / {j['late']} |")
PY
}

echo "# $seconds s at $rate Hz per run, $(nproc) CPUs, kernel $(uname -r), loop CPU ${LOOP_CPU:--1}, plantd FIFO ${PLANTD_FIFO:-0} CPU ${PLANTD_CPU:--1}, load average before: $(cut -d' ' -f1-3 /proc/loadavg)"
idle_c=$(cyclic); idle_b=$(bench idle)
sh -c 'while :; do :; done' & busy=$!; pids+=($busy)
busy_c=$(cyclic); busy_b=$(bench busy)
kill "$busy"
echo "# load average after: $(cut -d' ' -f1-3 /proc/loadavg)"
echo
echo "| machine state | cyclictest wake-up p50 / p99 / max (us) | pealab wake-up p50 / p99 / max (us) | exec time p50 / p99 / max (us) | round trip p50 / p99 / max (us) | overruns | lost / late |"
echo "|---|---|---|---|---|---|---|"
row "idle" "$idle_c" "$idle_b"
row "other core busy" "$busy_c" "$busy_b"
tail -1 "$dir/plantd" >&2 || true
