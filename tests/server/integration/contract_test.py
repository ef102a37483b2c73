"""The request bodies the README and the user docs show, and the example experiments shipped in
server/examples, against the request schemas of the document the server serves; and the
document itself: one operation per route with an id, a summary and its answers.

(Every answer of the other integration tests is checked against the same document by the
harness: tests/server/integration/contract.py.)"""
import glob
import json
import os
import re
import shlex
import unittest

import jsonschema

import contract
from harness import Server

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..", ".."))
DOCS = [os.path.join(ROOT, "README.md")] + sorted(glob.glob(os.path.join(ROOT, "web", "docs", "**", "*.md"), recursive=True))


def curl_bodies():
    """(where, method, path, body) of every `curl ... --json BODY` / `-d BODY` line of the docs."""
    out = []
    for f in DOCS:
        for n, line in enumerate(open(f, encoding="utf-8").read().splitlines(), 1):
            if "curl " not in line:
                continue
            cmd = line[line.index("curl "):].split(" #", 1)[0].rstrip().rstrip("`")
            try:
                words = shlex.split(cmd)
            except ValueError:
                continue
            method, url, body = None, None, None
            i = 1
            while i < len(words):
                w = words[i]
                if w == "-X":
                    method, i = words[i + 1], i + 2
                    continue
                if w in ("--json", "-d", "--data", "--data-raw") and i + 1 < len(words):
                    body, i = words[i + 1], i + 2
                    continue
                if re.match(r"^(https?://)?(localhost|127\.0\.0\.1)(:\d+)?/", w):
                    url = w
                i += 1
            if body is None or url is None:
                continue
            path = "/" + url.split("/", 3)[-1] if "://" in url else url[url.index("/"):]
            where = f"{os.path.relpath(f, ROOT)}:{n}"
            if body.startswith("@"):
                with open(os.path.join(ROOT, body[1:]), encoding="utf-8") as fh:
                    body = fh.read()
            out.append((where, method or "POST", path.split("?", 1)[0], json.loads(body)))
    return out


class ContractTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.server = Server().start()
        st, cls.doc = cls.server.get("/api/openapi.json")
        assert st == 200
        cls.contract = contract.Contract(cls.doc)

    @classmethod
    def tearDownClass(cls):
        cls.server.cleanup()

    def request_validator(self, method, path):
        for m, rx, pattern, op in self.contract.ops:
            if m == method and rx.match(path):
                if "requestBody" not in op:  # takes no body: an empty object is what curl -d '{}' sends
                    return jsonschema.Draft4Validator({"type": "object", "maxProperties": 0})
                schema = op["requestBody"]["content"]["application/json"]["schema"]
                return jsonschema.Draft4Validator(contract._strict(schema, self.contract.components))
        self.fail(f"{method} {path}: no such operation in the document")

    def test_the_docs_request_bodies_match_their_request_schemas(self):
        bodies = curl_bodies()
        self.assertGreaterEqual(len(bodies), 8, "the docs show fewer request bodies than expected")
        for where, method, path, body in bodies:
            with self.subTest(where=where):
                errors = list(self.request_validator(method, path).iter_errors(body))
                self.assertEqual([e.message for e in errors], [], f"{where}: {method} {path} {json.dumps(body)}")
                # ... and the server takes them (POST /api/validate for a run; the others are only
                # schema-checked: they would change state).
                if (method, path) == ("POST", "/api/gain-presets"):  # later examples use the preset
                    st, _ = self.server.post(path, body)
                    self.assertIn(st, (200, 201), where)
                if (method, path) == ("POST", "/api/runs"):
                    st, v = self.server.post("/api/validate", body)
                    self.assertEqual(st, 200)
                    self.assertTrue(v["ok"], f"{where}: {v}")

    def test_the_shipped_examples_are_new_runs(self):
        files = sorted(glob.glob(os.path.join(ROOT, "server", "examples", "*.json")))
        self.assertGreater(len(files), 0)
        v = self.request_validator("POST", "/api/runs")
        for f in files:
            with open(f, encoding="utf-8") as fh:
                body = json.load(fh)
            if "reference" not in body and "controller" not in body:
                continue  # not an experiment (a study spec, a stages file)
            with self.subTest(example=os.path.basename(f)):
                self.assertEqual([e.message for e in v.iter_errors(body)], [])

    def test_a_body_the_server_refuses_is_refused_by_the_schema_too(self):
        v = self.request_validator("POST", "/api/runs")
        for bad in ({"duration": -1}, {"pace": "slow"}, {"controller": {"type": "pid_dob", "params": {"nope": 1}}},
                    {"backend": {"type": "stage"}}, {"reference": {"type": "sine", "bogus": 1}}, {"unknown": 1}):
            with self.subTest(body=bad):
                self.assertTrue(list(v.iter_errors(bad)), f"the schema accepts {bad}")
                st, r = self.server.post("/api/validate", bad)
                self.assertFalse(st == 200 and r.get("ok"), f"the server accepts {bad}: {r}")

    def test_every_operation_is_complete(self):
        ids = set()
        for m, rx, pattern, op in self.contract.ops:
            with self.subTest(op=f"{m} {pattern}"):
                self.assertTrue(op.get("operationId"))
                self.assertNotIn(op["operationId"], ids)
                ids.add(op["operationId"])
                self.assertTrue(op.get("summary"))
                self.assertTrue(any(s.startswith("2") or s == "101" for s in op["responses"]), op["responses"].keys())


if __name__ == "__main__":
    unittest.main()
