"""The SDK end to end: `cmake --install` to a temporary prefix, the example plugin
(server/examples/pi_prandtl_ishlinskii) configured and built out of tree with find_package(pealab),
then the paper's 1 Hz sine run with it by `pealab run --plugin` (metrics sane and better than open
loop, also with weights fitted by pi_fit from an open-loop trace), and `pealab serve --plugins`
listing it in GET /api/controllers (what the New-experiment form reads) and recording its file and
SHA-256 with a stored run."""
import hashlib
import json
import os
import shutil
import subprocess
import sys
import tempfile
import unittest

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "integration"))
import harness  # noqa: E402

PEALAB = os.environ["PEALAB_BIN"]
BUILD = os.environ["PEALAB_BUILD_DIR"]
SOURCE = os.environ["PEALAB_SOURCE_DIR"]
CMAKE = os.environ.get("CMAKE_COMMAND", "cmake")
TYPE = "pi_prandtl_ishlinskii"


def sine_1hz(controller, params=None):
    with open(os.path.join(SOURCE, "server", "examples", "sine_1hz.json")) as f:
        cfg = json.load(f)
    cfg["name"] = "sine 1 Hz, " + controller
    cfg["controller"] = {"type": controller, "params": params or {}}
    return cfg


class SdkExampleTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.mkdtemp(prefix="pealab-sdk-")
        prefix = os.path.join(cls.tmp, "sdk")
        subprocess.run([CMAKE, "--install", BUILD, "--prefix", prefix], check=True, capture_output=True)
        cls.prefix = prefix
        build = os.path.join(cls.tmp, "build")
        env = dict(os.environ)
        env.pop("CCACHE_DISABLE", None)
        r = subprocess.run([CMAKE, "-S", os.path.join(SOURCE, "server", "examples", TYPE), "-B", build,
                            "-DCMAKE_PREFIX_PATH=" + prefix, "-DCMAKE_BUILD_TYPE=Release"],
                           capture_output=True, text=True, env=env)
        if r.returncode != 0:
            raise AssertionError("configure failed:\n" + r.stdout + r.stderr)
        r = subprocess.run([CMAKE, "--build", build, "-j2"], capture_output=True, text=True, env=env)
        if r.returncode != 0:
            raise AssertionError("build failed:\n" + r.stdout + r.stderr)
        cls.plugin = os.path.join(build, TYPE + ".so")
        cls.fit = os.path.join(build, "pi_fit")

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.tmp, ignore_errors=True)

    def run_cli(self, cfg, *extra):
        r = subprocess.run([PEALAB, "run", "--plugin", self.plugin, "-", *extra], input=json.dumps(cfg),
                           capture_output=True, text=True, timeout=120)
        self.assertEqual(r.returncode, 0, r.stderr)
        return json.loads(r.stdout)

    def test_installed_headers_and_package(self):
        self.assertTrue(os.path.isfile(os.path.join(self.prefix, "include", "pealab", "control", "plugin_api.hpp")))
        cfgs = [os.path.join(dp, f) for dp, _, fs in os.walk(self.prefix) for f in fs if f == "pealabConfig.cmake"]
        self.assertEqual(len(cfgs), 1)

    def test_sine_1hz_is_sane_and_better_than_open_loop(self):
        ol = self.run_cli(sine_1hz("open_loop"))
        pi = self.run_cli(sine_1hz(TYPE))
        self.assertEqual(pi["status"], "completed", pi)
        m, o = pi["metrics"], ol["metrics"]
        self.assertGreater(m["samples"], 4000)
        for k in ("e_rl", "e_rms", "e_max"):
            self.assertTrue(0 < m[k] < o[k], f"{k}: plugin {m[k]} vs open loop {o[k]}")
        self.assertLess(m["e_rl"], 0.3 * o["e_rl"])
        self.assertEqual(pi["plugin_sha256"], hashlib.sha256(open(self.plugin, "rb").read()).hexdigest())

    def test_fit_from_an_open_loop_trace(self):
        trace = os.path.join(self.tmp, "ol.csv")
        self.run_cli(sine_1hz("open_loop"), "--trace", trace)
        r = subprocess.run([self.fit, trace, "--operators", "4", "--from", "1.0"], capture_output=True, text=True)
        self.assertEqual(r.returncode, 0, r.stderr)
        params = json.loads(r.stdout)
        self.assertEqual(params["n"], 4)
        self.assertGreater(params["w0"], 0)
        # The fitted model alone (no feedback) already beats the linear open-loop inverse.
        ff = self.run_cli(sine_1hz(TYPE, dict(params, kp=0, ki=0)))
        ol = self.run_cli(sine_1hz("open_loop"))
        self.assertEqual(ff["status"], "completed", ff)
        self.assertLess(ff["metrics"]["e_rms"], ol["metrics"]["e_rms"])
        fb = self.run_cli(sine_1hz(TYPE, params))
        self.assertLess(fb["metrics"]["e_rms"], ff["metrics"]["e_rms"])

    def test_listed_by_the_server_and_recorded_with_runs(self):
        d = os.path.join(self.tmp, "plugins")
        os.makedirs(d, exist_ok=True)
        shutil.copy(self.plugin, d)
        so = os.path.join(d, TYPE + ".so")
        digest = hashlib.sha256(open(so, "rb").read()).hexdigest()
        with harness.Server(extra=["--plugins", d]) as s:
            status, ctrls = s.get("/api/controllers")
            self.assertEqual(status, 200)
            entry = next(c for c in ctrls if c["type"] == TYPE)
            # What the New-experiment form builds its controller fields from.
            self.assertEqual(entry["label"], "PI + inverse PI model")
            names = [p["name"] for p in entry["params"]]
            self.assertEqual(names[:5], ["kp", "ki", "u_min", "u_max", "n"])
            self.assertTrue(entry["params"][4]["integer"])
            self.assertEqual(entry["plugin"], {"file": so, "sha256": digest})
            self.assertIn("feedforward_only", entry["presets"])
            self.assertEqual([g["name"] for g in entry["signals"]], ["u_ff", "u_fb", "x_model"])
            # A cross-field rule of the plugin, checked by the core like a built-in's.
            bad = sine_1hz(TYPE, {"r1": 2.0, "r2": 1.0})
            status, body = s.post("/api/runs", bad)
            self.assertEqual(status, 400)
            self.assertEqual(body["field"], "controller.params.r2")
            status, body = s.post("/api/runs", sine_1hz(TYPE))
            self.assertEqual(status, 201, body)
            row = s.wait_status(body["id"], timeout=60)
            self.assertEqual(row["status"], "completed", row)
            self.assertEqual(row["plugin_file"], so)
            self.assertEqual(row["plugin_sha256"], digest)
            self.assertIn("u_ff", row["channels"])


if __name__ == "__main__":
    unittest.main()
