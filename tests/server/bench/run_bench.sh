#!/usr/bin/env bash
# The lab server's figures: starts `pealab serve` on a free loopback port with a temporary
# database (request logs off), runs pealab_server_bench against it, stops it.
# usage: tests/server/bench/run_bench.sh [BUILD_DIR] [seconds of the GET load]
set -euo pipefail
build="${1:-build}"
seconds="${2:-5}"
dir="$(mktemp -d)"
trap 'kill "$pid" 2>/dev/null || true; wait "$pid" 2>/dev/null || true; rm -rf "$dir"' EXIT
# One address (loopback) opens 50 connections: lift the per-address limit for the benchmark.
"$build/pealab" serve --listen 127.0.0.1:0 --db "$dir/bench.db" --workers 2 --threads 2 --log-level warn \
  --max-connections-per-ip 1000 \
  > "$dir/out" 2> "$dir/err" &
pid=$!
for _ in $(seq 100); do
  port=$(sed -n 's/.*listening on http:\/\/127\.0\.0\.1:\([0-9]*\).*/\1/p' "$dir/out")
  [ -n "$port" ] && break
  sleep 0.1
done
[ -n "$port" ] || { echo "server did not start"; cat "$dir/err"; exit 1; }
echo "pealab serve on 127.0.0.1:$port ($(nproc) cores; workers 2, I/O threads 2; the load client runs on the same machine)"
"$build/tests/server/bench/pealab_server_bench" 127.0.0.1 "$port" "$seconds"
