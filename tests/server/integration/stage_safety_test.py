"""A stage that cannot be hurt, end to end: `pealab serve --stages` driving `pealab plantd` through
a tampering UDP relay (in this file) that records every DAC code on the wire and rewrites replies.

- the far side's flags: a reply with the watchdog bit (and applied code 0), the ADC-overrange bit,
  an unknown fault bit, a code at the ADC's rail, or an applied code off the command faults the
  run, with a reason naming it; SIGSTOP of the server trips plantd's watchdog and the run faults
  on the first reply that says so;
- a window covering the whole measurable range is refused at start (exit 2); dt below min_dt is
  a 400 naming dt; the default overrun policy is 10 in a row;
- the latched e-stop: every stage latched (stored, survives a restart), new runs 409 until a
  reset, itself refused while the far side still reports a fault;
- slew from the first command to the last: no two consecutive codes on the wire differ by more
  than max_slew dt + 1 code, the pre-/post-roll stored and flagged, u never above u_max;
- controllers that throw 42 or never return: `failed` with the reason; the supervisor faults a
  hung stage run, ramps the stage safe and holds it until the far side confirms; stop and e-stop
  say "confirmed": false; SIGTERM exits within 5 s, the stage made safe first.
"""
import json
import os
import signal
import socket
import struct
import subprocess
import tempfile
import threading
import time
import unittest

import harness
from stages_test import Plantd, free_udp_port, write_stages
from stages_test import stage_entry as stage

TOKEN = "stage-safety-token-0123456789"
PLUGINS = {os.path.basename(p).replace("test_plugin_", "").replace(".so", ""): p
           for p in os.environ.get("PEALAB_TEST_PLUGINS", "").split(",") if p}

FMT = "<IHBBIIqqIIQd"  # protocol.hpp: magic, version, type, reserved, seq, status, t_host, t_far, dac, adc, seed, dt
BEGIN, COMMAND, SAFE, BEGIN_ACK, REPLY, SAFE_ACK = 0x01, 0x02, 0x03, 0x81, 0x82, 0x83
WATCHDOG, SAFE_BIT, OVERRANGE, FAR_FAULT = 1 << 1, 1 << 2, 1 << 3, 1 << 6
LSB = 10.0 / 65535.0  # the default DAC: 16 bits over 0..10 V


class Relay:
    """A UDP relay between pealab serve (the host) and plantd (the far side). It records every
    host -> far message (type, seq, dac code) and passes each reply through `tamper`."""

    def __init__(self, far_port):
        self.far = ("127.0.0.1", far_port)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.port = self.sock.getsockname()[1]
        self.up = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.up.connect(self.far)
        self.host = None
        self.sent = []  # (time, type, seq, dac_code) host -> far
        self.tamper = None  # fn(fields list) -> fields list or None (drop)
        self.lock = threading.Lock()
        self.stopped = False
        threading.Thread(target=self._down, daemon=True).start()
        threading.Thread(target=self._up, daemon=True).start()

    def _down(self):  # host -> far
        while not self.stopped:
            try:
                data, addr = self.sock.recvfrom(2048)
            except OSError:
                return
            self.host = addr
            if len(data) == 56:
                f = struct.unpack(FMT, data)
                with self.lock:
                    self.sent.append((time.monotonic(), f[2], f[4], f[8]))
            try:
                self.up.send(data)
            except OSError:
                pass

    def _up(self):  # far -> host
        while not self.stopped:
            try:
                data = self.up.recv(2048)
            except OSError:
                if self.stopped:
                    return
                time.sleep(0.001)
                continue
            tamper = self.tamper
            if tamper and len(data) == 56:
                f = tamper(list(struct.unpack(FMT, data)))
                if f is None:
                    continue
                data = struct.pack(FMT, *f)
            if self.host:
                self.sock.sendto(data, self.host)

    def codes(self):
        with self.lock:
            return list(self.sent)

    def close(self):
        self.stopped = True
        self.sock.close()
        self.up.close()


def run_on(name, duration=3.0, controller="pid_dob", params=None, **over):
    e = {"name": "safety", "duration": duration, "settle": 0.1, "dt": 0.001, "seed": 3,
         "reference": {"type": "sine", "amplitude": 2.0, "frequency": 1.0, "offset": 5.0},
         "controller": {"type": controller, "params": params or {}},
         "backend": {"type": "stage", "name": name},
         # Overruns counted, not faulted (the default faults after 10 in a row, checked below):
         # a loaded test machine stalls a loop without SCHED_FIFO; these tests are about the rest.
         "realtime": {"max_consecutive_overruns": 0}}
    e.update(over)
    return e


def sim(exp):
    """The same experiment on the simulated stage."""
    e = dict(exp, backend={"type": "sim"})
    e.pop("realtime", None)
    return e


class Rig:
    """plantd, a relay in front of it and a server whose stage `bench-1` goes through the relay."""

    def __init__(self, test, safety=None, plugins=False, extra_stages=(), relay=True):
        self.dir = tempfile.mkdtemp(prefix="pealab-safety-")
        self.plantd = Plantd(free_udp_port())
        test.addCleanup(self.plantd.stop)
        self.relay = Relay(self.plantd.port)
        test.addCleanup(self.relay.close)
        port = self.relay.port if relay else self.plantd.port
        self.stages = write_stages(self.dir, [stage("bench-1", port, **(safety or {}))] + list(extra_stages))
        args = ["--stages", self.stages, "--no-mlock"]
        if plugins:
            pdir = os.path.join(self.dir, "plugins")
            os.makedirs(pdir)
            for kind in ("throw42", "hang"):
                os.symlink(PLUGINS[kind], os.path.join(pdir, os.path.basename(PLUGINS[kind])))
            args += ["--plugins", pdir]
        self.args = args
        self.server = harness.Server(*args, db_dir=self.dir, token=TOKEN).start()
        test.addCleanup(self.server.cleanup)

    def restart(self):
        self.server.stop()
        self.server = harness.Server(*self.args, db_dir=self.dir, token=TOKEN).start()

    def start(self, exp):
        st, r = self.server.post("/api/runs", exp)
        assert st == 201, (st, r)
        return r["id"]


def tamper_after(n, change):
    """Replies from the n-th one on are changed by `change(fields)`."""
    count = [0]

    def tamper(f):
        if f[2] == REPLY:
            count[0] += 1
            if count[0] > n:
                change(f)
        return f
    return tamper


class FarSideFlagsTest(unittest.TestCase):
    def faulted_by(self, change, after=300):
        rig = Rig(self)
        rig.relay.tamper = tamper_after(after, change)
        rid = rig.start(run_on("bench-1"))
        # Slow polls: the relay runs in this process, and a contract check per answer would starve it.
        run = rig.server.wait_status(rid, ("faulted", "completed", "failed", "stopped"), timeout=20, interval=0.25)
        self.assertEqual(run["status"], "faulted", run)
        # Within one sample of the first tampered reply (the pre-roll, if any, comes before).
        self.assertLessEqual(run["samples"], after + 60, run["samples"])
        self.assertEqual(run["timing"]["ramp"]["u_final"], 0.0)
        return run, rig

    def test_reply_with_the_watchdog_bit_and_applied_code_0_faults_naming_the_watchdog(self):
        def change(f):
            f[5] |= WATCHDOG
            f[8] = 0
        run, _ = self.faulted_by(change)
        self.assertIn("watchdog", run["reason"])
        self.assertEqual(run["reason"], "far side: watchdog tripped, output safe")

    def test_the_adc_overrange_bit_faults_naming_the_range(self):
        def change(f):
            f[5] |= OVERRANGE
        run, _ = self.faulted_by(change)
        self.assertIn("range", run["reason"])

    def test_an_unknown_fault_bit_faults(self):
        def change(f):
            f[5] |= 1 << 9
        run, _ = self.faulted_by(change)
        self.assertIn("unknown fault flag", run["reason"])

    def test_a_measurement_at_the_adc_rail_faults(self):
        def change(f):
            f[9] = 65535
        run, _ = self.faulted_by(change)
        self.assertEqual(run["reason"], "measurement at the ADC rail")

    def test_an_applied_code_off_the_command_for_max_lost_samples_faults(self):
        def change(f):
            f[8] = (f[8] + 100) % 65536
        run, _ = self.faulted_by(change)
        self.assertTrue(run["reason"].startswith("far side: applied DAC code differs from the command"), run["reason"])

    def test_sigstop_of_the_server_trips_the_watchdog_and_the_run_faults_naming_it(self):
        rig = Rig(self, relay=False)  # plantd itself: nothing tampers, nothing slows the replies
        rid = rig.start(run_on("bench-1", duration=5.0))
        rig.server.wait_status(rid, ("running",))
        time.sleep(0.5)
        os.kill(rig.server.proc.pid, signal.SIGSTOP)
        time.sleep(0.3)  # plantd's watchdog: 100 ms
        os.kill(rig.server.proc.pid, signal.SIGCONT)
        run = rig.server.wait_status(rid, ("faulted", "completed", "failed", "stopped"), timeout=20)
        self.assertEqual(run["status"], "faulted", run)
        self.assertIn("watchdog", run["reason"])
        self.assertLess(run["samples"], run["total_steps"])


class StagesFileTest(unittest.TestCase):
    def serve(self, stages):
        d = tempfile.mkdtemp(prefix="pealab-safety-")
        path = write_stages(d, stages)
        p = subprocess.run([harness.PEALAB, "serve", "--listen", "127.0.0.1:0", "--db", os.path.join(d, "x.db"),
                            "--stages", path], capture_output=True, timeout=20)
        return p.returncode, p.stderr.decode()

    def test_a_window_covering_the_whole_measurable_range_is_refused_at_start(self):
        s = stage("bench-1", 9750, x_min=-0.5, x_max=15.5)
        s["calibration"] = {"adc": {"bits": 16, "v_min": 0, "v_max": 15}}
        rc, err = self.serve([s])
        self.assertEqual(rc, 2, err)
        self.assertIn("stages[0].safety.x_min", err)
        self.assertIn("stages[0].safety.x_max", err)
        self.assertIn("measurable range [0, 15] um", err)

    def test_a_stage_run_below_min_dt_is_400_naming_dt_and_the_overrun_default_is_10(self):
        rig = Rig(self, safety={"min_dt": 0.0005})
        st, r = rig.server.post("/api/runs", run_on("bench-1", dt=0.0002))
        self.assertEqual((st, r.get("field")), (400, "dt"), r)
        self.assertIn("min_dt", r["error"])
        exp = run_on("bench-1", duration=0.3)
        del exp["realtime"]
        rid = rig.start(exp)
        run = rig.server.wait_status(rid, ("completed", "faulted", "failed"), timeout=20)
        self.assertEqual(run["config"]["realtime"]["max_consecutive_overruns"], 10)
        rid = rig.start(run_on("bench-1", duration=0.3, realtime={"max_consecutive_overruns": 0}))
        run = rig.server.wait_status(rid, ("completed", "faulted", "failed"), timeout=20)
        self.assertEqual(run["config"]["realtime"]["max_consecutive_overruns"], 0)


class EstopTest(unittest.TestCase):
    def test_the_estop_latches_every_stage_until_a_reset_the_far_side_allows_and_survives_a_restart(self):
        other = Plantd(free_udp_port())
        self.addCleanup(other.stop)
        rig = Rig(self, extra_stages=[stage("bench-2", other.port)])
        rid = rig.start(run_on("bench-1", duration=5.0))
        rig.server.wait_status(rid, ("running",))
        time.sleep(0.3)
        st, r = rig.server.post("/api/estop")
        self.assertEqual(st, 200, r)
        acts = {a["stage"]: a for a in r["stages"]}
        self.assertEqual(acts["bench-1"]["run_id"], rid)
        self.assertTrue(acts["bench-1"]["confirmed"])
        self.assertEqual(acts["bench-2"]["action"], "safe_u commanded")
        self.assertTrue(all(a["latched"] for a in r["stages"]))
        run = rig.server.wait_status(rid, ("faulted", "completed"), timeout=10)
        self.assertEqual((run["status"], run["reason"]), ("faulted", "emergency stop"))
        # Latched: refused with 409 naming the stage and the reset.
        time.sleep(0.2)
        for name in ("bench-1", "bench-2"):
            st, r = rig.server.post("/api/runs", run_on(name))
            self.assertEqual(st, 409, r)
            self.assertEqual(r["error"], f"stage '{name}' is e-stopped; POST /api/estop/reset to release it")
        st, s = rig.server.get("/api/stages")
        b1 = [x for x in s["stages"] if x["name"] == "bench-1"][0]
        self.assertEqual(b1["estop"]["latched"], True)
        self.assertEqual(b1["estop"]["reason"], "emergency stop")
        self.assertIsInstance(b1["estop"]["at"], str)
        # The reset is token-guarded.
        st, r = rig.server.post("/api/estop/reset", {}, auth=False)
        self.assertEqual(st, 401)
        # It survives a restart.
        rig.restart()
        st, r = rig.server.post("/api/runs", run_on("bench-1"))
        self.assertEqual(st, 409, r)
        # Refused while the far side still reports a fault (a fault bit in every answer).
        def fault_everything(f):
            f[5] |= FAR_FAULT
            return f
        rig.relay.tamper = fault_everything
        st, r = rig.server.post("/api/estop/reset", {"stage": "bench-1"})
        self.assertEqual(st, 409, r)
        self.assertIn("still reports a fault", r["error"])
        rig.relay.tamper = None
        st, r = rig.server.post("/api/estop/reset", {"stage": "bench-9"})
        self.assertEqual((st, r.get("field")), (400, "stage"), r)
        st, r = rig.server.post("/api/estop/reset", {"stage": "bench-1"})
        self.assertEqual(st, 200, r)
        self.assertEqual(r["stages"], [{"stage": "bench-1", "released": True}])
        rid = rig.start(run_on("bench-1", duration=0.3))
        self.assertEqual(rig.server.wait_status(rid, ("completed", "faulted"), timeout=10)["status"], "completed")
        st, r = rig.server.post("/api/runs", run_on("bench-2"))
        self.assertEqual(st, 409, "bench-2 is still latched")
        st, r = rig.server.post("/api/estop/reset")
        self.assertEqual(st, 200, r)

    def test_runs_created_while_an_estop_is_answered_are_faulted_and_listed_or_refused(self):
        rig = Rig(self)
        for _ in range(10):
            results = {}

            def create():
                results["run"] = rig.server.post("/api/runs", run_on("bench-1", duration=5.0))

            def estop():
                results["estop"] = rig.server.post("/api/estop")
            threads = [threading.Thread(target=create), threading.Thread(target=estop)]
            for t in threads:
                t.start()
            for t in threads:
                t.join()
            st, r = results["run"]
            est, e = results["estop"]
            self.assertEqual(est, 200, e)
            if st == 201:
                self.assertEqual(e["stages"][0]["run_id"], r["id"], "a run created before the answer is listed")
                run = rig.server.wait_status(r["id"], ("faulted", "completed", "stopped", "failed"), timeout=10)
                self.assertEqual((run["status"], run["reason"]), ("faulted", "emergency stop"))
            else:
                self.assertEqual(st, 409, r)
                self.assertIsNone(e["stages"][0]["run_id"])
            for _ in range(100):  # the stage is free once the run has ramped and been stored
                st, s = rig.server.get("/api/stages")
                if s["stages"][0]["run_id"] is None:
                    break
                time.sleep(0.05)
            st, r = rig.server.post("/api/estop/reset")
            self.assertEqual(st, 200, r)


class SlewTest(unittest.TestCase):
    def test_no_two_consecutive_codes_on_the_wire_differ_by_more_than_the_slew_step_plus_one_code(self):
        # max_slew 200 V/s at dt 1 ms: 0.2 V a sample; the hold voltage is volts away from safe_u 0.
        rig = Rig(self, safety={"max_slew": 200.0, "ramp_time": 0.05, "u_max": 9.0})
        rid = rig.start(run_on("bench-1", duration=1.0, controller="pid_dob", params={"kp": 50}))
        run = rig.server.wait_status(rid, ("completed", "faulted", "failed", "stopped"), timeout=20)
        self.assertIn(run["status"], ("completed", "faulted"), run)
        codes = [c for c in rig.relay.codes() if c[1] in (BEGIN, COMMAND, SAFE)]
        self.assertGreater(len(codes), 1000)
        self.assertEqual(codes[0][1], BEGIN)
        self.assertEqual(codes[0][3], 0, "the first code is safe_u's: where the stage rests")
        step = round(200.0 * 0.001 / LSB) + 1  # max_slew dt in codes, plus one code
        worst = max(abs(b[3] - a[3]) for a, b in zip(codes, codes[1:]))
        self.assertLessEqual(worst, step, "a jump on the wire")
        self.assertEqual(codes[-1][1], SAFE)
        self.assertEqual(codes[-1][3], 0)
        self.assertTrue(all(c[3] * LSB <= 9.0 for c in codes), "a code above u_max on the wire")
        # The pre- and post-roll are in the stored trace, flagged.
        st, t = rig.server.get(f"/api/runs/{rid}/trace?channels=t,u,roll")
        self.assertEqual(st, 200, t)
        roll, u = t["columns"]["roll"], t["columns"]["u"]
        self.assertEqual(roll[0], -1)
        self.assertEqual(roll[-1], 1)
        self.assertEqual(roll.count(-1), run["timing"]["pre_roll"])
        self.assertGreater(run["timing"]["pre_roll"], 5)
        self.assertEqual(roll.count(1), run["timing"]["post_roll"])
        self.assertTrue(all(v <= 9.0 for v in u if v is not None), "stored u above u_max")
        self.assertEqual(u[-1], 0.0)


@unittest.skipUnless("hang" in PLUGINS and "throw42" in PLUGINS, "needs PEALAB_TEST_PLUGINS (throw42, hang)")
class ControllerTest(unittest.TestCase):
    def test_a_plugin_throwing_42_in_create_or_step_fails_the_run_with_the_reason(self):
        rig = Rig(self, plugins=True)
        for kind, where in (("test_throw42_create", "create"), ("test_throw42_step", "step")):
            for exp in (run_on("bench-1", controller=kind, params={"after": 50}),
                        sim(run_on("bench-1", controller=kind, params={"after": 50}))):
                st, r = rig.server.post("/api/runs", exp)
                self.assertEqual(st, 201, r)
                run = rig.server.wait_status(r["id"], ("failed", "faulted", "completed"), timeout=20)
                self.assertEqual(run["status"], "failed", run)
                self.assertIn(f"threw in {where}: an exception that is not a std::exception", run["reason"])
        st, h = rig.server.get("/api/health")
        self.assertEqual(st, 200, "the server lives on")

    def test_a_hung_plugin_on_a_stage_is_faulted_made_safe_and_sigterm_still_exits(self):
        rig = Rig(self, plugins=True)
        rid = rig.start(run_on("bench-1", duration=10.0, controller="test_hang", params={"after": 300}))
        run = rig.server.wait_status(rid, ("faulted", "failed", "completed"), timeout=20)
        self.assertEqual(run["status"], "faulted", run)
        self.assertEqual(run["reason"], "controller did not return within 10 ms (10 periods)")
        st, r = rig.server.post(f"/api/runs/{rid}/stop")
        self.assertEqual(st, 409, r)
        # The supervisor ramped to safe_u and sent safe, from its own thread.
        time.sleep(0.3)
        sent = rig.relay.codes()
        self.assertEqual(sent[-1][1], SAFE)
        self.assertEqual(sent[-1][3], 0)
        # Confirmed by plantd: the stage is free again (the hung thread still holds its plugin).
        st, s = rig.server.get("/api/stages")
        self.assertIsNone(s["stages"][0]["held"])
        st, e = rig.server.post("/api/estop")
        self.assertEqual(st, 200, e)
        t0 = time.monotonic()
        self.assertEqual(rig.server.stop(signal.SIGTERM, timeout=10), 0)
        self.assertLess(time.monotonic() - t0, 5.0)

    def test_a_hung_plugin_in_a_simulated_run_stop_says_unconfirmed_and_sigterm_exits_in_5_s(self):
        rig = Rig(self, plugins=True)
        exp = dict(sim(run_on("bench-1", duration=10.0, controller="test_hang", params={"after": 300})), pace="realtime")
        st, r = rig.server.post("/api/runs", exp)
        self.assertEqual(st, 201, r)
        rid = r["id"]
        rig.server.wait_status(rid, ("running",))
        time.sleep(0.8)
        st, r = rig.server.post(f"/api/runs/{rid}/stop")
        self.assertEqual(st, 202, r)
        self.assertEqual(r["confirmed"], False)
        t0 = time.monotonic()
        self.assertEqual(rig.server.stop(signal.SIGTERM, timeout=10), 0)
        self.assertLess(time.monotonic() - t0, 5.0)
        rig.server = harness.Server(*rig.args, db_dir=rig.dir, token=TOKEN).start()
        st, run = rig.server.get(f"/api/runs/{rid}")
        self.assertEqual(run["status"], "failed", run)
        self.assertIn("did not return", run["reason"])


if __name__ == "__main__":
    unittest.main()
