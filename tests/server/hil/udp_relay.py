#!/usr/bin/env python3
"""A tampering UDP relay for the hardware-in-the-loop protocol (server/hil/protocol.hpp): it sits
between the host (`pealab serve --stages`, whose stage address points at the relay) and the far
side (`pealab plantd`), forwards datagrams both ways, and on request misbehaves like a bad
network or a bad far side. It logs every datagram it sees, so a test can check the DAC codes the
host put on the wire.

Run as a process (one select loop; Python's GIL never stalls it behind a test's HTTP calls):
    udp_relay.py --listen 127.0.0.1:0 --target 127.0.0.1:PORT --log FILE
It prints `relay: listening on 127.0.0.1:P`, then reads one JSON object per stdin line that
replaces its rules and answers `ok N` (N counts the lines; `{"flush": true}` only flushes the log). Rules (all optional):
    drop_up / drop_down      probability of dropping a datagram host -> far / far -> host
    drop_replies             drop every reply (far -> host) from now on (true/false)
    delay_down_ms            hold each far -> host datagram this long before forwarding it
    reorder_down             swap each pair of consecutive replies (true/false)
    stall_ms                 hold everything, both ways, for this long from now, then release it
    status_or / status_and   rewrite the status word of replies: (s & status_and) | status_or
    dac_code / adc_code      rewrite the applied DAC code / the ADC code of replies
    seed                     seeds the drop decisions
The log has one line per datagram received: `up|down t_ns src_port type seq status dac adc`
(t_ns on time.monotonic_ns(); src_port the sender's UDP port, so a second socket of the host shows),
and `rule t_ns N ...` where the rules changed.
The Relay class below starts it and talks to it.
"""
import argparse
import heapq
import json
import os
import random
import re
import select
import socket
import struct
import subprocess
import sys
import threading
import time

FMT = "<IHBBIIqqIIQd"  # magic, version, type, reserved, seq, status, t_host, t_far, dac, adc, seed, dt
SIZE = struct.calcsize(FMT)
BEGIN, COMMAND, SAFE, BEGIN_ACK, REPLY, SAFE_ACK = 0x01, 0x02, 0x03, 0x81, 0x82, 0x83
BEGUN, WATCHDOG_SAFE, SAFE_FLAG, ADC_OVERRANGE, DAC_CLAMPED, LOCKSTEP = 1, 2, 4, 8, 16, 32
assert SIZE == 56


def parse_addr(text):
    host, port = text.rsplit(":", 1)
    return host, int(port)


def fields(data):
    if len(data) != SIZE:
        return None
    return struct.unpack(FMT, data)


def serve(listen, target, log_path):
    host_side = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    host_side.bind(parse_addr(listen))
    far_side = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    far_side.connect(parse_addr(target))
    for s in (host_side, far_side):
        s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
    print(f"relay: listening on {host_side.getsockname()[0]}:{host_side.getsockname()[1]}", flush=True)
    log = open(log_path, "w", buffering=1 << 16)
    rules = {}
    changes = 0
    rng = random.Random(1)
    host_addr = None  # the host socket that sent the last datagram: replies go back to it
    queue = []  # (due_ns, order, "up"/"down", bytes)
    order = 0
    stall_until = 0
    held_reply = None  # reorder_down: the reply waiting for the next one
    stdin = sys.stdin.buffer
    line_buf = b""

    def tamper(data):
        f = fields(data)
        if f is None or f[2] not in (BEGIN_ACK, REPLY, SAFE_ACK):
            return data
        f = list(f)
        if "status_and" in rules:
            f[5] &= rules["status_and"]
        if "status_or" in rules:
            f[5] |= rules["status_or"]
        if "dac_code" in rules:
            f[8] = rules["dac_code"]
        if "adc_code" in rules:
            f[9] = rules["adc_code"]
        return struct.pack(FMT, *f)

    def send(direction, data):
        if direction == "up":
            far_side.send(data)
        elif host_addr is not None:
            host_side.sendto(data, host_addr)

    def forward(direction, data, now):
        nonlocal order, held_reply
        if direction == "down":
            data = tamper(data)
            f = fields(data)
            if rules.get("drop_replies") and f and f[2] == REPLY:
                return
            if rules.get("reorder_down") and f and f[2] == REPLY:
                if held_reply is None:
                    held_reply = data
                    return
                first, held_reply = held_reply, None
                forward_at(direction, data, now)
                forward_at(direction, first, now)
                return
        forward_at(direction, data, now)

    def forward_at(direction, data, now):
        nonlocal order
        due = now
        if direction == "down" and rules.get("delay_down_ms"):
            due = now + int(rules["delay_down_ms"] * 1e6)
        due = max(due, stall_until)
        if due <= now:
            send(direction, data)
        else:
            order += 1
            heapq.heappush(queue, (due, order, direction, data))

    while True:
        timeout = None
        if queue:
            timeout = max(0.0, (queue[0][0] - time.monotonic_ns()) / 1e9)
        ready, _, _ = select.select([host_side, far_side, stdin], [], [], timeout)
        now = time.monotonic_ns()
        for s in ready:
            if s is stdin:
                chunk = os.read(stdin.fileno(), 65536)
                if not chunk:
                    return
                line_buf += chunk
                while b"\n" in line_buf:
                    line, line_buf = line_buf.split(b"\n", 1)
                    if not line.strip():
                        continue
                    message = json.loads(line)
                    changes += 1
                    if message.get("flush"):  # only flush the log; the rules stay
                        log.flush()
                        print(f"ok {changes}", flush=True)
                        continue
                    rules = message
                    log.write(f"rule {now} {changes} 0 0 0 0 0\n")  # when the rules changed
                    if "seed" in rules:
                        rng.seed(rules["seed"])
                    if rules.get("stall_ms"):
                        stall_until = now + int(rules["stall_ms"] * 1e6)
                    if not rules.get("reorder_down") and held_reply is not None:
                        forward_at("down", held_reply, now)
                        held_reply = None
                    log.flush()
                    print(f"ok {changes}", flush=True)
                continue
            try:
                data, addr = s.recvfrom(2048)
            except OSError:  # ECONNREFUSED from a far side that is gone
                continue
            f = fields(data)
            direction = "up" if s is host_side else "down"
            if direction == "up":
                host_addr = addr
            src = addr[1]
            if f:
                log.write(f"{direction} {now} {src} {f[2]} {f[4]} {f[5]} {f[8]} {f[9]}\n")
            else:
                log.write(f"{direction} {now} {src} bad {len(data)}\n")
            p = rules.get("drop_up" if direction == "up" else "drop_down", 0.0)
            if p and rng.random() < p:
                continue
            forward(direction, data, now)
        now = time.monotonic_ns()
        while queue and queue[0][0] <= now:
            _, _, direction, data = heapq.heappop(queue)
            send(direction, data)


class Relay:
    """The relay as a child process: set(**rules) replaces its rules; records() reads its log."""

    def __init__(self, target_port):
        self.log = os.path.join(os.environ.get("TMPDIR", "/tmp"), f"relay-{os.getpid()}-{id(self)}.log")
        self.proc = subprocess.Popen([sys.executable, "-u", os.path.abspath(__file__), "--listen", "127.0.0.1:0",
                                      "--target", f"127.0.0.1:{target_port}", "--log", self.log],
                                     stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
        line = self.proc.stdout.readline()
        m = re.search(r"listening on 127\.0\.0\.1:(\d+)", line)
        if not m:
            self.proc.kill()
            raise RuntimeError(f"relay did not start: {line!r}")
        self.port = int(m.group(1))
        self.changes = 0
        self.lock = threading.Lock()

    def set(self, **rules):
        """Replaces the rules; returns once the relay applied them."""
        self._send(rules)

    def _send(self, message):
        with self.lock:
            self.proc.stdin.write(json.dumps(message) + "\n")
            self.proc.stdin.flush()
            self.changes += 1
            line = self.proc.stdout.readline().strip()
            assert line == f"ok {self.changes}", line

    def records(self):
        """Every datagram logged so far: dicts with dir, t_ns, src, type, seq, status, dac, adc."""
        self._send({"flush": True})
        out = []
        with open(self.log) as f:
            for line in f:
                p = line.split()
                if len(p) == 8:
                    out.append({"dir": p[0], "t_ns": int(p[1]), "src": int(p[2]), "type": int(p[3]),
                                "seq": int(p[4]), "status": int(p[5]), "dac": int(p[6]), "adc": int(p[7])})
        return out

    def stop(self):
        if self.proc.poll() is None:
            self.proc.stdin.close()
            try:
                self.proc.wait(5)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self.proc.stdout.close()
        try:
            os.unlink(self.log)
        except OSError:
            pass


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--listen", required=True)
    ap.add_argument("--target", required=True)
    ap.add_argument("--log", required=True)
    a = ap.parse_args()
    serve(a.listen, a.target, a.log)
