#!/usr/bin/env python3
"""Every hazard of a real stage, end to end: `pealab serve --stages` drives `pealab plantd`
(lockstep, the reference stage) through a tampering UDP relay (udp_relay.py) that logs every
datagram and, on request, drops, delays, reorders, stalls or rewrites them. One class per row of
the hazard table in web/docs/guides/real-stages.md; ctest runs each class as its own test.

What is checked is what a stage's owner cares about: the run's stored status and reason, and the
DAC codes that actually went out on the wire.
"""
import json
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "integration"))
import harness  # noqa: E402
from hil_procs import FarSide, free_udp_port, stage_entry, write_stages, sine  # noqa: E402
from hil_procs import on_stage as stage_experiment  # noqa: E402
from udp_relay import (Relay, BEGIN, COMMAND, SAFE, REPLY, WATCHDOG_SAFE, SAFE_FLAG,  # noqa: E402
                       ADC_OVERRANGE)

TOKEN = "hazards-test-token-0123456789"
PLUGINS = os.environ.get("PEALAB_HAZARD_PLUGINS", "")
DAC_LSB = 10.0 / 65535  # the reference DAC: 16 bits over 0..10 V
FINAL = ("completed", "faulted", "failed", "stopped", "diverged", "interrupted")


def on_stage(exp, name):
    """`exp` on stage `name`, overruns counted but not faulting (max_consecutive_overruns 0): each
    hazard here is about something else, and a shared test machine can stall a loop for ten
    samples in a row; the overrun policy has tests of its own."""
    e = stage_experiment(exp, name)
    e.setdefault("realtime", {"max_consecutive_overruns": 0})
    return e


def code_of(v):
    return int(v / DAC_LSB + 0.5)


class Rig:
    """plantd <- relay <- pealab serve --stages, one stage `bench` at the relay's port."""

    def __init__(self, test, serve_args=(), far_args=(), db_dir=None, reply_timeout=1.0, **safety):
        """reply_timeout (s): how long a sample waits for its reply. 1 s (the stages file's
        maximum) keeps a loaded machine from ending a run `link lost` before the hazard a test
        is about; LinkLost passes None, the default deadline."""
        self.dir = db_dir or tempfile.mkdtemp(prefix="pealab-hazard-")
        self.far = FarSide(free_udp_port(), extra=far_args)
        test.addCleanup(self.far.stop)
        self.relay = Relay(self.far.port)
        test.addCleanup(self.relay.stop)
        self.safety = safety
        entry = stage_entry("bench", self.relay.port, **safety)
        if reply_timeout is not None:
            entry["reply_timeout"] = reply_timeout
        self.stages_file = write_stages(self.dir, [entry])
        self.serve_args = ["--stages", self.stages_file, "--no-mlock", *serve_args]
        self.server = harness.Server(*self.serve_args, db_dir=self.dir, token=TOKEN).start()
        test.addCleanup(self.server.cleanup)
        self.test = test

    def restart(self):
        self.server.stop()
        self.server = harness.Server(*self.serve_args, db_dir=self.dir, token=TOKEN).start()
        self.test.addCleanup(self.server.cleanup)

    def start(self, exp):
        st, r = self.server.post("/api/runs", on_stage(exp, "bench"))
        self.test.assertEqual(st, 201, r)
        self.server.wait_status(r["id"], ("running",) + FINAL, timeout=20)
        return r["id"]

    def wait_samples(self, run_id, n, timeout=20):
        """Waits until the run has done n samples (its live sample count)."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            st, run = self.server.get(f"/api/runs/{run_id}")
            if run.get("status") in FINAL:
                return run
            if (run.get("samples") or 0) >= n:
                return run
            time.sleep(0.02)
        raise AssertionError(f"run {run_id} did not reach {n} samples")

    def final(self, run_id, timeout=20):
        return self.server.wait_status(run_id, FINAL, timeout=timeout)

    def trace(self, run_id, channels="x,u"):
        st, t = self.server.get(f"/api/runs/{run_id}/trace?channels={channels}")
        self.test.assertEqual(st, 200, t)
        return t

    def up(self, types=(BEGIN, COMMAND, SAFE)):
        """The host's datagrams to the far side, in order."""
        return [r for r in self.relay.records() if r["dir"] == "up" and r["type"] in types]


def first_tampered_seq(records):
    """The seq of the first reply the relay forwarded after its last rule change."""
    t_rule = [r["t_ns"] for r in records if r["dir"] == "rule"][-1]
    return next(r["seq"] for r in records if r["dir"] == "down" and r["type"] == REPLY and r["t_ns"] > t_rule)


def run_ids(answer):
    """Every run id an answer names (values of `run_id` keys, at any depth)."""
    out = []
    if isinstance(answer, dict):
        for k, v in answer.items():
            if k == "run_id" and isinstance(v, int):
                out.append(v)
            else:
                out += run_ids(v)
    elif isinstance(answer, list):
        for v in answer:
            out += run_ids(v)
    return out


def wire_steps(records, start_code):
    """The DAC code sequence on the wire from the stage's output before the run: (steps, codes)."""
    codes = [start_code] + [r["dac"] for r in records]
    return [abs(b - a) for a, b in zip(codes, codes[1:])], codes


class FarSideSafe(unittest.TestCase):
    """The far side took its output safe (watchdog) or says so: the run faults within a sample."""

    def test_sigstop_of_the_server_for_200_ms_trips_the_watchdog_and_faults_the_run(self):
        rig = Rig(self)
        run_id = rig.start(sine(5.0))
        self.assertEqual(rig.wait_samples(run_id, 500)["status"], "running")
        before = len(rig.far.lines)
        rig.server.proc.send_signal(signal.SIGSTOP)
        time.sleep(0.2)  # plantd's watchdog is 100 ms
        rig.server.proc.send_signal(signal.SIGCONT)
        t, line = rig.far.wait_line(lambda l: "watchdog" in l, 5, after=before)
        self.assertIsNotNone(line, "plantd's watchdog did not trip during the stall")
        run = rig.final(run_id)
        self.assertEqual(run["status"], "faulted", run)
        self.assertIn("watchdog", run["reason"])
        # Within one sample of the first reply that said so: the server did not go on "driving".
        downs = [r for r in rig.relay.records() if r["dir"] == "down" and r["type"] == REPLY]
        first = next(r["seq"] for r in downs if r["status"] & WATCHDOG_SAFE)
        self.assertLessEqual(run["samples"], first + 3, (run["samples"], first))

    def test_a_reply_carrying_the_watchdog_bit_faults_the_run_within_one_sample(self):
        rig = Rig(self)
        run_id = rig.start(sine(5.0))
        rig.wait_samples(run_id, 300)
        rig.relay.set(status_or=WATCHDOG_SAFE, dac_code=0)
        run = rig.final(run_id)
        self.assertEqual(run["status"], "faulted", run)
        self.assertIn("watchdog", run["reason"])
        self.assertLessEqual(run["samples"], first_tampered_seq(rig.relay.records()) + 3)

    def test_a_reply_saying_the_output_is_at_a_safe_message_faults_the_run(self):
        rig = Rig(self)
        run_id = rig.start(sine(5.0))
        rig.wait_samples(run_id, 300)
        rig.relay.set(status_or=SAFE_FLAG)
        run = rig.final(run_id)
        self.assertEqual(run["status"], "faulted", run)
        self.assertIn("far side", run["reason"])

    def test_an_applied_dac_code_that_is_not_the_command_faults_the_run(self):
        rig = Rig(self)
        run_id = rig.start(sine(5.0))
        rig.wait_samples(run_id, 300)
        rig.relay.set(dac_code=0)  # the far side "applies" 0 V whatever the host commands
        run = rig.final(run_id)
        self.assertEqual(run["status"], "faulted", run)
        self.assertIn("dac", run["reason"].lower())


class LinkLost(unittest.TestCase):
    """No measurement for max_lost samples in a row: faulted `link lost`, ramped, trace stored."""

    def test_dropped_replies_fault_the_run_and_the_ramp_still_goes_out(self):
        rig = Rig(self, reply_timeout=None, max_lost=20)
        run_id = rig.start(sine(5.0))
        rig.wait_samples(run_id, 400)
        rig.relay.set(drop_replies=True)
        run = rig.final(run_id)
        self.assertEqual(run["status"], "faulted", run)
        self.assertTrue(run["reason"].startswith("link lost"), run["reason"])
        self.assertGreaterEqual(run["timing"]["lost"], 20)
        # The trace holds the run's samples and the ramps around them (flagged in `roll`).
        self.assertEqual(rig.trace(run_id)["n"], run["samples"] + run["timing"]["pre_roll"] + run["timing"]["post_roll"])
        # The commands still reach the far side: the last one is safe_u, then the safe message.
        up = rig.up()
        self.assertEqual(up[-1]["type"], SAFE)
        commands = [r for r in up if r["type"] == COMMAND]
        self.assertEqual(commands[-1]["dac"], 0)

    def test_replies_later_than_their_sample_are_not_measurements(self):
        rig = Rig(self, reply_timeout=None, max_lost=20)
        run_id = rig.start(sine(5.0))
        rig.wait_samples(run_id, 400)
        rig.relay.set(delay_down_ms=5)  # 5 periods late: always the reply to an older command
        run = rig.final(run_id)
        self.assertEqual(run["status"], "faulted", run)
        self.assertTrue(run["reason"].startswith("link lost"), run["reason"])
        self.assertGreater(run["timing"]["late"], 0)

    def test_reordered_replies_are_counted_and_never_taken_for_another_sample(self):
        # In lockstep a reply can only be overtaken once its sample gave up on it (the next
        # command goes out after that): every swap costs one sample. max_lost 1000 keeps a loaded
        # machine's stalls from adding up to a link loss within the 0.2 s of swapping.
        rig = Rig(self, reply_timeout=None, max_lost=1000)
        run_id = rig.start(sine(2.0))
        rig.wait_samples(run_id, 400)
        rig.relay.set(reorder_down=True)
        time.sleep(0.2)
        rig.relay.set()
        run = rig.final(run_id)
        self.assertEqual(run["status"], "completed", run)
        self.assertGreater(run["timing"]["lost"], 0)
        self.assertGreater(run["timing"]["late"], 0)
        # Every stored measurement is the reply to its own sample's command, or the one before
        # held (a lost sample); never the reply to another command. The relay logged every reply.
        adc = {r["seq"]: r["adc"] for r in rig.relay.records() if r["dir"] == "down" and r["type"] == REPLY}
        cols = rig.trace(run_id, "x,roll")["columns"]
        # The run's own rows (roll 0); the ramps around them are flagged -1 and 1.
        x = [v for v, r in zip(cols["x"], cols["roll"]) if r == 0]
        um = lambda code: 0.0 + 1.0 * (0.0 + code * (20.0 / 65535.0))  # the stage's ADC calibration
        # Trace row i is the measurement of the stage's sample i + o (o: samples before the trace).
        rows = range(1, min(200, len(x)))
        fits = lambda o: sum(i - 1 + o in adc and x[i] == um(adc[i - 1 + o]) for i in rows)
        o = max(range(0, 500), key=fits)
        self.assertGreater(fits(o), len(rows) // 2, "no alignment of the trace with the replies")
        held = 0
        for i in range(1, len(x)):
            if i - 1 + o in adc and x[i] == um(adc[i - 1 + o]):
                continue
            self.assertEqual(x[i], x[i - 1], f"row {i}: {x[i]} is neither its reply's measurement nor the last one held")
            held += 1
        self.assertGreater(held, 0)

    def test_a_network_stall_faults_the_run_and_the_far_side_goes_safe(self):
        rig = Rig(self, reply_timeout=None)
        run_id = rig.start(sine(5.0))
        rig.wait_samples(run_id, 400)
        before = len(rig.far.lines)
        rig.relay.set(stall_ms=400)
        run = rig.final(run_id)
        self.assertEqual(run["status"], "faulted", run)
        self.assertTrue(run["reason"].startswith("link lost") or "watchdog" in run["reason"], run["reason"])
        t, line = rig.far.wait_line(lambda l: "watchdog" in l and "safe" in l, 5, after=before)
        self.assertIsNotNone(line, "the far side did not go safe during the stall")


class AdcRail(unittest.TestCase):
    """A measurement at the ADC's first or last code is clipped, not measured: the run faults."""

    def test_a_measurement_at_the_lowest_code_faults_the_run(self):
        rig = Rig(self)  # x window [-1, 16] um: code 0 (0 um) is inside it, only the rail check can catch it
        run_id = rig.start(sine(5.0))
        rig.wait_samples(run_id, 300)
        rig.relay.set(adc_code=0)
        run = rig.final(run_id)
        self.assertEqual(run["status"], "faulted", run)
        self.assertIn("rail", run["reason"])

    def test_the_far_sides_overrange_flag_faults_the_run(self):
        rig = Rig(self)
        run_id = rig.start(sine(5.0))
        rig.wait_samples(run_id, 300)
        rig.relay.set(status_or=ADC_OVERRANGE)
        run = rig.final(run_id)
        self.assertEqual(run["status"], "faulted", run)
        self.assertTrue("range" in run["reason"] or "rail" in run["reason"], run["reason"])

    def test_a_safety_window_that_could_never_trip_is_refused_at_start(self):
        d = tempfile.mkdtemp(prefix="pealab-hazard-")
        stages = write_stages(d, [stage_entry("bench", 9750, x_min=-1.0, x_max=25.0)])  # ADC measures 0..20 um
        p = subprocess.Popen([harness.PEALAB, "serve", "--listen", "127.0.0.1:0", "--db", os.path.join(d, "x.db"),
                              "--stages", stages], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        try:
            out, err = p.communicate(timeout=20)
        except subprocess.TimeoutExpired:
            p.kill()
            out, err = p.communicate()
            self.fail("pealab serve started with a window that covers the whole measurable range: " + out[-300:])
        self.assertEqual(p.returncode, 2, err)
        self.assertIn("stages[0].safety.x_m", err)


class OverSlew(unittest.TestCase):
    """No two consecutive DAC codes on the wire differ by more than max_slew dt + 1 LSB: from the
    stage's output before the run, through the begin and every command, to the ramp back."""

    def check_wire(self, rig, max_slew, dt, start_code=0):
        up = rig.up()
        steps, codes = wire_steps(up, start_code)
        limit = max_slew * dt / DAC_LSB + 1
        worst = max(range(len(steps)), key=lambda i: steps[i])
        self.assertLessEqual(steps[worst], limit,
                             f"step {worst}: {codes[worst]} -> {codes[worst + 1]} ({up[worst]['type']=}), "
                             f"limit {limit:.1f} codes")
        return codes

    def test_the_first_command_a_step_and_the_ramp_back_obey_max_slew(self):
        rig = Rig(self, max_slew=200.0, ramp_time=0.1)  # 0.2 V a sample at 1 kHz
        # Held at 8 um (8.09 V) from the start, a step to 3 um, back to 8: every move is slew-limited.
        exp = sine(0.6, controller="pid_dob", reference={"type": "step", "initial": 8.0, "final": 3.0, "time": 0.2})
        run_id = rig.start(exp)
        run = rig.final(run_id)
        self.assertIn(run["status"], ("completed", "faulted"), run)
        codes = self.check_wire(rig, 200.0, 1e-3)
        self.assertGreater(max(codes), code_of(7.5), "the run really drove the stage up to the hold voltage")
        self.assertEqual(codes[-1], 0, "it ended at safe_u")
        # A second run starts from where the first left the stage (safe_u 0 V).
        run2 = rig.final(rig.start(exp))
        self.assertIn(run2["status"], ("completed", "faulted"), run2)
        self.check_wire(rig, 200.0, 1e-3)

    def test_an_estop_ramps_back_within_max_slew(self):
        rig = Rig(self, max_slew=200.0, ramp_time=0.1)
        run_id = rig.start(sine(5.0, reference={"type": "sine", "amplitude": 1.0, "frequency": 1.0, "offset": 8.0}))
        rig.wait_samples(run_id, 600)
        st, r = rig.server.post("/api/estop")
        self.assertEqual(st, 200, r)
        run = rig.final(run_id)
        self.assertEqual(run["status"], "faulted", run)
        codes = self.check_wire(rig, 200.0, 1e-3)
        self.assertEqual(codes[-1], 0)


class OverVoltage(unittest.TestCase):
    """The clamp to [u_min, u_max] applies to the quantised code: nothing above u_max goes out."""

    def test_no_code_above_u_max_reaches_the_wire_or_the_trace(self):
        rig = Rig(self, u_max=9.0, ramp_time=0.1, max_slew=1e5)
        # A sine up to 9.5 um needs about 9.6 V: the clamp works all the time near the top.
        run_id = rig.start(sine(1.5, reference={"type": "sine", "amplitude": 1.5, "frequency": 2.0, "offset": 8.0}))
        run = rig.final(run_id)
        self.assertIn(run["status"], ("completed", "faulted"), run)
        self.assertGreater(run["timing"]["clamped"], 0, "the controller asked for more than u_max")
        top = max(r["dac"] for r in rig.up())
        self.assertLessEqual(top * DAC_LSB, 9.0, f"DAC code {top} is {top * DAC_LSB!r} V")
        u = [v for v in rig.trace(run_id, "u")["columns"]["u"] if v is not None]
        self.assertLessEqual(max(u), 9.0)


class EstopRace(unittest.TestCase):
    """POST /api/estop latches every stage; a run and an e-stop fired together never leave a run
    driving, never send a safe command on a second socket while a run drives, and the latch
    refuses new runs until POST /api/estop/reset."""

    def test_forty_rounds_of_run_and_estop_fired_together(self):
        rig = Rig(self)
        exp = on_stage(sine(3.0), "bench")
        for round_no in range(40):
            if round_no:
                # The last round's run is stored (faulted) before its session lets go of the stage:
                # it holds it until the far side confirms the ramp to safe_u, and a reset meanwhile
                # is refused naming the run. Retry that refusal only, for at most 5 s.
                deadline = time.monotonic() + 5.0
                while True:
                    st, r = rig.server.post("/api/estop/reset", {"stage": "bench"})
                    if st != 409 or "still holds the stage" not in r.get("error", "") or time.monotonic() > deadline:
                        break
                    time.sleep(0.02)
                self.assertEqual(st, 200, (round_no, r))
            out = {}
            go = threading.Barrier(2)

            def fire(name, path, body):
                go.wait()
                out[name] = rig.server.post(path, body)

            threads = [threading.Thread(target=fire, args=("run", "/api/runs", exp)),
                       threading.Thread(target=fire, args=("estop", "/api/estop", {}))]
            for t in threads:
                t.start()
            for t in threads:
                t.join()
            st_run, r_run = out["run"]
            st_stop, r_stop = out["estop"]
            self.assertEqual(st_stop, 200, r_stop)
            if st_run == 201:
                # Created before the e-stop latched: the e-stop faulted it and says so in its answer.
                self.assertIn(r_run["id"], run_ids(r_stop), (round_no, r_stop))
                run = rig.final(r_run["id"])
                # No run missed: whichever came first, the run did not drive on after the e-stop.
                self.assertEqual(run["status"], "faulted", (round_no, run))
                self.assertIn("emergency stop", run["reason"], (round_no, run))
            else:
                self.assertEqual(st_run, 409, (round_no, r_run))
                self.assertIn("e-stopped", r_run["error"])
            # The latch holds until the reset.
            st, r = rig.server.post("/api/runs", exp)
            self.assertEqual(st, 409, (round_no, r))
            self.assertIn("POST /api/estop/reset", r["error"])
        # Never a second socket: every datagram of every run and every idle safe command came from
        # one host port while a run held the stage (a begin opens a run, a safe message ends it).
        driving_src = None
        for rec in rig.up():
            if driving_src is not None:
                self.assertEqual(rec["src"], driving_src, f"a datagram from a second socket while a run drove: {rec}")
                if rec["type"] == SAFE:
                    driving_src = None
            elif rec["type"] == BEGIN:
                driving_src = rec["src"]

    def test_the_latch_survives_a_restart_and_reset_releases_it(self):
        rig = Rig(self)
        st, r = rig.server.post("/api/estop")
        self.assertEqual(st, 200, r)
        st, s = rig.server.get("/api/stages")
        bench = [x for x in s["stages"] if x["name"] == "bench"][0]
        self.assertTrue(bench["estop"]["latched"], bench)
        rig.restart()
        st, r = rig.server.post("/api/runs", on_stage(sine(0.5), "bench"))
        self.assertEqual(st, 409, r)
        self.assertEqual(r["error"], "stage 'bench' is e-stopped; POST /api/estop/reset to release it")
        st, r = rig.server.post("/api/estop/reset", {"stage": "bench"}, auth=False)
        self.assertEqual(st, 401, r)
        st, r = rig.server.post("/api/estop/reset", {"stage": "bench"})
        self.assertEqual(st, 200, r)
        run = rig.final(rig.start(sine(0.5)))
        self.assertEqual(run["status"], "completed", run)

    def test_reset_is_refused_while_the_far_side_reports_a_fault(self):
        rig = Rig(self)
        rig.relay.set(status_or=WATCHDOG_SAFE)
        st, r = rig.server.post("/api/estop")
        self.assertEqual(st, 200, r)
        st, r = rig.server.post("/api/estop/reset", {"stage": "bench"})
        self.assertNotEqual(st, 200, r)
        st, r = rig.server.post("/api/runs", on_stage(sine(0.5), "bench"))
        self.assertEqual(st, 409, r)
        rig.relay.set()
        st, r = rig.server.post("/api/estop/reset", {"stage": "bench"})
        self.assertEqual(st, 200, r)


@unittest.skipUnless(PLUGINS, "PEALAB_HAZARD_PLUGINS (the careless plugins' directory) is not set")
class Controller(unittest.TestCase):
    """A plugin that throws anything or never returns: the run ends, the stage goes safe, the
    server lives on and still shuts down."""

    def rig(self):
        return Rig(self, serve_args=("--plugins", PLUGINS), ramp_time=0.05)

    def test_a_create_that_throws_42_fails_the_run_before_the_far_side_is_touched(self):
        rig = self.rig()
        st, r = rig.server.post("/api/runs", on_stage(sine(1.0, controller="test_throw42_create"), "bench"))
        self.assertEqual(st, 201, r)
        run = rig.final(r["id"])
        self.assertEqual(run["status"], "failed", run)
        self.assertTrue(run.get("reason") or run.get("error"), run)
        self.assertEqual([x for x in rig.up() if x["type"] == BEGIN], [])
        st, _ = rig.server.get("/api/health")
        self.assertEqual(st, 200)
        self.assertEqual(rig.final(rig.start(sine(0.3)))["status"], "completed")

    def test_a_step_that_throws_42_fails_the_run_and_ramps_to_safe(self):
        rig = self.rig()
        run_id = rig.start(sine(2.0, controller="test_throw42_step"))
        run = rig.final(run_id)
        self.assertEqual(run["status"], "failed", run)
        up = rig.up()
        self.assertEqual(up[-1]["type"], SAFE)
        self.assertEqual([x for x in up if x["type"] == COMMAND][-1]["dac"], 0)
        st, _ = rig.server.get("/api/health")
        self.assertEqual(st, 200)

    def test_a_step_that_never_returns_faults_the_run_and_the_supervisor_commands_safe(self):
        rig = self.rig()
        run_id = rig.start(sine(5.0, controller="test_hang_step"))
        t0 = time.monotonic()
        run = rig.final(run_id, timeout=10)
        self.assertEqual(run["status"], "faulted", run)
        self.assertIn("controller did not return", run["reason"])
        self.assertLess(time.monotonic() - t0, 5.0)
        # The safe command went out over the run's own link (one socket) after the hang.
        up = rig.up()
        self.assertIn(SAFE, [x["type"] for x in up])
        self.assertEqual(len({x["src"] for x in up}), 1, "safe_u came over a second socket")
        st, r = rig.server.post(f"/api/runs/{run_id}/stop")
        self.assertIn(st, (200, 202, 409), r)
        # SIGTERM exits within 5 s although the plugin's thread still spins.
        t0 = time.monotonic()
        rc = rig.server.stop(signal.SIGTERM, timeout=10)
        self.assertLess(time.monotonic() - t0, 5.0)
        self.assertIsNotNone(rc)


class ServerCrash(unittest.TestCase):
    """kill -9 of the server, or the host losing power: nobody ramps, the far side's watchdog does."""

    def test_kill9_of_the_server_leaves_the_far_side_safe_within_its_watchdog(self):
        rig = Rig(self)
        run_id = rig.start(sine(10.0, reference={"type": "sine", "amplitude": 1.0, "frequency": 1.0, "offset": 7.0}))
        self.assertEqual(rig.wait_samples(run_id, 500)["status"], "running")
        before = len(rig.far.lines)
        rig.server.proc.send_signal(signal.SIGKILL)
        killed = time.monotonic()
        rig.server.proc.wait()
        t, line = rig.far.wait_line(lambda l: "watchdog" in l and "safe" in l, 5, after=before)
        self.assertIsNotNone(line, "plantd printed no watchdog line: " + rig.far.text())
        self.assertIn("DAC code 0", line, "the output went to its safe value")
        # Behaviour, not speed: W = 100 ms plus a margin a loaded machine keeps.
        self.assertLess((t - killed) * 1000, 100 + 1500, line)

    def test_power_loss_of_the_host_what_holds_after_the_restart(self):
        """A host that loses power stops sending, like kill -9: the far side goes safe on its own.
        After the restart the run is stored `interrupted` (its samples since the start are lost:
        a stage run's trace is stored when it ends), the stage is free, and a latched e-stop is
        still latched."""
        rig = Rig(self)
        run_id = rig.start(sine(10.0))
        self.assertEqual(rig.wait_samples(run_id, 500)["status"], "running")
        before = len(rig.far.lines)
        rig.server.kill9()
        t, line = rig.far.wait_line(lambda l: "watchdog" in l and "safe" in l, 5, after=before)
        self.assertIsNotNone(line, rig.far.text())
        rig.server = harness.Server(*rig.serve_args, db_dir=rig.dir, token=TOKEN).start()
        self.addCleanup(rig.server.cleanup)
        st, run = rig.server.get(f"/api/runs/{run_id}")
        self.assertEqual(run["status"], "interrupted", run)
        self.assertEqual(rig.final(rig.start(sine(0.3)))["status"], "completed")


if __name__ == "__main__":
    unittest.main()
