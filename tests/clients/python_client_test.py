"""The Python client (clients/python) against a live `ttvision serve` on the simulated rig: it
receives and decodes every topic, sync and asyncio, keeps the latest state, survives a server
restart and resumes; the example robot controller prints hitting-plane crossings; the
calibration script completes a calibration (--calibration)."""

import argparse
import asyncio
import json
import math
import os
import subprocess
import sys
import time
import unittest

ARGS = None
HERE = os.path.dirname(os.path.abspath(__file__))
CLIENTS = os.path.join(HERE, "..", "..", "clients", "python")


def setUpModule():
    global tc, ServerProcess, CONFIG, CALIBRATION_CONFIG, free_port
    sys.path.insert(0, CLIENTS)
    sys.path.insert(0, os.path.join(HERE, "..", "serve"))
    os.environ["TTVISION_PROTO_PYTHON"] = ARGS.proto_python
    import ttvision_client
    import server_process
    tc, ServerProcess, free_port = ttvision_client, server_process.ServerProcess, server_process.free_port
    CONFIG, CALIBRATION_CONFIG = server_process.SIM_CONFIG, server_process.CALIBRATION_CONFIG.replace("info", "warning")


def finite(v):
    return all(math.isfinite(x) for x in (v.x, v.y, v.z))


class StreamTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.port = free_port()
        cls.server = ServerProcess(ARGS.binary, CONFIG, port=cls.port)

    @classmethod
    def tearDownClass(cls):
        assert cls.server.stop() == 0

    def test_1_every_topic_decoded_with_the_sync_client(self):
        api = tc.Rest(self.server.base, "test-token")
        kinds = {}
        with tc.SyncClient(self.server.ws, topics=tc.TOPICS) as client:
            client.on("*", lambda e: kinds.setdefault(e.WhichOneof("payload"), e))
            info = client.wait("server_info", 10)
            self.assertEqual(info.schema_version, 1)
            self.assertEqual([c.name for c in info.cameras], ["cam0", "cam1", "cam2", "cam3"])
            # Calibration progress and recording state come when something happens.
            session = api.post("/api/calibration", {"mode": "intrinsics", "cameras": ["cam0"], "auto_capture": False})
            client.wait("calibration", 10, where=lambda c: c.id == session["id"])
            api.delete("/api/calibration/" + session["id"])
            rec = api.post("/api/recordings", {"images": "none"})
            client.wait("recording", 10, where=lambda r: r.id == rec["id"])
            time.sleep(1.0)
            api.post("/api/recordings/%s/stop" % rec["id"])
            stroke = client.wait("stroke", 120, where=lambda s: True)
            deadline = time.time() + 30
            wanted = {"server_info", "ball", "prediction", "racket", "stroke", "status", "calibration", "recording",
                      "image", "observations"}
            while not wanted <= set(kinds) and time.time() < deadline:
                time.sleep(0.2)
            self.assertEqual(wanted - set(kinds), set())
            self.assertEqual(client.stats.connects, 1)
            latest = client.latest
            self.assertTrue(finite(latest.ball.position))
            self.assertLess(latest.age("status"), 2.5)
            self.assertEqual(sorted(latest.images), ["cam0", "cam1", "cam2", "cam3"])
        self.assertIn(stroke.type, range(1, 6))
        self.assertAlmostEqual(sum(stroke.probabilities), 1.0, places=4)
        self.assertEqual(kinds["image"].image.data[:2], b"\xff\xd8")  # a JPEG
        self.assertTrue(finite(kinds["racket"].racket.normal))
        self.assertGreater(len(kinds["prediction"].prediction.path), 10)
        self.assertEqual(len(kinds["status"].status.cameras), 4)
        print("sync client: %s" % json.dumps(sorted(kinds)), file=sys.stderr)

    def test_2_asyncio_client_with_callbacks_and_topic_change(self):
        async def run():
            client = tc.Client(self.server.ws, topics=["status"])
            seen = []
            client.on("status", lambda s: seen.append("status"))

            async def on_ball(ball):
                seen.append("ball")
                if seen.count("ball") == 5:
                    client.close()
            client.on("ball", on_ball)

            async def later():
                await asyncio.sleep(1.5)
                await client.set_topics(["ball"])
            asyncio.ensure_future(later())
            await asyncio.wait_for(client.run(), 30)
            return seen, client
        seen, client = asyncio.run(run())
        # close() after the fifth: a message already read (a track's end and the next track's first
        # come in the same frame) may still be delivered.
        self.assertGreaterEqual(seen.count("ball"), 5)
        self.assertLessEqual(seen.count("ball"), 7)
        self.assertIn("status", seen[:seen.index("ball")])
        self.assertIsNotNone(client.latest.ball)

    def test_3_survives_a_server_restart_and_resumes(self):
        with tc.SyncClient(self.server.ws, topics=["ball", "status"], min_backoff_s=0.2, max_backoff_s=1.0) as client:
            client.wait("status", 10)
            self.assertTrue(client.stats.connected)
            self.assertEqual(self.server.stop(), 0)
            deadline = time.time() + 10
            while client.stats.connected and time.time() < deadline:
                time.sleep(0.05)
            self.assertFalse(client.stats.connected)
            type(self).server = ServerProcess(ARGS.binary, CONFIG, port=self.port)
            info = client.wait("server_info", 30, where=lambda i: client.stats.connects >= 2)
            self.assertEqual(info.source, "sim")
            client.wait("ball", 20)
            client.wait("status", 10)
            self.assertEqual(client.stats.connects, 2)
            print("restart: reconnected (%s)" % client.stats.last_error, file=sys.stderr)

    def test_4_the_example_robot_controller_prints_hitting_plane_crossings(self):
        env = dict(os.environ, TTVISION_PROTO_PYTHON=ARGS.proto_python)
        out = subprocess.run([sys.executable, os.path.join(CLIENTS, "examples", "robot_controller.py"),
                              "--url", self.server.ws, "--seconds", "12"],
                             capture_output=True, text=True, env=env, timeout=60)
        self.assertEqual(out.returncode, 0, out.stderr)
        crossings = [json.loads(line) for line in out.stdout.splitlines()]
        self.assertGreater(len(crossings), 0, out.stderr)
        for c in crossings:
            self.assertEqual(c["plane_x_m"], 1.5)
            self.assertAlmostEqual(c["position_m"][0], 1.5, delta=0.02)
            self.assertGreater(c["velocity_mps"][0], 0)  # towards the robot
            self.assertTrue(all(abs(v) < 20 for v in c["position_m"] + c["velocity_mps"]), c)  # finite, physical
        print("robot controller: %d crossings, e.g. %s" % (len(crossings), crossings[-1]), file=sys.stderr)


class CalibrationScriptTest(unittest.TestCase):
    def test_the_script_completes_a_full_calibration_on_the_simulated_rig(self):
        if not ARGS.calibration:
            self.skipTest("--calibration not given")
        server = ServerProcess(ARGS.binary, CALIBRATION_CONFIG)
        try:
            env = dict(os.environ, TTVISION_PROTO_PYTHON=ARGS.proto_python)
            report = os.path.join(server.dir, "report.json")
            out = subprocess.run([sys.executable, os.path.join(CLIENTS, "examples", "calibrate.py"),
                                  "--url", server.base, "--token", "test-token", "--mode", "full",
                                  "--timeout", "400", "--report", report],
                                 capture_output=True, text=True, env=env, timeout=600)
            print(out.stdout + out.stderr[-1500:], file=sys.stderr)
            self.assertEqual(out.returncode, 0)
            self.assertIn("solved, RMS", out.stdout)
            self.assertIn("applied", out.stdout)
            with open(report) as f:
                self.assertLess(json.load(f)["rms_px"], 1.0)
            _, calibration, _ = tc.rest(server.base, "GET", "/api/calibration")
            self.assertTrue(calibration["in_use"]["id"].startswith("cal-"), calibration)
            self.assertTrue(os.path.exists(os.path.join(server.dir, "calibration", "rig.yaml")))
        finally:
            self.assertEqual(server.stop(), 0)


if __name__ == "__main__":
    parser = argparse.ArgumentParser()
    parser.add_argument("--binary", required=True)
    parser.add_argument("--proto-python", required=True)
    parser.add_argument("--calibration", action="store_true", help="also run the calibration script (about 2 min)")
    ARGS, rest = parser.parse_known_args()
    unittest.main(argv=[sys.argv[0]] + rest, verbosity=2)
