"""The real-stage walkthrough of guides/real-stages.md, as a user runs it: `pealab plantd`
(its defaults), `pealab serve --stages server/examples/stages/plantd.json` (only the address moved to a
free port), a PID+DOB sine that tracks as in simulation, then an emergency stop that faults a
running stage run with its reason and ramps the output to safe_u."""
import copy
import json
import os
import subprocess
import tempfile
import time
import unittest

import harness
from stages_test import Plantd, free_udp_port

EXAMPLE = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "..", "server", "examples", "stages", "plantd.json")


def sine(duration, name):
    return {"name": name, "duration": duration, "dt": 0.001,
            "reference": {"type": "sine", "amplitude": 2, "frequency": 1, "offset": 5},
            "controller": {"type": "pid_dob"}, "backend": {"type": "stage", "name": "plantd"}}


class WalkthroughTest(unittest.TestCase):
    def setUp(self):
        with open(EXAMPLE) as f:
            self.example = json.load(f)
        self.dir = tempfile.mkdtemp(prefix="pealab-walk-")
        self.port = free_udp_port()
        # plantd with its defaults (watchdog 100 ms), as the walkthrough starts it.
        self.plantd = Plantd(self.port, watchdog_ms=None)
        self.addCleanup(self.plantd.stop)
        stages = copy.deepcopy(self.example)
        self.assertEqual(stages["stages"][0]["address"], "127.0.0.1:9750", "the example names plantd's default address")
        stages["stages"][0]["address"] = f"127.0.0.1:{self.port}"
        self.file = os.path.join(self.dir, "plantd.json")
        with open(self.file, "w") as f:
            json.dump(stages, f)
        self.server = harness.Server("--stages", self.file).start()  # memory locked, as a user runs it
        self.addCleanup(self.server.cleanup)

    def test_plantd_defaults_match_the_example(self):
        # plantd's converters are the reference stage's: DAC 0-10 V, sensor 0-20 um, 16 bit.
        out = subprocess.run([harness.PEALAB, "plantd", "--help"], capture_output=True, text=True).stdout
        self.assertIn("--watchdog-ms", out)
        cal = self.example["stages"][0]["calibration"]
        self.assertEqual(cal["dac"], {"bits": 16, "v_min": 0, "v_max": 10})
        self.assertEqual(cal["adc"], {"bits": 16, "v_min": 0, "v_max": 20})
        st, stages = self.server.get("/api/stages")
        self.assertEqual(st, 200)
        self.assertEqual(stages["stages"][0]["name"], "plantd")
        self.assertEqual(stages["stages"][0]["link"], "idle")

    def test_a_sine_tracks_then_the_emergency_stop_faults_a_running_run(self):
        st, run = self.server.post("/api/runs", sine(2, "walkthrough sine"))
        self.assertEqual(st, 201, run)
        done = self.server.wait_status(run["id"], ("completed", "faulted", "failed", "stopped"), timeout=60)
        self.assertEqual(done["status"], "completed", done)
        # The emulated stage follows the commands: the simulator's 1 Hz PID+DOB tracks to ~83 nm
        # rms; a stage that ignored its commands would sit at 5 um.
        self.assertLess(done["metrics"]["e_rms"], 0.2, done["metrics"])
        self.assertEqual(done["reason"], None)

        st, run = self.server.post("/api/runs", sine(60, "walkthrough e-stop"))
        self.assertEqual(st, 201, run)
        self.server.wait_status(run["id"], ("running",), timeout=20)
        time.sleep(0.5)
        st, estop = self.server.post("/api/estop")
        self.assertEqual(st, 200, estop)
        self.assertEqual([s["run_id"] for s in estop["stages"]], [run["id"]])
        ended = self.server.wait_status(run["id"], ("faulted", "stopped", "completed", "failed"), timeout=20)
        self.assertEqual(ended["status"], "faulted")
        self.assertEqual(ended["reason"], "emergency stop")
        self.assertEqual(ended["timing"]["ramp"]["u_final"], self.example["stages"][0]["safety"]["safe_u"])
        self.assertIn("estop", [e["kind"] for e in ended["events"]])


if __name__ == "__main__":
    unittest.main()
