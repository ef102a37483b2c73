#!/usr/bin/env python3
"""The C far side (server/examples/far_side, host port) against pealab, as processes:

- a lockstep stage run through `pealab serve --stages` against the C far side equals the same run
  against `pealab plantd` and the in-process simulation, bit for bit (x, u and e), with the
  reference plant, and with sensor noise, a command delay and a structural mode;
- kill -9 of `pealab serve` mid-run: the C far side's watchdog takes its output safe, and with
  --watchdog-ramp-codes it ramps there no faster than its codes per period;
- plantd's protocol and watchdog tests (tests/server/hil/plantd_test.py) pass against it too.
"""
import os
import signal
import subprocess
import sys
import tempfile
import time
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
TESTS = os.path.abspath(os.path.join(HERE, "..", "..", ".."))
sys.path.insert(0, os.path.join(TESTS, "server", "integration"))
sys.path.insert(0, os.path.join(TESTS, "server", "hil"))
import harness  # noqa: E402
import plantd_test  # noqa: E402
from hil_procs import FarSide, free_udp_port, stage_entry, write_stages, sine, on_stage  # noqa: E402

FAR_SIDE = os.environ.get("FAR_SIDE_BIN", "build/far_side_host")
TOKEN = "far-side-test-token-0123456789"


def c_far_side(port, **kw):
    return FarSide(port, command=[FAR_SIDE], **kw)


class LockstepEquality(unittest.TestCase):
    """One server, four far sides: plantd and the C far side, plain and realistic."""

    REALISTIC = ["--noise", "0.004", "--delay-samples", "2", "--resonance-hz", "700", "--resonance-damping", "0.05"]

    @classmethod
    def setUpClass(cls):
        cls.dir = tempfile.mkdtemp(prefix="pealab-far-side-")
        ports = [free_udp_port() for _ in range(4)]
        # This class compares arithmetic, not timing (holding the defaults is the benchmark's job):
        # each sample waits up to 1 s for its reply (reply_timeout: overruns rather than lost
        # samples), and the far sides' watchdogs allow a 2 s stall of a loaded machine.
        w = 2000
        cls.far = [FarSide(ports[0], watchdog_ms=w), c_far_side(ports[1], watchdog_ms=w),
                   FarSide(ports[2], watchdog_ms=w, extra=cls.REALISTIC),
                   c_far_side(ports[3], watchdog_ms=w, extra=cls.REALISTIC)]
        names = ["plantd", "c", "plantd-real", "c-real"]
        stages = [dict(stage_entry(n, p), reply_timeout=1.0) for n, p in zip(names, ports)]
        cls.server = harness.Server("--stages", write_stages(cls.dir, stages), "--no-mlock", token=TOKEN).start()

    @classmethod
    def tearDownClass(cls):
        cls.server.cleanup()
        for f in cls.far:
            f.stop()

    def run_on(self, exp, stage=None):
        body = on_stage(exp, stage) if stage else exp
        st, r = self.server.post("/api/runs", body)
        self.assertEqual(st, 201, r)
        run = self.server.wait_status(r["id"], ("completed", "faulted", "failed", "diverged"), timeout=60)
        self.assertEqual(run["status"], "completed", run)
        if stage:  # a sample without its reply holds the last measurement: that is timing, not arithmetic
            self.assertEqual(run["timing"]["lost"], 0, f"{stage}: a reply missed its sample ({run['timing']})")
            self.assertFalse([f for f in self.far if "watchdog:" in f.text()], "a far side's watchdog tripped")
        st, t = self.server.get(f"/api/runs/{r['id']}/trace?channels=x,u,e" + (",roll" if stage else ""))
        self.assertEqual(st, 200, t)
        if stage:  # a stage trace also holds the slew-limited ramps around the run (roll -1 and 1)
            keep = [i for i, v in enumerate(t["columns"].pop("roll")) if v == 0]
            t["columns"] = {ch: [col[i] for i in keep] for ch, col in t["columns"].items()}
            t["n"] = len(keep)
        return run, t

    def assert_bit_equal(self, a, b, what):
        self.assertEqual(a["n"], b["n"], what)
        for ch in ("x", "u", "e"):
            # JSON numbers are printed round-trip exact: equal text = equal doubles.
            self.assertEqual(a["columns"][ch], b["columns"][ch], f"{what}: channel {ch} differs")

    def test_reference_plant_c_equals_plantd_equals_simulation(self):
        exp = sine(1.0, controller="olnn_smc")
        sim_run, sim = self.run_on(exp)
        plantd_run, plantd = self.run_on(exp, "plantd")
        c_run, c = self.run_on(exp, "c")
        self.assert_bit_equal(c, plantd, "C far side vs plantd")
        self.assert_bit_equal(c, sim, "C far side vs simulation")
        self.assertEqual(c_run["timing"]["ramp"]["u_final"], 0.0)
        self.assertGreater(len(set(c["columns"]["x"])), 100, "the stage moved")

    def test_noise_delay_and_resonance_c_equals_plantd_equals_simulation(self):
        exp = sine(1.0, controller="pid_dob", seed=11)
        sim_exp = dict(exp, backend={"type": "sim", "noise_std": 0.004, "delay_samples": 2,
                                     "resonance": {"freq_hz": 700, "damping": 0.05}})
        _, sim = self.run_on(sim_exp)
        _, plantd = self.run_on(exp, "plantd-real")
        _, c = self.run_on(exp, "c-real")
        self.assert_bit_equal(c, plantd, "C far side vs plantd (noise, delay, mode)")
        # A stage run stores the commanded u (what went out); the simulation stores the voltage
        # applied after the command delay. What the stage measured, and so the error, are equal.
        for ch in ("x", "e"):
            self.assertEqual(c["columns"][ch], sim["columns"][ch], f"C far side vs simulation: channel {ch} differs")
        self.assertEqual(sim["columns"]["u"][2:], c["columns"]["u"][:-2], "the simulation applies u two samples late")
        # The noise is really there (seeded by the begin): the run differs from the noiseless one.
        _, plain = self.run_on(exp, "c")
        self.assertNotEqual(c["columns"]["x"], plain["columns"]["x"])


class Watchdog(unittest.TestCase):
    def test_kill9_of_the_server_leaves_the_c_far_side_safe(self):
        d = tempfile.mkdtemp(prefix="pealab-far-side-")
        port = free_udp_port()
        far = c_far_side(port)
        self.addCleanup(far.stop)
        # reply_timeout 1 s: a loaded machine must not end the run (link lost, then a safe message
        # that disarms the watchdog) before the kill this test is about.
        stage = dict(stage_entry("c", port), reply_timeout=1.0)
        server = harness.Server("--stages", write_stages(d, [stage]), "--no-mlock").start()
        self.addCleanup(server.cleanup)
        st, r = server.post("/api/runs", on_stage(sine(10.0), "c"))
        self.assertEqual(st, 201, r)
        server.wait_status(r["id"], ("running",))
        time.sleep(0.5)
        st, run = server.get(f"/api/runs/{r['id']}")
        self.assertEqual(run["status"], "running", run)
        before = len(far.lines)
        server.proc.send_signal(signal.SIGKILL)
        killed = time.monotonic()
        server.proc.wait()
        t, line = far.wait_line(lambda l: "watchdog:" in l and "safe" in l, timeout=5, after=before)
        self.assertIsNotNone(line, "no watchdog line: " + "".join(l for _, l in far.lines[before:]))
        self.assertIn("DAC code 0", line, "the output went to safe_u 0 V")
        print(f"C far side safe {(t - killed) * 1000:.0f} ms after kill -9 of pealab serve (W = 100 ms)",
              file=sys.stderr)
        # Behaviour, not speed: within W plus a margin a loaded CI machine keeps.
        self.assertLess((t - killed) * 1000, 100 + 1500, line)


class WatchdogRamp(unittest.TestCase):
    def test_the_watchdog_ramps_the_output_down_no_faster_than_its_codes_per_period(self):
        """--watchdog-ramp-codes N: after a trip the applied code falls by at most N per period of
        the far side's own clock (t_far_ns in its replies), down to the safe code."""
        import socket
        import struct
        d = plantd_test.Plantd("--mode", "lockstep", "--watchdog-ms", "100", "--watchdog-ramp-codes", "500",
                               command=[FAR_SIDE])
        try:
            s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            s.connect(("127.0.0.1", d.port))
            s.settimeout(2.0)
            FMT = plantd_test.FMT
            s.send(plantd_test.packet(plantd_test.BEGIN, seq=1, dac=40000, dt=1e-3))
            s.recv(64)
            s.send(plantd_test.packet(plantd_test.COMMAND, seq=0, dac=40000))
            self.assertEqual(struct.unpack(FMT, s.recv(64))[8], 40000)
            line = d.readline(5.0)
            self.assertIsNotNone(line)
            self.assertIn("ramping to safe", line)
            seen = []  # (t_far_ns, applied code) while the ramp runs
            for k in range(1, 2000):
                s.send(plantd_test.packet(plantd_test.COMMAND, seq=k, dac=60000))  # ignored: tripped
                r = struct.unpack(FMT, s.recv(64))
                self.assertNotEqual(r[5] & plantd_test.WATCHDOG_SAFE, 0)
                seen.append((r[7], r[8]))
                if r[8] == 0:
                    break
                time.sleep(0.0005)
            self.assertEqual(seen[-1][1], 0, "the ramp reached the safe code")
            self.assertGreater(len({c for _, c in seen}), 20, "it went down in steps, not at once")
            for (t0, c0), (t1, c1) in zip(seen, seen[1:]):
                self.assertLessEqual(c1, c0)
                periods = (t1 - t0) // 1_000_000 + 1
                self.assertLessEqual(c0 - c1, 500 * periods, (t0, c0, t1, c1))
            s.close()
        finally:
            d.close()


class FarSideProtocol(plantd_test.PlantdTest):
    """plantd's own tests, run against the C far side."""
    FAR_SIDE = [FAR_SIDE]
    BAD_FLAGS = ((["--listen", "127.0.0.1:0", "--drop", "2"], "--drop"),
                 (["--listen", "nowhere"], "--listen"),
                 (["--listen", "127.0.0.1:0", "--mode", "fast"], "--mode"),
                 (["--listen", "127.0.0.1:0", "--watchdog-ms", "-5"], "--watchdog-ms"),
                 (["--listen", "127.0.0.1:0", "--rt-priority", "100"], "--rt-priority"),
                 (["--mode", "free"], "--listen"))


if __name__ == "__main__":
    unittest.main()
