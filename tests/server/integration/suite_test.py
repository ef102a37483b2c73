"""The paper suite through the real server: queued as stored runs, then rows and claims equal to
`pealab suite paper --json` (the same core code), bad requests refused."""
import json
import subprocess
import sys
import time
import unittest

import harness


class SuiteTest(unittest.TestCase):
    def test_paper_suite_matches_the_cli(self):
        with harness.Server(workers=2) as s:
            for body, field in (({"gains": "best"}, "gains"), ({"gains": 1}, "gains"), ({"gain": "paper"}, "gain")):
                st, r = s.post("/api/suites/paper", body)
                self.assertEqual((st, r.get("field")), (400, field), r)
            st, r = s.get("/api/suites/999")
            self.assertEqual(st, 404)

            st, suite = s.post("/api/suites/paper", {"gains": "paper"})
            self.assertEqual(st, 201, suite)
            self.assertEqual(suite["status"], "running")
            self.assertEqual(len(suite["run_ids"]), suite["total"])
            st, first = s.get(f"/api/suites/{suite['id']}")
            self.assertEqual(first["total"], suite["total"])
            deadline = time.time() + 90
            while time.time() < deadline:
                st, got = s.get(f"/api/suites/{suite['id']}")
                self.assertEqual(st, 200)
                if got["status"] == "completed":
                    break
                self.assertEqual(got["status"], "running")
                self.assertEqual(got["rows"], [])
                time.sleep(0.2)
            self.assertEqual(got["status"], "completed")
            self.assertEqual(got["done"], got["total"])
            st, page = s.get(f"/api/runs?suite={suite['id']}&limit=500")
            self.assertEqual(page["total"], suite["total"])
            # A row links to its stored run.
            row0 = got["rows"][0]
            st, run = s.get(f"/api/runs/{row0['run_id']}")
            self.assertEqual((run["controller"], run["scenario"]), (row0["controller"], row0["scenario"]))
            st, again = s.get(f"/api/suites/{suite['id']}")
            self.assertEqual(again, got, "the evaluated result is cached")
            # Three stages; every row names its stage and window; the hybrid job has two rows
            # (whole run, after the step) linked to the same run; claims say whose they are.
            self.assertEqual({r["stage"] for r in got["rows"]}, {"nominal", "perturbed", "realistic"})
            for r in got["rows"]:
                self.assertEqual(r["stage"], "nominal" if r["variant"] == "identification" else r["variant"])
                self.assertLess(r["window"]["from"], r["window"]["to"])
            hyb = [r for r in got["rows"] if r["scenario"] == "hybrid_2+5hz" and r["controller"] == "pid_dob"
                   and r["variant"] == "nominal" and not r["feedforward"]]
            self.assertEqual([(r["window"]["id"], r["window"]["from"], r["window"]["to"]) for r in hyb],
                             [("whole", 0.0, 5.0), ("after_step", 2.5, 5.0)])
            self.assertEqual(hyb[0]["run_id"], hyb[1]["run_id"])
            self.assertNotIn("paper", hyb[0], "the paper's e_max is the transient after the step")
            self.assertEqual(hyb[1]["paper"], {"e_max": 0.4277})
            n_hybrid = sum(1 for r in got["rows"] if r["scenario"] == "hybrid_2+5hz") // 2
            self.assertEqual(n_hybrid, 6 + 5 + 5)  # nominal: open loop and 5 columns; 5 on each other stage
            self.assertEqual(len(got["rows"]), suite["total"] + n_hybrid)  # a second row per hybrid job
            # Each baseline with and without its feedforward; every row with its diagnostics.
            for ctl in ("pid_dob", "asmc"):
                self.assertEqual({r["feedforward"] for r in got["rows"] if r["controller"] == ctl}, {True, False}, ctl)
            for r in got["rows"]:
                self.assertIn("dac_rail_fraction", r["diagnostics"])
                self.assertEqual(r["saturated"], r["diagnostics"]["dac_rail_fraction"] > 0.01)
            probes = [r for r in got["rows"] if r["scenario"] == "loop_probe"]
            self.assertEqual(len(probes), 5 * 3)
            for r in probes:
                self.assertIn("ms_db", r["margins"])
            # Claims name the stage they are judged on.
            for c in got["claims"]:
                self.assertIn(c["variant"], ("nominal", "perturbed", "realistic"))
            origins = {c["id"]: c["origin"] for c in got["claims"]}
            self.assertEqual(origins["smallest_emax_hybrid"], "paper")
            self.assertEqual(origins["ranking_robust"], "pealab")
            self.assertEqual(origins["ranking_realistic"], "pealab")
            # The stage variants the form offers, each a complete simulated backend.
            st, plant = s.get("/api/plant")
            self.assertEqual([v["id"] for v in plant["variants"]], ["nominal", "perturbed", "realistic"])
            real = plant["variants"][2]["backend"]
            self.assertEqual((real["delay_samples"], real["resonance"]["freq_hz"]), (1, 1000.0))
            st, r = s.post("/api/runs", {"backend": {"delay_samples": -1}})
            self.assertEqual((st, r.get("field")), (400, "backend.delay_samples"), r)
            st, r = s.post("/api/runs", {"backend": {"resonance": {"damping": 0}}})
            self.assertEqual((st, r.get("field")), (400, "backend.resonance.damping"), r)
            st, r = s.post("/api/runs", {"backend": real, "duration": 0.1})
            self.assertEqual(st, 201, r)

        cli = json.loads(subprocess.run([harness.PEALAB, "suite", "paper", "--gains", "paper", "--json"],
                                        capture_output=True, text=True, check=True, timeout=120).stdout)
        rows = [{k: v for k, v in r.items() if k != "run_id"} for r in got["rows"]]
        self.assertEqual(len(rows), len(cli["rows"]))
        for a, b in zip(rows, cli["rows"]):
            self.assertEqual(a, b)
        self.assertEqual(got["claims"], cli["claims"])

    def test_tuned_suite_carries_the_convergence_report(self):
        """The tuned gain set's suite JSON says how each preset was searched (issue 12, section 2):
        the fair budget, every seed's best-so-far steps, and the best seed's cost as the preset's."""
        cli = json.loads(subprocess.run([harness.PEALAB, "suite", "paper", "--gains", "tuned", "--json"],
                                        capture_output=True, text=True, check=True, timeout=300).stdout)
        tuning = cli["tuning"]["tuned"]
        for ctl in ("pid_dob", "asmc", "olnn_smc"):
            self.assertFalse(tuning[ctl]["feedforward"])
            conv = tuning[ctl]["convergence"]
            self.assertEqual(conv["stage"], "nominal")
            self.assertEqual(conv["budget"], conv["budget_per_dim"] * conv["dims"], ctl)
            self.assertGreaterEqual(len(conv["seeds"]), 3, ctl)
            best = [s for s in conv["seeds"] if s["seed"] == conv["best_seed"]][0]
            self.assertEqual(best["cost"], tuning[ctl]["cost"], ctl)
            for seed in conv["seeds"]:
                steps = seed["steps"]
                self.assertEqual(steps[0][0], 1)
                self.assertEqual(steps[-1][0], seed["evaluations"])
                self.assertEqual(steps[-1][1], seed["cost"])
                self.assertTrue(all(a[1] >= b[1] for a, b in zip(steps, steps[1:])), "best-so-far never rises")
        with harness.Server(workers=2) as s:
            st, suite = s.post("/api/suites/paper", {"gains": "tuned"})
            self.assertEqual(st, 201, suite)
            deadline = time.time() + 240
            while time.time() < deadline:
                st, got = s.get(f"/api/suites/{suite['id']}")
                if got["status"] != "running":
                    break
                time.sleep(0.3)
            self.assertEqual(got["status"], "completed")
            self.assertEqual(got["tuning"], cli["tuning"])
            st, schema = s.get("/api/schema")
            self.assertIn("tuned", [g["id"] for g in schema["gain_sets"]])


if __name__ == "__main__":
    unittest.main(argv=[sys.argv[0]] + [a for a in sys.argv[1:] if a.startswith("-")])
