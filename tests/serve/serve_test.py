"""End-to-end: `ttvision serve` on the simulated rig, a Python client of the WebSocket stream
(Debian's python3-websockets and python3-protobuf, code generated from proto/), the REST API's
errors, a client that sends garbage, and shutdown.

    python3 tests/serve/serve_test.py --binary build/bin/ttvision --proto-python build/python
"""

import argparse
import asyncio
import http.client
import json
import math
import os
import signal
import sys
import time
import unittest

ARGS = None
# A message's age at receipt, and the pipeline's latency, stay below this: the server's queues
# are bounded and a slow client is held back at server.client_max_lag_s (2 s), so more means a
# backlog that grows. Generous on purpose: speed is the benchmarks' business.
MAX_AGE_S = 5.0


def setUpModule():
    global ttvision_client, websockets, ServerProcess, SIM_CONFIG
    sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "clients", "python"))
    sys.path.insert(0, os.path.dirname(__file__))
    os.environ["TTVISION_PROTO_PYTHON"] = ARGS.proto_python
    import ttvision_client as client_module
    import websockets as websockets_module
    from server_process import ServerProcess as server_class, SIM_CONFIG as config
    ttvision_client, websockets, ServerProcess, SIM_CONFIG = client_module, websockets_module, server_class, config


def raw_request(port, method, target, body=b"", headers=None):
    """A request sent as written (no client-side path normalisation)."""
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=30)
    conn.putrequest(method, target, skip_host=False, skip_accept_encoding=True)
    for k, v in (headers or {}).items():
        conn.putheader(k, v)
    if body:
        conn.putheader("Content-Length", str(len(body)))
    conn.endheaders()
    if body:
        conn.send(body)
    response = conn.getresponse()
    data = response.read()
    conn.close()
    return response.status, data


class ServeTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.server = ServerProcess(ARGS.binary, SIM_CONFIG)

    @classmethod
    def tearDownClass(cls):
        code = cls.server.stop()
        assert code == 0, "serve exited with %s: %s" % (code, "".join(cls.server.errors[-20:]))
        assert any("stopped" in line for line in cls.server.lines), cls.server.lines

    def rest(self, method, path, body=None, token=None, raw=None):
        return ttvision_client.rest(self.server.base, method, path, body, token, raw)

    def test_1_stream_carries_every_topic_with_sane_values(self):
        async def collect(seconds):
            got = []
            async def run():
                async for e in ttvision_client.stream(self.server.ws):
                    got.append((time.time(), e))
            try:
                await asyncio.wait_for(run(), seconds)
            except asyncio.TimeoutError:
                pass
            return got
        got = asyncio.run(collect(ARGS.stream_seconds))
        kinds = [e.WhichOneof("payload") for _, e in got]
        self.assertEqual(kinds[0], "server_info")
        info = got[0][1].server_info
        self.assertEqual(info.schema_version, 1)
        self.assertEqual(len(info.cameras), 4)
        self.assertIn("ball", info.topics)
        counts = {k: kinds.count(k) for k in set(kinds)}
        print("stream counts over %.0f s: %s" % (ARGS.stream_seconds, counts), file=sys.stderr)
        for kind in ("ball", "prediction", "racket", "status", "stroke"):
            self.assertGreater(counts.get(kind, 0), 0, "no %s message in %s" % (kind, counts))
        self.assertNotIn("image", counts)  # previews only on request
        self.assertNotIn("observations", counts)
        seqs = [e.seq for _, e in got]
        self.assertEqual(seqs, sorted(seqs))
        self.assertEqual(seqs[0], 0)
        for received, e in got:
            kind = e.WhichOneof("payload")
            if kind == "ball":
                b = e.ball
                self.assertLess(abs(b.position.x), 4.0)
                self.assertLess(abs(b.position.y), 3.0)
                self.assertGreater(b.position.z, -0.9)
                self.assertLess(b.position.z, 3.0)
                self.assertLess(math.sqrt(b.velocity.x ** 2 + b.velocity.y ** 2 + b.velocity.z ** 2), 40.0)
                self.assertEqual(len(b.position_covariance), 9)
                # The stamp is the end of exposure on the host clock: before receipt, and not
                # by more than a backlog the server lets build up (bounded queues, flow control;
                # the bound is generous: a busy 2-core machine is slow, never stuck).
                age = received - b.timestamp_ns * 1e-9
                self.assertGreater(age, -0.01)
                self.assertLess(age, MAX_AGE_S)
            elif kind == "prediction":
                self.assertGreaterEqual(len(e.prediction.path), 50)
                ts = [p.timestamp_ns for p in e.prediction.path]
                self.assertEqual(ts, sorted(ts))
            elif kind == "racket":
                n = e.racket.normal
                self.assertAlmostEqual(n.x * n.x + n.y * n.y + n.z * n.z, 1.0, places=6)
                self.assertLess(e.racket.position.x, 0.5)  # the player's side
                if e.racket.measured and e.racket.face == 1:  # the coloured face: its colour and method
                    self.assertEqual(e.racket.rubber_colour, "red")
                    self.assertIn(e.racket.method, (1, 2))
            elif kind == "stroke":
                self.assertIn(e.stroke.type, range(1, 6))
                self.assertEqual(len(e.stroke.probabilities), 5)
                self.assertAlmostEqual(sum(e.stroke.probabilities), 1.0, places=4)
            elif kind == "status":
                s = e.status
                self.assertEqual(s.source, "sim")
                self.assertEqual(len(s.cameras), 4)
                # The racket cameras' learnt rubber colour (the red prior; present once the
                # pipeline has processed their frames) and the learnt outline.
                rubbers = [c.learnt_rubber.colour for c in s.cameras if c.HasField("learnt_rubber")]
                if s.frame_sets_processed > 10:
                    self.assertGreaterEqual(len(rubbers), 2, s)
                self.assertLessEqual(set(rubbers), {"red"})
                if s.racket_shape.poses > 0:
                    self.assertGreater(s.racket_shape.semi_along_m, 0.06)
                    self.assertLess(s.racket_shape.semi_along_m, 0.11)
                # Running (rates are measured by the benchmarks, not asserted here).
                if s.frame_sets_processed > 10:
                    self.assertGreater(s.fps, 0.0)
                    self.assertGreater(s.latency_p50_s, 0.0)
                self.assertLessEqual(s.latency_p50_s, s.latency_p99_s)
                self.assertLess(s.latency_p99_s, MAX_AGE_S)
        processed = [e.status.frame_sets_processed for _, e in got if e.WhichOneof("payload") == "status"]
        self.assertEqual(processed, sorted(processed))
        self.assertGreater(processed[-1], processed[0])

    def test_2_topic_filter(self):
        async def run():
            kinds = set()
            async def loop():
                async for e in ttvision_client.stream(self.server.ws, topics=["stroke", "status"]):
                    kinds.add(e.WhichOneof("payload"))
            try:
                await asyncio.wait_for(loop(), 2.5)
            except asyncio.TimeoutError:
                pass
            return kinds
        kinds = asyncio.run(run())
        self.assertIn("status", kinds)
        self.assertTrue(kinds <= {"server_info", "status", "stroke"}, kinds)
        async def previews():
            got = []
            async def loop():
                async for e in ttvision_client.stream(self.server.ws, topics=["preview"]):
                    if e.WhichOneof("payload") == "image":
                        got.append(e.image)
            try:
                await asyncio.wait_for(loop(), 2.0)
            except asyncio.TimeoutError:
                pass
            return got
        images = asyncio.run(previews())
        cameras = {i.camera for i in images}
        self.assertEqual(cameras, {"cam0", "cam1", "cam2", "cam3"})
        per_camera = len(images) / 4.0
        # At most the preview rate (5 Hz for 2 s, and a set in flight); at least one each.
        self.assertGreaterEqual(min(sum(i.camera == c for i in images) for c in cameras), 1)
        self.assertLessEqual(per_camera, 12)
        self.assertTrue(all(i.data[:2] == b"\xff\xd8" and i.encoding == 1 for i in images))  # JPEG
        self.assertTrue(all(i.width <= 320 for i in images))
        status, body, _ = self.rest("GET", "/ws?topics=ball,wind")
        # A plain GET on /ws is not an upgrade.
        self.assertEqual(status, 426)

    def test_3_rest_errors(self):
        status, body, _ = self.rest("GET", "/healthz")
        self.assertEqual(status, 200)
        self.assertEqual(body["status"], "ok")
        # No token -> 401; a wrong one too.
        status, body, headers = self.rest("POST", "/api/recordings", {"images": "none"})
        self.assertEqual(status, 401)
        self.assertEqual(body["error"]["code"], "unauthorized")
        self.assertEqual(headers.get("WWW-Authenticate"), "Bearer")
        status, _, _ = self.rest("POST", "/api/recordings", {}, token="wrong")
        self.assertEqual(status, 401)
        # Malformed JSON -> 400 with a message.
        status, body, _ = self.rest("POST", "/api/recordings", token=self.server.token, raw=b"{images: ")
        self.assertEqual(status, 400)
        self.assertEqual(body["error"]["code"], "bad_json")
        self.assertIn("not valid JSON", body["error"]["message"])
        status, body, _ = self.rest("POST", "/api/recordings", {"images": "all"}, token=self.server.token)
        self.assertEqual(status, 400)
        self.assertIn("images", body["error"]["message"])
        # Unknown route -> 404; wrong method -> 405.
        status, body, _ = self.rest("GET", "/api/nothing")
        self.assertEqual(status, 404)
        self.assertEqual(body["error"]["code"], "not_found")
        status, body, _ = self.rest("DELETE", "/api/status", token=self.server.token)
        self.assertEqual(status, 405)
        # Path escapes -> 400/404, never a file outside the web root.
        for target in ("/../../etc/passwd", "/%2e%2e/%2e%2e/etc/passwd", "/%2E%2E%2fetc%2fpasswd",
                       "/..%5c..%5cetc/passwd", "/api/recordings/..%2f..%2fetc%2fpasswd"):
            status, data = raw_request(self.server.port, "GET", target)
            self.assertIn(status, (400, 404), target)
            self.assertNotIn(b"root:", data, target)
            self.assertIn(b'"error"', data, target)
        status, data = raw_request(self.server.port, "GET", "/")
        self.assertEqual(status, 200)
        self.assertIn(b"<title>ttvision</title>", data)
        status, data = raw_request(self.server.port, "GET", "/missing.js")
        self.assertEqual(status, 404)
        # Oversize body -> 413.
        status, data = raw_request(self.server.port, "POST", "/api/recordings", b"x" * (200 * 1024),
                                   {"Authorization": "Bearer " + self.server.token,
                                    "Content-Type": "application/json"})
        self.assertEqual(status, 413)
        self.assertIn(b"payload_too_large", data)
        # Still serving.
        status, body, _ = self.rest("GET", "/api/status")
        self.assertEqual(status, 200)
        self.assertEqual(body["source"], "sim")

    def test_4_config_rig_openapi(self):
        status, body, _ = self.rest("GET", "/api/config")
        self.assertEqual(status, 200)
        self.assertEqual(body["server"]["token"], "<redacted>")
        self.assertEqual(body["source"]["type"], "sim")
        status, body, _ = self.rest("PATCH", "/api/config", {"server": {"port": 1}}, token=self.server.token)
        self.assertEqual(status, 409)
        self.assertIn("server.port", body["error"]["message"])
        status, body, _ = self.rest("PATCH", "/api/config", {"ball": {"tracker": {"forecast": {"hitting_plane_x": "far"}}}},
                                    token=self.server.token)
        self.assertEqual(status, 400, body)
        self.assertIn("hitting_plane_x", body["error"]["message"])
        status, body, _ = self.rest("PATCH", "/api/config", {"ball": {"tracker": {"forecast": {"hitting_plane_x": 1.3}}}},
                                    token=self.server.token)
        self.assertEqual(status, 200, body)
        self.assertEqual(body["applied"], ["ball.tracker.forecast.hitting_plane_x"])
        status, body, _ = self.rest("PATCH", "/api/config", {"cameras": {"cam0": {"exposure_s": 0.002}}},
                                    token=self.server.token)
        self.assertEqual(status, 409)  # the simulated rig has no live exposure
        status, body, _ = self.rest("GET", "/api/rig")
        self.assertEqual(status, 200)
        self.assertEqual(len(body["cameras"]), 4)
        self.assertEqual(len(body["cameras"][0]["camera_matrix"]), 9)
        status, body, _ = self.rest("GET", "/api/openapi.json")
        self.assertEqual(status, 200)
        self.assertEqual(body["openapi"], "3.0.3")
        for path in ("/api/status", "/api/rig", "/api/config", "/api/recordings", "/api/recordings/{id}",
                     "/api/recordings/{id}/stop", "/api/sim/scenario", "/healthz"):
            self.assertIn(path, body["paths"])
        status, body, _ = self.rest("POST", "/api/sim/scenario", {"scenario": "no_such"}, token=self.server.token)
        self.assertEqual(status, 404 if status == 404 else 400, body)
        self.assertIn("no_such", body["error"]["message"])

    def test_5_garbage_on_a_websocket_closes_that_client_only(self):
        async def run():
            async with websockets.connect(self.server.ws, max_size=16 << 20) as good, \
                       websockets.connect(self.server.ws, max_size=16 << 20) as bad:
                await bad.recv()  # server_info
                await bad.send("this is not json")
                closed = None
                try:
                    while True:
                        await asyncio.wait_for(bad.recv(), 5)
                except websockets.ConnectionClosed as e:
                    closed = e
                self.assertIsNotNone(closed)
                self.assertEqual(closed.code, 1008)
                self.assertIn("JSON", closed.reason)
                # An oversize message closes too (1009).
                async with websockets.connect(self.server.ws, max_size=16 << 20) as big:
                    await big.recv()
                    await big.send(b"\x00" * 100000)
                    try:
                        while True:
                            await asyncio.wait_for(big.recv(), 5)
                    except websockets.ConnectionClosed as e:
                        self.assertEqual(e.code, 1009)
                # The other client still streams.
                n = 0
                deadline = time.time() + 3
                while time.time() < deadline and n < 20:
                    await asyncio.wait_for(good.recv(), 5)
                    n += 1
                self.assertEqual(n, 20)
                # A valid topics message changes the filter.
                await good.send(json.dumps({"topics": ["status"]}))
                kinds = set()
                deadline = time.time() + 2.5
                while time.time() < deadline:
                    from ttvision.v1 import envelope_pb2
                    e = envelope_pb2.Envelope()
                    e.ParseFromString(await asyncio.wait_for(good.recv(), 5))
                    kinds.add(e.WhichOneof("payload"))
                self.assertIn("status", kinds)
        asyncio.run(run())
        status, body, _ = self.rest("GET", "/api/status")
        self.assertEqual(status, 200)


class FileSourceTest(unittest.TestCase):
    """An image folder without frames.csv (type images), paced at its frame rate and looped."""

    def test_images_source_streams(self):
        import subprocess
        import tempfile
        data = tempfile.mkdtemp(prefix="ttv-images-")
        subprocess.run([ARGS.binary, "simulate", "--scenario", "rally", "--duration", "0.4", "--size", "320x256",
                        "--out", data + "/d"], check=True, capture_output=True)
        os.remove(data + "/d/frames.csv")
        config = SIM_CONFIG.replace("  type: sim\n  scenario: rally\n", "  type: images\n  path: %s/d\n" % data)
        server = ServerProcess(ARGS.binary, config)
        try:
            time.sleep(2.0)
            status, body, _ = ttvision_client.rest(server.base, "GET", "/api/status")
            self.assertEqual(status, 200)
            self.assertEqual(body["source"], "images")
            processed = int(body["frameSetsProcessed"])
            self.assertGreater(processed, 60)  # 60 frames: it looped
            # Paced in real time: a machine busy with other tests may make it drop a set or two
            # (dropping, not lagging, is the live pipeline's contract), never a large share.
            self.assertLessEqual(int(body["frameSetsDropped"]), processed // 20, body)
            self.assertEqual([c["state"] for c in body["cameras"]], ["CAMERA_STATE_STREAMING"] * 4)
        finally:
            self.assertEqual(server.stop(), 0)


class ShutdownTest(unittest.TestCase):
    def test_sigterm_closes_clients_with_going_away(self):
        server = ServerProcess(ARGS.binary, SIM_CONFIG)

        async def run():
            async with websockets.connect(server.ws) as ws:
                await ws.recv()
                server.process.send_signal(signal.SIGTERM)
                try:
                    while True:
                        await asyncio.wait_for(ws.recv(), 10)
                except websockets.ConnectionClosed as e:
                    return e.code, e.reason
        code, reason = asyncio.run(run())
        self.assertEqual(code, 1001)
        self.assertIn("shutting down", reason)
        self.assertEqual(server.process.wait(30), 0)


class LanTest(unittest.TestCase):
    """Bound beyond loopback: every endpoint needs the token or the session cookie."""

    @classmethod
    def setUpClass(cls):
        cls.server = ServerProcess(ARGS.binary, SIM_CONFIG.replace("host: 127.0.0.1", "host: 0.0.0.0"),
                                   env={"TTVISION_TOKEN": "ignored-config-wins"})

    @classmethod
    def tearDownClass(cls):
        assert cls.server.stop() == 0

    def test_everything_needs_authentication_and_a_browser_gets_a_cookie(self):
        base = self.server.base
        for path in ("/api/status", "/api/rig", "/api/config", "/api/recordings", "/api/recordings/x"):
            status, body, _ = ttvision_client.rest(base, "GET", path)
            self.assertEqual(status, 401, path)
            self.assertEqual(body["error"]["code"], "unauthorized")
        status, _, _ = ttvision_client.rest(base, "GET", "/api/status", token="test-token")
        self.assertEqual(status, 200)
        status, _ = raw_request(self.server.port, "GET", "/ws", headers={
            "Upgrade": "websocket", "Connection": "Upgrade", "Sec-WebSocket-Version": "13",
            "Sec-WebSocket-Key": "dGhlIHNhbXBsZSBub25jZQ=="})
        self.assertEqual(status, 401)
        status, body, _ = ttvision_client.rest(base, "GET", "/api/session")
        self.assertEqual((status, body), (200, {"authenticated": False, "open_reads": False}))
        status, body, _ = ttvision_client.rest(base, "POST", "/api/session", {"token": "wrong"})
        self.assertEqual(status, 401)
        status, body, headers = ttvision_client.rest(base, "POST", "/api/session", {"token": "test-token"})
        self.assertEqual(status, 200)
        cookie = headers["Set-Cookie"]
        self.assertIn("HttpOnly", cookie)
        self.assertIn("SameSite=Strict", cookie)
        pair = cookie.split(";")[0]
        status, data = raw_request(self.server.port, "GET", "/api/status", headers={"Cookie": pair})
        self.assertEqual(status, 200)
        status, data = raw_request(self.server.port, "GET", "/api/session", headers={"Cookie": pair})
        self.assertEqual((status, json.loads(data)), (200, {"authenticated": True, "open_reads": False}))

        async def stream_with_cookie():
            async with websockets.connect(self.server.ws, extra_headers={"Cookie": pair}) as ws:
                from ttvision.v1 import envelope_pb2
                e = envelope_pb2.Envelope()
                e.ParseFromString(await asyncio.wait_for(ws.recv(), 5))
                return e.WhichOneof("payload")
        self.assertEqual(asyncio.run(stream_with_cookie()), "server_info")


if __name__ == "__main__":
    parser = argparse.ArgumentParser()
    parser.add_argument("--binary", required=True)
    parser.add_argument("--proto-python", required=True)
    parser.add_argument("--stream-seconds", type=float, default=8.0)
    ARGS, rest = parser.parse_known_args()
    unittest.main(argv=[sys.argv[0]] + rest, verbosity=2)
