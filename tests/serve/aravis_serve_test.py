"""End-to-end with Aravis for real: four of Aravis' virtual GigE Vision cameras
(tests/fake_gige_camera.cc: arv_gv_fake_camera on 127.0.0.x, filled with the simulator's frames)
feed `ttvision serve` over GigE Vision on loopback; the server runs the pipeline and streams.
Killing one camera shows it disconnected in /api/status while the rest keeps running; it
reconnects when the camera returns.

    python3 tests/serve/aravis_serve_test.py --binary build/bin/ttvision \\
        --fake-camera build/tests/fake_gige_camera --proto-python build/python
"""

import argparse
import asyncio
import os
import select
import subprocess
import sys
import tempfile
import time
import unittest

ARGS = None
HERE = os.path.dirname(os.path.abspath(__file__))
CAMERAS = [("cam0", "127.0.0.21"), ("cam1", "127.0.0.22"), ("cam2", "127.0.0.23"), ("cam3", "127.0.0.24")]
FPS = 50
SIZE = "320x256"


def setUpModule():
    global ttvision_client, ServerProcess
    sys.path.insert(0, os.path.join(HERE, "..", "..", "clients", "python"))
    sys.path.insert(0, HERE)
    os.environ["TTVISION_PROTO_PYTHON"] = ARGS.proto_python
    import ttvision_client as client_module
    from server_process import ServerProcess as server_class
    ttvision_client, ServerProcess = client_module, server_class


class AravisServeTest(unittest.TestCase):
    FORMAT = "BayerRG8"
    EXTRA_CONFIG = ""

    def start_camera(self, name, address):
        p = subprocess.Popen([ARGS.fake_camera, "--address", address, "--serial", "TTV-" + name, "--camera", name,
                              "--size", SIZE, "--fps", str(FPS), "--pixel-format", self.FORMAT],
                             stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        line = p.stdout.readline()
        self.assertIn("ready", line, p.stderr.read() if p.poll() is not None else line)
        return p

    def setUp(self):
        self.dir = tempfile.mkdtemp(prefix="ttv-aravis-")
        rig = os.path.join(self.dir, "rig.yaml")
        subprocess.run([ARGS.fake_camera, "--write-rig", rig, "--size", SIZE, "--fps", str(FPS),
                        "--pixel-format", self.FORMAT], check=True, capture_output=True)
        self.cameras = {name: self.start_camera(name, address) for name, address in CAMERAS}
        lines = "\n".join("    - {name: %s, address: %s, pixel_format: %s}" % (c + (self.FORMAT,)) for c in CAMERAS)
        config = ("log_level: warning\nserver:\n  host: 127.0.0.1\n  token: test-token\n"
                  "  recordings_dir: @DIR@/recordings\nsource:\n  type: aravis\n  rig: %s\n  cameras:\n%s\n%s"
                  % (rig, lines, self.EXTRA_CONFIG))
        self.server = ServerProcess(ARGS.binary, config)

    def fault(self, name, line):
        """A fault for camera `name` (fake_gige_camera's stdin commands); waits for its ack."""
        p = self.cameras[name]
        p.stdin.write(line + "\n")
        p.stdin.flush()
        ready, _, _ = select.select([p.stdout], [], [], 10.0)
        self.assertTrue(ready, "fake camera %s did not answer %r in 10 s" % (name, line))
        self.assertEqual(p.stdout.readline().strip(), "ok " + line)

    def tearDown(self):
        code = self.server.stop()
        for p in self.cameras.values():
            p.terminate()
            p.wait(10)
        self.assertEqual(code, 0)

    def status(self):
        status, body, _ = ttvision_client.rest(self.server.base, "GET", "/api/status")
        self.assertEqual(status, 200)
        return body

    def wait_for(self, predicate, seconds, what):
        deadline = time.monotonic() + seconds
        last = None
        while time.monotonic() < deadline:
            last = self.status()
            if predicate(last):
                return last, seconds - (deadline - time.monotonic())
            time.sleep(0.2)
        self.fail("%s not within %.0f s: %s" % (what, seconds, last))

    def states(self, body):
        return {c["name"]: c["state"] for c in body["cameras"]}

    def test_streams_over_gige_vision_and_survives_a_lost_camera(self):
        if self.FORMAT != "BayerRG8":
            self.skipTest("the Bayer rig's test")
        body, took = self.wait_for(lambda b: set(self.states(b).values()) == {"CAMERA_STATE_STREAMING"}
                                   and b["fps"] > 0.8 * FPS and all(c["fps"] > 0.8 * FPS for c in b["cameras"]),
                                   20, "four cameras streaming at the rate")
        print("all streaming after %.1f s: fps %.1f, latency p50 %.1f ms" % (took, body["fps"], 1e3 * body["latencyP50S"]),
              file=sys.stderr)

        async def listen(seconds):
            kinds = {}
            async def run():
                async for e in ttvision_client.stream(self.server.ws):
                    kind = e.WhichOneof("payload")
                    kinds[kind] = kinds.get(kind, 0) + 1
                    if kind == "racket":
                        # Stamped on the host clock at the end of exposure: shortly before now.
                        self.assertLess(abs(time.time() - e.racket.timestamp_ns * 1e-9), 1.0)
            try:
                await asyncio.wait_for(run(), seconds)
            except asyncio.TimeoutError:
                pass
            return kinds
        kinds = asyncio.run(listen(4.0))
        print("stream over GigE Vision: %s" % kinds, file=sys.stderr)
        self.assertGreater(kinds.get("racket", 0), FPS)
        self.assertGreater(kinds.get("status", 0), 1)

        # Kill cam1: it shows as lost, the others stream on, the pipeline keeps running.
        self.cameras["cam1"].kill()
        self.cameras["cam1"].wait(10)
        before = int(self.status()["frameSetsProcessed"])
        body, took = self.wait_for(lambda b: self.states(b)["cam1"] in ("CAMERA_STATE_DISCONNECTED", "CAMERA_STATE_STALLED"),
                                   10, "cam1 shown lost")
        print("cam1 lost after %.1f s: %s" % (took, [c["message"] for c in body["cameras"] if c["name"] == "cam1"]),
              file=sys.stderr)
        time.sleep(1.5)
        body = self.status()
        self.assertEqual(self.states(body)["cam0"], "CAMERA_STATE_STREAMING")
        self.assertEqual(self.states(body)["cam2"], "CAMERA_STATE_STREAMING")
        self.assertGreater(int(body["frameSetsProcessed"]), before + FPS // 2)
        kinds = asyncio.run(listen(2.0))
        self.assertGreater(kinds.get("racket", 0), FPS // 2)

        # It comes back.
        self.cameras["cam1"] = self.start_camera("cam1", "127.0.0.22")
        body, took = self.wait_for(lambda b: self.states(b)["cam1"] == "CAMERA_STATE_STREAMING", 20, "cam1 reconnected")
        print("cam1 reconnected after %.1f s" % took, file=sys.stderr)


    def test_damaged_and_wrong_sized_frames_are_counted_and_survived(self):
        """Aravis' own packet loss on cam2 (frames arrive with missing packets), then cam3
        streaming images of the wrong size: status says which camera and what, the others stream
        on, the pipeline keeps processing, and both cameras recover when the fault ends."""
        if self.FORMAT != "BayerRG8":
            self.skipTest("the Bayer rig's test")
        self.wait_for(lambda b: set(self.states(b).values()) == {"CAMERA_STATE_STREAMING"}, 20,
                      "four cameras streaming")
        cams = lambda b: {c["name"]: c for c in b["cameras"]}
        start = cams(self.status())
        # Packet loss. A frame whose packets were lost (the server asks for no resends of a
        # frame it has moved past) comes incomplete and is dropped, counted as such.
        self.fault("cam2", "loss 0.02")
        body, took = self.wait_for(
            lambda b: int(cams(b)["cam2"].get("framesIncomplete", 0)) > int(start["cam2"].get("framesIncomplete", 0)) + 5,
            15, "cam2's damaged frames counted")
        before = int(body["frameSetsProcessed"])
        time.sleep(1.0)
        body = self.status()
        c = cams(body)
        print("loss 2 %% on cam2 for %.1f s: cam2 %s incomplete of %s dropped, state %s; cam0 %s incomplete"
              % (took + 1, c["cam2"].get("framesIncomplete"), c["cam2"].get("framesDropped"), c["cam2"]["state"],
                 c["cam0"].get("framesIncomplete", 0)), file=sys.stderr)
        self.assertGreater(int(body["frameSetsProcessed"]), before + FPS // 2)
        self.assertEqual(int(c["cam0"].get("framesIncomplete", 0)), int(start["cam0"].get("framesIncomplete", 0)))
        self.assertEqual(self.states(body)["cam0"], "CAMERA_STATE_STREAMING")
        self.fault("cam2", "restore")
        settled = int(cams(self.status())["cam2"].get("framesIncomplete", 0))
        body, _ = self.wait_for(lambda b: cams(b)["cam2"]["fps"] > 0.8 * FPS, 10, "cam2 back at its rate")
        time.sleep(1.0)
        self.assertLessEqual(int(cams(self.status())["cam2"].get("framesIncomplete", 0)), settled + 2)

        # The wrong size: cam3 goes to ERROR naming the sizes; the server's reconnect sets the
        # camera's region again, which ends the fault, and cam3 streams again.
        self.fault("cam3", "size 256x256")
        body, took = self.wait_for(lambda b: self.states(b)["cam3"] == "CAMERA_STATE_ERROR", 10, "cam3 in error")
        message = cams(body)["cam3"]["message"]
        print("cam3 at 256x256: %s after %.1f s: %r" % (self.states(body)["cam3"], took, message), file=sys.stderr)
        self.assertIn("256x256", message)
        self.assertIn("320x256", message)
        before = int(body["frameSetsProcessed"])
        time.sleep(1.0)
        body = self.status()
        self.assertGreater(int(body["frameSetsProcessed"]), before + FPS // 2)
        self.assertEqual(self.states(body)["cam0"], "CAMERA_STATE_STREAMING")
        body, took = self.wait_for(lambda b: self.states(b)["cam3"] == "CAMERA_STATE_STREAMING", 20, "cam3 recovered")
        print("cam3 streaming again after %.1f s" % took, file=sys.stderr)


class AravisMono8ServeTest(AravisServeTest):
    """Monochrome industrial cameras: the motion method finds the ball by brightness and motion."""
    FORMAT = "Mono8"
    EXTRA_CONFIG = "ball:\n  detector:\n    method: motion\nracket:\n  enabled: false\nstroke:\n  enabled: false\n"

    def test_mono8_cameras_publish_the_balls_2d_track(self):
        self.wait_for(lambda b: set(self.states(b).values()) == {"CAMERA_STATE_STREAMING"}, 20,
                      "four mono8 cameras streaming")
        seen = {"observations": 0, "tracked": 0, "marked": 0}

        async def run():
            async for e in ttvision_client.stream(self.server.ws, topics=["observations"]):
                if e.WhichOneof("payload") != "observations":
                    continue
                seen["observations"] += 1
                for b in e.observations.balls:
                    seen["tracked"] += b.track_id > 0
                    seen["marked"] += b.is_ball
        try:
            asyncio.run(asyncio.wait_for(run(), 6.0))
        except asyncio.TimeoutError:
            pass
        print("mono8 over GigE Vision: %s" % seen, file=sys.stderr)
        self.assertGreater(seen["observations"], FPS)
        self.assertGreater(seen["tracked"], 0)
        self.assertGreater(seen["marked"], 0)
        # What the motion method learnt of the ball, per camera, in /api/status.
        learnt = {c["name"]: c.get("learntBall") for c in self.status()["cameras"]}
        print("learnt: %s" % learnt, file=sys.stderr)
        # cam0 and cam1 watch the ball (corners4); the racket cameras run no ball detector.
        for name in ("cam0", "cam1"):
            self.assertIsNotNone(learnt[name], learnt)
            self.assertGreater(learnt[name]["samples"], 0, learnt)
            self.assertGreater(learnt[name]["widthPx"], 1.0, learnt)
        self.assertIsNone(learnt["cam2"], learnt)


if __name__ == "__main__":
    parser = argparse.ArgumentParser()
    parser.add_argument("--binary", required=True)
    parser.add_argument("--fake-camera", required=True)
    parser.add_argument("--proto-python", required=True)
    ARGS, rest = parser.parse_known_args()
    unittest.main(argv=[sys.argv[0]] + rest, verbosity=2)
