"""WebSocket streams of the real server: live frames and the final message, live tuning over the
stream and over PATCH (events stored with their run time), replay of a stored run, decimated
frames, and a slow viewer that loses frames without slowing the run."""
import sys
import time
import unittest

import harness
from harness import experiment


def iso_seconds(ts):
    from datetime import datetime
    return datetime.strptime(ts, "%Y-%m-%dT%H:%M:%S.%fZ").timestamp()


def realtime(duration, **kw):
    return dict(experiment(duration, **kw), pace="realtime")


class StreamTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.s = harness.Server(workers=3).start()

    @classmethod
    def tearDownClass(cls):
        cls.s.cleanup()

    def test_live_frames_cover_every_sample_then_final(self):
        st, r = self.s.post("/api/runs", realtime(0.9, name="live"))
        ws = self.s.ws(f"/api/runs/{r['id']}/stream")
        msgs = ws.messages()
        ws.close()
        hello = msgs[0]
        self.assertEqual(hello["type"], "hello")
        self.assertEqual(hello["channels"][0], "t")
        self.assertEqual(hello["total_steps"], 5000)
        self.assertAlmostEqual(hello["dt"], 0.0002)
        self.assertIn("k", hello["params"])
        frames = [m for m in msgs if m["type"] == "frame"]
        self.assertGreater(len(frames), 20, "about 30 frames per second")
        step = 0
        for f in frames:
            self.assertEqual(f["from_step"], step, "contiguous for a viewer that keeps up")
            self.assertEqual(len(f["columns"]["t"]), f["n"])
            self.assertEqual(set(f["columns"]), set(hello["channels"]))
            step += f["n"]
        self.assertEqual(step, 5000)
        self.assertEqual([f["seq"] for f in frames], list(range(len(frames))))
        self.assertAlmostEqual(frames[0]["columns"]["t"][0], -0.1)
        self.assertTrue(any(m["type"] == "status" for m in msgs))
        final = msgs[-1]
        self.assertEqual(final["type"], "final")
        self.assertEqual(final["status"], "completed")
        self.assertEqual(final["dropped"], 0)
        self.assertIsNotNone(final["metrics"]["e_rms"])
        # The stream's final comes after the result is stored.
        st, run = self.s.get(f"/api/runs/{r['id']}")
        self.assertEqual(run["status"], "completed")
        self.assertEqual(run["metrics"], final["metrics"])

    def test_live_tuning_over_stream_and_patch_is_stored(self):
        st, r = self.s.post("/api/runs", realtime(1.5, name="tune"))
        rid = r["id"]
        ws = self.s.ws(f"/api/runs/{rid}/stream")
        acks, errors, events, final = [], [], [], None
        sent = False
        patched = None
        while True:
            m = ws.recv_json()
            if m is None:
                break
            if m["type"] == "frame" and not sent and m["from_step"] > 1500:
                ws.send_json({"set": {"k": 30000.0}})
                ws.send_json({"set": {"k": -1}})
                ws.send_json({"set": {"nope": 1}})
                ws.send_text("not json")
                st, patched = self.s.request("PATCH", f"/api/runs/{rid}/params", {"a": 32000.0})
                self.assertEqual(st, 200, patched)
                sent = True
            elif m["type"] == "ack":
                acks.append(m)
            elif m["type"] == "error":
                errors.append(m)
            elif m["type"] == "event":
                events.append(m["event"])
            elif m["type"] == "final":
                final = m
        ws.close()
        self.assertEqual(final["status"], "completed")
        self.assertEqual(len(acks), 1)
        self.assertEqual(acks[0]["applied"], {"k": 30000.0})
        self.assertEqual(sorted(e.get("field", "") for e in errors), ["", "k", "nope"])
        self.assertEqual(patched["applied"], {"a": 32000.0})
        st, run = self.s.get(f"/api/runs/{rid}")
        stored = [e for e in run["events"] if e["kind"] == "param"]
        self.assertEqual({e["payload"]["name"]: e["payload"]["value"] for e in stored}, {"k": 30000.0, "a": 32000.0})
        self.assertEqual({e["payload"]["name"]: e["payload"]["old"] for e in stored}, {"k": 30515.0, "a": 32064.0})
        by_name = {e["payload"]["name"]: e["t"] for e in stored}
        self.assertEqual(by_name["k"], acks[0]["t"])
        self.assertEqual(by_name["a"], patched["t"])
        self.assertGreater(by_name["k"], 0.2)  # applied after step 1500 (t = 0.2 s)
        self.assertEqual(sorted(e["payload"]["name"] for e in events if e["kind"] == "param"), ["a", "k"])

    def test_stored_run_replay_and_decimated_frames(self):
        st, r = self.s.post("/api/runs", experiment(4.0, name="stored"))  # 20500 samples
        run = self.s.wait_status(r["id"])
        ws = self.s.ws(f"/api/runs/{r['id']}/stream")
        msgs = ws.messages()
        self.assertEqual(msgs[0]["type"], "hello")
        self.assertEqual(msgs[0]["run"]["status"], "completed")
        frames = [m for m in msgs if m["type"] == "frame"]
        self.assertEqual(sum(f["n"] for f in frames), run["samples"])
        self.assertEqual(sum(len(f["columns"]["x"]) for f in frames), run["samples"])
        self.assertEqual(msgs[-1]["type"], "final")
        self.assertEqual(msgs[-1]["metrics"], run["metrics"])
        ws = self.s.ws(f"/api/runs/{r['id']}/stream?max_points=100&channels=x,xd")
        msgs = ws.messages()
        frames = [m for m in msgs if m["type"] == "frame"]
        self.assertEqual(len(frames), 1)
        self.assertTrue(frames[0]["decimated"])
        self.assertEqual(set(frames[0]["columns"]), {"t", "x", "xd"})
        self.assertLessEqual(len(frames[0]["columns"]["t"]), 100)
        self.assertEqual(frames[0]["n"], run["samples"])

    def test_unknown_run_is_refused(self):
        with self.assertRaises(harness.WebSocketError) as cm:
            self.s.ws("/api/runs/987654/stream")
        self.assertEqual(cm.exception.args[0], 404)
        st, r = self.s.get("/api/runs/1/stream")
        self.assertEqual(st, 426)

    @harness.timing  # asserts a time
    def test_slow_viewer_loses_frames_not_the_run(self):
        st, r = self.s.post("/api/runs", realtime(2.5, name="slow viewer"))
        rid = r["id"]
        slow = self.s.ws(f"/api/runs/{rid}/stream", rcvbuf=4096)
        fast = self.s.ws(f"/api/runs/{rid}/stream")
        self.assertEqual(slow.recv_json()["type"], "hello")
        # The fast viewer reads everything while the slow one does not read for 2 s.
        fast_msgs = fast.messages()
        time.sleep(0.2)
        slow_msgs = slow.messages()
        fast_frames = [m for m in fast_msgs if m["type"] == "frame"]
        slow_frames = [m for m in slow_msgs if m["type"] == "frame"]
        final = slow_msgs[-1]
        self.assertEqual(final["type"], "final")
        self.assertGreater(final["dropped"], 0, "the slow viewer was told it lost frames")
        self.assertEqual(fast_msgs[-1]["dropped"], 0)
        self.assertEqual(sum(f["n"] for f in fast_frames), 13000)
        self.assertLess(sum(f["n"] for f in slow_frames), 13000)
        # Gaps, never reordering: from_step grows, seq grows.
        last = -1
        for f in slow_frames:
            self.assertGreater(f["from_step"], last)
            last = f["from_step"]
        self.assertEqual([f["seq"] for f in slow_frames], sorted(f["seq"] for f in slow_frames))
        # The run kept its wall-clock pacing: it took its own 2.6 s, and its chunks woke on time
        # (the median; single late wake-ups come from a loaded machine, not from viewers).
        timing = fast_msgs[-1]["timing"]
        self.assertLess(timing["late_ms_p50"], 5.0, timing)
        st, run = self.s.get(f"/api/runs/{rid}")
        wall = iso_seconds(run["finished_at"]) - iso_seconds(run["started_at"])
        self.assertGreater(wall, 2.6 - 0.1)
        self.assertLess(wall, 2.6 + 0.4, timing)


if __name__ == "__main__":
    unittest.main(argv=[sys.argv[0]] + [a for a in sys.argv[1:] if a.startswith("-")])
