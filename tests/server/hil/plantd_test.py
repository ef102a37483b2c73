#!/usr/bin/env python3
"""`pealab plantd` as a process: its watchdog takes the output safe (one line with `watchdog`
and `safe`) within --watchdog-ms of the last command, when the client just stops talking and
when the client is killed with -9. The client here is a second implementation of the protocol
(server/hil/protocol.hpp), written from the header's table with Python's struct module."""
import os
import re
import select
import signal
import socket
import struct
import subprocess
import sys
import time
import unittest

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "support"))
from timing import timing  # noqa: E402  (tests that assert a time)

PEALAB = os.environ.get("PEALAB_BIN", "build/pealab")
FMT = "<IHBBIIqqIIQd"  # magic, version, type, reserved, seq, status, t_host, t_far, dac, adc, seed, dt
MAGIC, VERSION = 0x4C414550, 1
BEGIN, COMMAND, SAFE, BEGIN_ACK, REPLY = 0x01, 0x02, 0x03, 0x81, 0x82
WATCHDOG_SAFE = 1 << 1
assert struct.calcsize(FMT) == 56

CLIENT = r'''
import socket, struct, sys, time
FMT = "<IHBBIIqqIIQd"
host, port = sys.argv[1], int(sys.argv[2])
s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
s.connect((host, port))
s.send(struct.pack(FMT, 0x4C414550, 1, 0x01, 0, 1, 0, time.monotonic_ns(), 0, 40000, 0, 9, 1e-3))
s.recv(64)
print("driving", flush=True)
k = 0
while True:  # 1 kHz commands until killed
    s.send(struct.pack(FMT, 0x4C414550, 1, 0x02, 0, k, 0, time.monotonic_ns(), 0, 40000, 0, 0, 0.0))
    k += 1
    time.sleep(0.001)
'''


def packet(kind, seq=0, dac=0, seed=0, dt=0.0):
    return struct.pack(FMT, MAGIC, VERSION, kind, 0, seq, 0, time.monotonic_ns(), 0, dac, 0, seed, dt)


class Plantd:
    def __init__(self, *args, command=None):
        self.proc = subprocess.Popen([*(command or [PEALAB, "plantd"]), "--listen", "127.0.0.1:0", *args],
                                     stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        line = self.readline(10.0)
        m = re.search(r"listening on 127\.0\.0\.1:(\d+)", line or "")
        if not m:
            self.proc.kill()
            raise AssertionError(f"no listening line from plantd: {line!r}")
        self.port = int(m.group(1))

    def readline(self, timeout):
        """One stdout line within `timeout` s, or None."""
        ready, _, _ = select.select([self.proc.stdout], [], [], timeout)
        return self.proc.stdout.readline() if ready else None

    def close(self):
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(5)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        rest = self.proc.stdout.read()
        self.proc.stdout.close()
        self.proc.stderr.close()
        return rest


class PlantdTest(unittest.TestCase):
    """Run against `pealab plantd`; tests/server/examples/far_side runs the same class against the
    C far side (FAR_SIDE replaced), so both implementations answer the protocol alike."""
    W = 100  # ms
    MARGIN = 1500  # ms: behaviour, not speed; a loaded CI machine must not fail this
    FAR_SIDE = None  # the far side's command; None: pealab plantd
    BAD_FLAGS = ((["--listen", "127.0.0.1:0", "--drop", "2"], "--drop"),
                 (["--listen", "nowhere"], "--listen"),
                 (["--listen", "127.0.0.1:0", "--mode", "fast"], "--mode"),
                 (["--listen", "127.0.0.1:0", "--plant", '{"k": -1}'], "--plant.k"),
                 (["--listen", "127.0.0.1:0", "--plant", '{"nope": 1}'], "nope"))

    def far_side(self, *args):
        return Plantd(*args, command=self.FAR_SIDE)

    @timing  # the watchdog within W ms
    def test_watchdog_when_the_client_stops_talking(self):
        d = self.far_side("--mode", "lockstep", "--watchdog-ms", str(self.W), "--safe-u", "0")
        try:
            s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            s.connect(("127.0.0.1", d.port))
            s.settimeout(2.0)
            s.send(packet(BEGIN, seq=5, dac=30000, seed=3, dt=2e-4))
            ack = struct.unpack(FMT, s.recv(64))
            self.assertEqual(ack[0], MAGIC)
            self.assertEqual(ack[2], BEGIN_ACK)
            self.assertEqual(ack[4], 5, "the ack echoes the begin's seq")
            for k in range(50):
                s.send(packet(COMMAND, seq=k, dac=30000))
                r = struct.unpack(FMT, s.recv(64))
                self.assertEqual((r[2], r[4]), (REPLY, k))
                self.assertEqual(r[8], 30000, "the reply carries the applied DAC code")
                self.assertEqual(r[5] & WATCHDOG_SAFE, 0)
            t_last = time.monotonic()
            line = d.readline((self.W + self.MARGIN) / 1000)
            elapsed = (time.monotonic() - t_last) * 1000
            self.assertIsNotNone(line, f"no watchdog line within {self.W + self.MARGIN} ms")
            self.assertIn("watchdog", line)
            self.assertIn("safe", line)
            self.assertGreaterEqual(elapsed, self.W * 0.9, "the watchdog fired before W ms of silence")
            # From now on replies say so, and the output stays at the safe code (0 V -> 0).
            s.send(packet(COMMAND, seq=50, dac=30000))
            r = struct.unpack(FMT, s.recv(64))
            self.assertNotEqual(r[5] & WATCHDOG_SAFE, 0)
            self.assertEqual(r[8], 0)
            s.close()
        finally:
            rest = d.close()
        self.assertNotIn("watchdog:", rest, "exactly one watchdog line per trip")
        self.assertIn("stopped (SIGTERM)", rest)

    @timing  # the watchdog within W ms
    def test_watchdog_after_kill_9_of_the_client(self):
        d = self.far_side("--mode", "free", "--watchdog-ms", str(self.W))
        client = subprocess.Popen([sys.executable, "-c", CLIENT, "127.0.0.1", str(d.port)],
                                  stdout=subprocess.PIPE, text=True)
        try:
            self.assertEqual(client.stdout.readline().strip(), "driving")
            time.sleep(0.3)  # the client drives at 1 kHz: no watchdog meanwhile
            self.assertIsNone(d.readline(0.0))
            client.send_signal(signal.SIGKILL)
            client.wait(5)
            t_kill = time.monotonic()
            line = d.readline((self.W + self.MARGIN) / 1000)
            elapsed = (time.monotonic() - t_kill) * 1000
            self.assertIsNotNone(line, f"plantd not safe within {self.W + self.MARGIN} ms of kill -9")
            self.assertIn("watchdog", line)
            self.assertIn("safe", line)
            print(f"watchdog line {elapsed:.0f} ms after kill -9 (W = {self.W} ms)", file=sys.stderr)
        finally:
            if client.poll() is None:
                client.kill()
                client.wait()
            client.stdout.close()
            d.close()

    @timing  # the watchdog within W ms
    def test_watchdog_after_kill_9_of_pealab_driving_it(self):
        """The host side is pealab itself (`pealab bench realtime`: RealtimeLoop + UdpStageIo)."""
        d = self.far_side("--mode", "free", "--watchdog-ms", str(self.W))
        host = subprocess.Popen([PEALAB, "bench", "realtime", "--address", f"127.0.0.1:{d.port}",
                                 "--seconds", "60", "--rate", "1000", "--fifo", "0", "--no-mlock"],
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        try:
            time.sleep(1.0)  # begin acknowledged, commands flowing
            self.assertIsNone(host.poll(), "pealab bench realtime ended early")
            self.assertIsNone(d.readline(0.0), "watchdog tripped while pealab was driving")
            host.send_signal(signal.SIGKILL)
            host.wait(5)
            t_kill = time.monotonic()
            line = d.readline((self.W + self.MARGIN) / 1000)
            elapsed = (time.monotonic() - t_kill) * 1000
            self.assertIsNotNone(line, f"plantd not safe within {self.W + self.MARGIN} ms of kill -9 of pealab")
            self.assertIn("watchdog", line)
            self.assertIn("safe", line)
            print(f"watchdog line {elapsed:.0f} ms after kill -9 of pealab (W = {self.W} ms)", file=sys.stderr)
        finally:
            if host.poll() is None:
                host.kill()
                host.wait()
            rest = d.close()
        self.assertRegex(rest, r"[1-9]\d* commands", "pealab drove plantd before the kill")

    def test_malformed_datagrams_get_no_answer(self):
        d = self.far_side("--watchdog-ms", "0")
        try:
            s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            s.connect(("127.0.0.1", d.port))
            s.settimeout(0.3)
            bad_magic = struct.pack(FMT, 0x12345678, 1, BEGIN, 0, 0, 0, 0, 0, 0, 0, 0, 1e-3)
            bad_version = struct.pack(FMT, MAGIC, 2, BEGIN, 0, 0, 0, 0, 0, 0, 0, 0, 1e-3)
            bad_dt = struct.pack(FMT, MAGIC, 1, BEGIN, 0, 0, 0, 0, 0, 0, 0, 0, float("nan"))
            for junk in (b"", b"hello", bad_magic, bad_version, bad_dt, packet(BEGIN, dt=1e-3)[:55]):
                s.send(junk)
                with self.assertRaises(socket.timeout, msg=repr(junk[:8])):
                    s.recv(64)
            s.send(packet(BEGIN, dt=1e-3))  # still alive and answering
            self.assertEqual(struct.unpack(FMT, s.recv(64))[2], BEGIN_ACK)
            s.close()
        finally:
            rest = d.close()
        self.assertIn("6 rejected", rest)

    def test_bad_flags_exit_2_naming_the_flag(self):
        for args, needle in self.BAD_FLAGS:
            r = subprocess.run([*(self.FAR_SIDE or [PEALAB, "plantd"]), *args], capture_output=True, text=True, timeout=10)
            self.assertEqual(r.returncode, 2, (args, r.stdout, r.stderr))
            self.assertIn(needle, r.stderr + r.stdout, args)


if __name__ == "__main__":
    unittest.main()
