"""Foxglove against a live `ttvision serve` on the simulated rig:

- the /foxglove endpoint with Foxglove's own client (@foxglove/ws-protocol, tests/foxglove/
  ws_check.mjs): every advertised channel subscribed, every message decoded with its advertised
  schema by protobufjs; our topics and Foxglove's all carry messages; the SceneUpdate entities
  have the expected ids, the table frame and their colours (ball orange, racket red and black);
  a recording started and stopped meanwhile shows on /recording;
- that recording, read by @mcap/core (tests/mcap/read_mcap.mjs, every message decoded with its
  schema): it holds Foxglove's channels with their schemas beside ours.

    python3 tests/foxglove/foxglove_test.py --binary build/bin/ttvision --proto-python build/python
"""

import argparse
import json
import os
import subprocess
import sys
import time
import unittest

ARGS = None
HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.join(HERE, "..", "..")


def setUpModule():
    global rest, ServerProcess, SIM_CONFIG
    sys.path.insert(0, os.path.join(ROOT, "clients", "python"))
    sys.path.insert(0, os.path.join(ROOT, "tests", "serve"))
    os.environ["TTVISION_PROTO_PYTHON"] = ARGS.proto_python
    from ttvision_client import rest as rest_function
    import server_process
    rest, ServerProcess, SIM_CONFIG = rest_function, server_process.ServerProcess, server_process.SIM_CONFIG


class FoxgloveTest(unittest.TestCase):
    def test_live_endpoint_and_recording(self):
        server = ServerProcess(ARGS.binary, SIM_CONFIG)
        try:
            check = subprocess.Popen(["node", os.path.join(HERE, "ws_check.mjs"),
                                      "ws://127.0.0.1:%d/foxglove" % server.port, "14"],
                                     stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
            time.sleep(3.0)
            status, rec, _ = rest(server.base, "POST", "/api/recordings", {"images": "preview"}, "test-token")
            self.assertEqual(status, 201, rec)
            time.sleep(5.0)
            status, stopped, _ = rest(server.base, "POST", "/api/recordings/%s/stop" % rec["id"], None, "test-token")
            self.assertEqual(status, 200, stopped)
            out, err = check.communicate(timeout=120)
            self.assertEqual(check.returncode, 0, err)
            live = json.loads(out)

            # Every channel decoded; these carry messages on a rally.
            self.assertEqual(live["serverInfo"]["name"], "ttvision")
            topics = live["topics"]
            cameras = sorted({t.split("/")[1] for t in topics if t.endswith("/calibration") and t != "/calibration"})
            self.assertEqual(cameras, ["cam0", "cam1", "cam2", "cam3"])
            expected = {"/ball": "ttvision.v1.BallState", "/racket": "ttvision.v1.RacketPose",
                        "/prediction": "ttvision.v1.BallPrediction", "/status": "ttvision.v1.PipelineStatus",
                        "/recording": "ttvision.v1.RecordingStatus", "/foxglove/scene": "foxglove.SceneUpdate",
                        "/tf": "foxglove.FrameTransforms"}
            for camera in cameras:
                expected["/%s/calibration" % camera] = "foxglove.CameraCalibration"
                expected["/%s/image/compressed" % camera] = "foxglove.CompressedImage"
                expected["/%s/image" % camera] = "ttvision.v1.CameraImage"
                expected["/%s/observations" % camera] = "ttvision.v1.CameraObservations"
            for topic, schema in expected.items():
                self.assertIn(topic, topics)
                self.assertEqual(topics[topic]["schema"], schema, topic)
                self.assertGreater(topics[topic]["count"], 0, topic)
            for topic in ("/stroke", "/bounce", "/calibration"):
                self.assertIn(topic, topics)  # advertised; messages when they happen

            # The transforms put every camera under the table frame; calibrations have a K.
            tf = topics["/tf"]["first"]["transforms"]
            self.assertEqual(sorted(t["childFrameId"] for t in tf), cameras)
            self.assertTrue(all(t["parentFrameId"] == "table" for t in tf))
            cal = topics["/cam0/calibration"]["first"]
            self.assertEqual(cal["frameId"], "cam0")
            self.assertEqual(cal["distortionModel"], "plumb_bob")
            self.assertEqual(len(cal["K"]), 9)
            self.assertEqual(topics["/cam0/image/compressed"]["first"]["format"], "jpeg")

            # The scene: ids, frames, colours.
            entities = live["entities"]
            for entity in ("table", "ball", "ball_trail", "prediction", "racket"):
                self.assertIn(entity, entities)
                self.assertEqual(entities[entity]["frames"], ["table"], entity)
            self.assertEqual(entities["ball"]["spheres_colours"], [[1, 0.55, 0, 1]])
            red, black = entities["racket"]["cylinders_colours"]
            self.assertGreater(red[0], 0.8)
            self.assertLess(red[1] + red[2], 0.2)
            self.assertLess(sum(black[:3]), 0.2)
            self.assertEqual(entities["racket"]["arrows"], 1)
            self.assertEqual(entities["table"]["cubes_colours"][0], [0.05, 0.22, 0.45, 1])
            print("foxglove live: %s" % json.dumps({t: v["count"] for t, v in topics.items()}), file=sys.stderr)

            # The recording: Foxglove's channels beside ours, every message decoded by @mcap/core.
            path = stopped["path"]
            read = subprocess.run(["node", os.path.join(ROOT, "tests", "mcap", "read_mcap.mjs"), path],
                                  capture_output=True, text=True, timeout=300)
            self.assertEqual(read.returncode, 0, read.stderr)
            summary = json.loads(read.stdout)
            self.assertEqual(summary["decoded"], summary["messages"])
            recorded = summary["topics"]
            for topic, schema in (("/foxglove/scene", "foxglove.SceneUpdate"), ("/tf", "foxglove.FrameTransforms"),
                                  ("/cam0/calibration", "foxglove.CameraCalibration"),
                                  ("/cam3/image/compressed", "foxglove.CompressedImage"),
                                  ("/ball", "ttvision.v1.BallState")):
                self.assertIn(topic, recorded)
                self.assertEqual(recorded[topic]["schema"], schema, topic)
                self.assertEqual(recorded[topic]["message_encoding"], "protobuf")
            self.assertGreaterEqual(recorded["/tf"]["count"], 4)  # about once a second for 5 s
            self.assertEqual(summary["metadata"]["recording"]["foxglove"], "true")
            print("foxglove recording: %s" % json.dumps({t: v["count"] for t, v in recorded.items()
                                                         if not t.startswith("/cam") or t.startswith("/cam0")}),
                  file=sys.stderr)
        finally:
            self.assertEqual(server.stop(), 0)


if __name__ == "__main__":
    parser = argparse.ArgumentParser()
    parser.add_argument("--binary", required=True)
    parser.add_argument("--proto-python", required=True)
    ARGS, rest_args = parser.parse_known_args()
    unittest.main(argv=[sys.argv[0]] + rest_args, verbosity=2)
