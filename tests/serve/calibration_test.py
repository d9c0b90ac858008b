"""End-to-end: a calibration over REST against `ttvision serve` on the simulated rig. The session
switches the scene to the calibration board, keeps views by itself, solves, applies (the file is
written, the pipeline switches without a restart) and rolls back; bad requests and sessions that
cannot succeed (no board in view, too few views) fail clearly and leave the calibration in use
untouched. Progress also arrives on the WebSocket's /calibration topic.

    python3 tests/serve/calibration_test.py --binary build/bin/ttvision --proto-python build/python
"""

import argparse
import asyncio
import json
import os
import sys
import threading
import time
import unittest

ARGS = None



def setUpModule():
    global ttvision_client, ServerProcess, CONFIG
    sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "clients", "python"))
    sys.path.insert(0, os.path.dirname(__file__))
    os.environ["TTVISION_PROTO_PYTHON"] = ARGS.proto_python
    import ttvision_client as client_module
    from server_process import CALIBRATION_CONFIG, ServerProcess as server_class
    ttvision_client, ServerProcess, CONFIG = client_module, server_class, CALIBRATION_CONFIG


class CalibrationTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.server = ServerProcess(ARGS.binary, CONFIG)
        cls.token = cls.server.token
        cls.progress = []
        cls.stop_listening = threading.Event()

        async def listen():
            async for e in ttvision_client.stream(cls.server.ws, topics=["calibration"]):
                if e.WhichOneof("payload") == "calibration":
                    cls.progress.append(e.calibration)
                if cls.stop_listening.is_set():
                    return

        cls.listener = threading.Thread(target=lambda: asyncio.run(listen()), daemon=True)
        cls.listener.start()

    @classmethod
    def tearDownClass(cls):
        cls.stop_listening.set()
        code = cls.server.stop()
        assert code == 0, "serve exited with %s: %s" % (code, "".join(cls.server.errors[-30:]))

    def rest(self, method, path, body=None, token="default"):
        return ttvision_client.rest(self.server.base, method, path, body, self.token if token == "default" else token)[:2]

    def rig(self):
        status, rig = self.rest("GET", "/api/rig")
        self.assertEqual(status, 200)
        return rig

    def wait_state(self, session_id, states, timeout):
        deadline = time.time() + timeout
        while time.time() < deadline:
            status, p = self.rest("GET", "/api/calibration/" + session_id)
            self.assertEqual(status, 200, p)
            if p["state"] in states:
                return p
            time.sleep(0.5)
        self.fail("session %s not in %s after %s s: %s" % (session_id, states, timeout, p))

    def cancel(self, session_id):
        status, p = self.rest("DELETE", "/api/calibration/" + session_id)
        self.assertEqual(status, 200, p)
        self.assertEqual(p["state"], "CALIBRATION_STATE_CANCELLED")

    def test_1_bad_requests_name_the_problem(self):
        before = self.rig()
        cases = [
            ({"mode": "full"}, None, 401, None),
            ({"mode": "sideways"}, "default", 400, "mode"),
            ({}, "default", 400, "mode"),
            ({"mode": "full", "cameras": ["cam9"]}, "default", 400, "cam9"),
            ({"mode": "full", "board": {"type": "hexagon"}}, "default", 400, "board.type"),
            ({"mode": "full", "board": {"columns": 1}}, "default", 400, "columns"),
            ({"mode": "full", "colour": "red"}, "default", 400, "colour"),
            ({"mode": "extrinsics", "cameras": ["cam0"]}, "default", 400, "two or more"),
        ]
        for body, token, code, word in cases:
            status, reply = self.rest("POST", "/api/calibration", body, token=token)
            self.assertEqual(status, code, (body, reply))
            if word:
                self.assertIn(word, reply["error"]["message"], (body, reply))
        status, reply = ttvision_client.rest(self.server.base, "POST", "/api/calibration", None, self.token,
                                             raw=b"{not json")[:2]
        self.assertEqual(status, 400)
        self.assertEqual(reply["error"]["code"], "bad_json")
        self.assertEqual(self.rest("POST", "/api/calibration/nope/solve")[0], 404)
        self.assertEqual(self.rest("GET", "/api/calibration/nope")[0], 404)
        status, reply = self.rest("POST", "/api/calibration/rollback")
        self.assertEqual(status, 409)
        self.assertIn("no previous", reply["error"]["message"])
        self.assertEqual(self.rig(), before)

    def capture(self, sid, timeout=30):
        """POST .../capture answers 202 with a capture_id; its result (lastCapture) follows.
        Returns (200, lastCapture) when views were kept, else (409, lastCapture)."""
        status, reply = self.rest("POST", "/api/calibration/%s/capture" % sid)
        self.assertEqual(status, 202, reply)
        capture_id = reply["capture_id"]
        deadline = time.time() + timeout
        while time.time() < deadline:
            _, p = self.rest("GET", "/api/calibration/%s" % sid)
            last = p.get("lastCapture", {})
            if last.get("captureId") == capture_id and last.get("done"):
                return (200 if last.get("ok") else 409), last
            time.sleep(0.1)
        self.fail("capture %s of %s never finished" % (capture_id, sid))

    def test_2_no_board_in_view_and_too_few_views_fail_and_change_nothing(self):
        before = self.rig()
        # A board the scene does not show (its ChArUco board has DICT_4X4_50 markers): never found.
        status, p = self.rest("POST", "/api/calibration",
                              {"mode": "intrinsics", "cameras": ["cam0"], "auto_capture": False,
                               "board": {"type": "charuco", "dictionary": "DICT_5X5_50"}})
        self.assertEqual(status, 201, p)
        sid = p["id"]
        status, reply = self.rest("POST", "/api/calibration", {"mode": "full"})
        self.assertEqual(status, 409, reply)
        self.assertIn(sid, reply["error"]["message"])
        status, reply = self.capture(sid)
        self.assertEqual(status, 409, reply)
        self.assertIn("not found", reply["message"])
        self.assertEqual(self.rest("POST", "/api/calibration/%s/apply" % sid)[0], 409)
        self.assertEqual(self.rest("POST", "/api/calibration/%s/solve" % sid)[0], 202)
        p = self.wait_state(sid, ["CALIBRATION_STATE_FAILED", "CALIBRATION_STATE_SOLVED"], 30)
        self.assertEqual(p["state"], "CALIBRATION_STATE_FAILED")
        self.assertIn("no views", p["message"])
        self.assertEqual(self.rest("POST", "/api/calibration/%s/apply" % sid)[0], 409)
        self.cancel(sid)

        # The simulator's board, but only two views: too few.
        status, p = self.rest("POST", "/api/calibration", {"mode": "intrinsics", "cameras": ["cam0"], "auto_capture": False})
        self.assertEqual(status, 201, p)
        sid = p["id"]
        captured = 0
        last = None
        deadline = time.time() + 60
        while captured < 2 and time.time() < deadline:
            status, reply = self.capture(sid)
            last = (status, reply)
            if status == 200:
                self.assertEqual(reply["cameras"], ["cam0"])
                captured += 1
                time.sleep(1.0)  # the next pose
        self.assertEqual(captured, 2, last)
        self.assertEqual(self.rest("POST", "/api/calibration/%s/solve" % sid)[0], 202)
        p = self.wait_state(sid, ["CALIBRATION_STATE_FAILED", "CALIBRATION_STATE_SOLVED"], 30)
        self.assertEqual(p["state"], "CALIBRATION_STATE_FAILED", p)
        self.assertIn("views", p["message"])
        self.cancel(sid)
        self.assertEqual(self.rig(), before)
        self.assertFalse(os.path.exists(os.path.join(self.server.dir, "calibration", "rig.yaml")))

    def test_3_full_calibration_applied_live_and_rolled_back(self):
        truth = self.rig()
        status, p = self.rest("POST", "/api/calibration", {"mode": "full"})
        self.assertEqual(status, 201, p)
        sid = p["id"]
        self.assertEqual(p["step"], "intrinsics")
        # Views are kept by themselves while the simulated board moves; the steps follow.
        deadline = time.time() + ARGS.collect_timeout
        steps = set()
        while time.time() < deadline:
            status, p = self.rest("GET", "/api/calibration/" + sid)
            steps.add(p["step"])
            if p["step"] == "done":
                break
            time.sleep(1.0)
        print("collected:", json.dumps({c["camera"]: [c["views"], round(c["coverage"], 2)] for c in p["cameras"]}),
              "extrinsics", p["extrinsicsViews"], "placements", p["placementViews"], file=sys.stderr)
        self.assertEqual(p["step"], "done", p)
        self.assertEqual(steps, {"intrinsics", "extrinsics", "table", "done"})
        for c in p["cameras"]:
            self.assertGreaterEqual(c["views"], 6, c)
        self.assertEqual(self.rest("POST", "/api/calibration/%s/solve" % sid)[0], 202)
        p = self.wait_state(sid, ["CALIBRATION_STATE_SOLVED", "CALIBRATION_STATE_FAILED"], 120)
        self.assertEqual(p["state"], "CALIBRATION_STATE_SOLVED", p["message"])
        report = p["report"]
        print("solved: RMS %.3f px" % report["rms_px"], file=sys.stderr)
        self.assertLess(report["rms_px"], 1.0)
        self.assertTrue(report["bundle"]["table_registered"])
        self.assertTrue(report["bundle"]["pairs"])

        frames_before = self.status()["frameSetsProcessed"]
        status, applied = self.rest("POST", "/api/calibration/%s/apply" % sid)
        self.assertEqual(status, 200, applied)
        rig_file = os.path.join(self.server.dir, "calibration", "rig.yaml")
        self.assertTrue(os.path.exists(rig_file))
        # The slots (app/calibration_slots.h): the one in use, the previous one (the simulator's own).
        with open(os.path.join(rig_file + ".slots", "state.json")) as f:
            state = json.load(f)
        self.assertEqual(state, {"in_use": sid, "previous": ""})
        self.assertTrue(os.path.exists(os.path.join(rig_file + ".slots", "slot-" + sid, "report.json")))
        solved = self.rig()
        self.assertEqual(solved["calibration_id"], sid)
        for t, s in zip(truth["cameras"], solved["cameras"]):
            self.assertNotEqual(t["camera_matrix"], s["camera_matrix"])  # the new calibration, not the old
            self.assertAlmostEqual(s["camera_matrix"][0] / t["camera_matrix"][0], 1.0, delta=0.02)
            for a, b in zip(s["centre_in_table"], t["centre_in_table"]):
                self.assertAlmostEqual(a, b, delta=0.05)
            print("%s: fx %.2f (truth %.2f), centre error %.1f mm" % (
                s["name"], s["camera_matrix"][0], t["camera_matrix"][0],
                1000 * sum((a - b) ** 2 for a, b in zip(s["centre_in_table"], t["centre_in_table"])) ** 0.5),
                file=sys.stderr)
        self.assertEqual(self.status()["calibrationId"], sid)

        # Without a restart the pipeline runs on it and streams the rally again.
        async def collect(seconds):
            kinds = {}
            async def run():
                async for e in ttvision_client.stream(self.server.ws, topics=["ball", "racket"]):
                    kinds[e.WhichOneof("payload")] = kinds.get(e.WhichOneof("payload"), 0) + 1
            try:
                await asyncio.wait_for(run(), seconds)
            except asyncio.TimeoutError:
                pass
            return kinds
        time.sleep(2.0)
        kinds = asyncio.run(collect(4.0))
        print("after apply:", kinds, file=sys.stderr)
        self.assertGreater(kinds.get("ball", 0), 20)
        self.assertGreater(kinds.get("racket", 0), 20)
        self.assertGreater(self.status()["frameSetsProcessed"], frames_before)
        status, p = self.rest("GET", "/api/calibration/" + sid)
        self.assertEqual(p["state"], "CALIBRATION_STATE_APPLIED")

        # Rollback restores the one before; a second rollback the new one.
        status, reply = self.rest("POST", "/api/calibration/rollback")
        self.assertEqual(status, 200, reply)
        back = self.rig()
        self.assertEqual([c["camera_matrix"] for c in back["cameras"]], [c["camera_matrix"] for c in truth["cameras"]])
        self.assertEqual(back["calibration_id"], "")
        self.assertFalse(os.path.exists(rig_file))  # the source's own again
        # Applying the same session twice is refused (it is applied).
        self.assertEqual(self.rest("POST", "/api/calibration/%s/apply" % sid)[0], 409)
        status, reply = self.rest("POST", "/api/calibration/rollback")
        self.assertEqual(status, 200, reply)
        self.assertEqual(self.rig()["calibration_id"], sid)

        # The progress went out on the WebSocket too.
        states = {m.state for m in self.progress if m.id == sid}
        self.assertTrue(states, "no /calibration message")
        print("ws progress messages:", len([m for m in self.progress if m.id == sid]), file=sys.stderr)

    def status(self):
        status, s = self.rest("GET", "/api/status")
        self.assertEqual(status, 200)
        return s


if __name__ == "__main__":
    parser = argparse.ArgumentParser()
    parser.add_argument("--binary", required=True)
    parser.add_argument("--proto-python", required=True)
    parser.add_argument("--collect-timeout", type=float, default=360)
    ARGS, rest = parser.parse_known_args()
    unittest.main(argv=[sys.argv[0]] + rest, verbosity=2)
