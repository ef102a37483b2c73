"""The MATLAB/Octave +pealab package (server/clients/matlab) in Debian's octave-cli against two
live servers (one with a token): matlab/pealab_client_test.m asserts, this file checks it ran
every part and exited 0."""
import os
import shutil
import subprocess
import sys
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "server", "integration"))
import harness  # noqa: E402

PACKAGE = os.environ.get("PEALAB_MATLAB_CLIENT", os.path.join(HERE, "..", "..", "server", "clients", "matlab"))
TOKEN = "octave-client-token-0123456789"
PARTS = ["run", "trace", "errors", "runs", "update", "study", "mat", "token"]


class OctaveClientTest(unittest.TestCase):
    def test_package_in_octave_cli(self):
        octave = shutil.which("octave-cli")
        self.assertIsNotNone(octave, "octave-cli is not installed (docker/install-deps.sh installs Debian's octave)")
        with harness.Server() as s, harness.Server(token=TOKEN) as t:
            script = (f"addpath('{PACKAGE}'); addpath('{os.path.join(HERE, 'matlab')}'); "
                      f"pealab_client_test('http://127.0.0.1:{s.port}', 'http://127.0.0.1:{t.port}', '{TOKEN}');")
            env = dict(os.environ, PEALAB_TOKEN="")
            p = subprocess.run([octave, "--no-history", "--norc", "--no-gui", "--eval", script],
                               capture_output=True, text=True, timeout=240, env=env)
            print(p.stdout, p.stderr, sep="\n")
            self.assertEqual(p.returncode, 0, p.stderr)
            self.assertEqual([l[3:] for l in p.stdout.splitlines() if l.startswith("ok ")], PARTS)


if __name__ == "__main__":
    unittest.main()
