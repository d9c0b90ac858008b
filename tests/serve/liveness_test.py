"""Liveness: `ttvision serve` on the simulated rig (rally, 320x256, 150 fps) keeps streaming the
ball to a robot while a REST client storms every slow endpoint for 20 s: calibration sessions
started, captured, cancelled, applied too early and rolled back; recordings started and stopped;
live config patches of the detector threshold and the hitting plane; every read endpoint.

Checks (only properties that hold on a busy two-core machine, no rates):
  - every REST call answers within 250 ms with the expected status;
  - the largest gap between consecutive ball messages of one track (non-zero track_id, the
    earlier message not track_ended) is under 100 ms, at the robot's receipt;
  - no message carries a track_id after that track's track_ended message;
  - a live config patch (detector threshold, hitting plane) does not end the ball track alive
    then (a track ends at a patch by chance, as at the control moments between the patches; a
    restart would end it at nearly every one);
  - with no seq gap, every track that ended before the run did has a track_ended message;
  - the robot saw tracks (>= 5) and ball messages (>= 500); every message decodes as an Envelope;
  - the server is alive, its stderr has no crash, and SIGTERM ends it with 0.
Prints p50/p99/max of the ball gap, of the ball latency (receipt minus timestamp_ns) and of the
REST latency per route.

    python3 tests/serve/liveness_test.py --binary build/bin/ttvision --proto-python build/python

Also a library for tests/serve/load_test.py: rig_config(), RobotClient, TimedRest, storm(),
ball_figures(), spread().
"""

import argparse
import asyncio
import collections
import http.client
import json
import math
import multiprocessing
import os
import sys
import threading
import time
import urllib.parse

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
from server_process import CALIBRATION_CONFIG, ServerProcess  # noqa: E402

REST_LIMIT_S = 0.25
BALL_GAP_LIMIT_S = 0.100
CRASH_WORDS = ("Check failed", "terminate called", "Segmentation fault", "Assertion", "AddressSanitizer", "runtime error:",
               "std::bad_alloc", "Aborted", "core dumped", "stack smashing", "double free", "FATAL", "fatal:")


def rig_config(width=320, height=256, frame_rate=150, client_queue_bytes=None, log_level="warning"):
    """The calibration tests' config (a session can start on the simulated rig, the calibration
    file in the server's own folder) at another size and rate."""
    text = CALIBRATION_CONFIG
    for old, new in (("log_level: info", "log_level: %s" % log_level),
                     ("image_width: 960", "image_width: %d" % width),
                     ("image_height: 768", "image_height: %d" % height),
                     ("frame_rate: 50", "frame_rate: %d" % frame_rate)):
        assert old in text, "server_process.CALIBRATION_CONFIG changed: no %r" % old
        text = text.replace(old, new)
    if client_queue_bytes:
        text = text.replace("  token: test-token\n", "  token: test-token\n  client_queue_bytes: %d\n" % client_queue_bytes)
    return text


def spread(values, scale=1.0, digits=1):
    """{"n", "p50", "p99", "max"} of values (nearest rank), each times `scale`."""
    if not values:
        return {"n": 0, "p50": None, "p99": None, "max": None}
    v = sorted(values)

    def rank(q):
        return v[min(len(v) - 1, max(0, math.ceil(q * len(v)) - 1))]
    return {"n": len(v), "p50": round(rank(0.50) * scale, digits), "p99": round(rank(0.99) * scale, digits),
            "max": round(v[-1] * scale, digits)}


def crash_lines(server):
    return [line.rstrip() for line in server.errors if any(w in line for w in CRASH_WORDS)]


# --- the robot: a WebSocket client of ball,prediction in its own process -------------------------

# One record per message: (receipt monotonic s, receipt realtime ns, seq, kind, track_id, track_ended,
# measured, timestamp_ns). Kind None: decoded, but no payload this code knows.
def _robot_main(url, proto_python, conn, ready, stop):
    sys.path.insert(0, proto_python)
    import websockets
    from ttvision.v1 import envelope_pb2

    records, undecodable, errors = [], [], []

    async def run():
        async with websockets.connect(url, max_size=16 << 20, ping_interval=None, open_timeout=30) as ws:
            ready.set()
            while not stop.is_set():
                try:
                    frame = await asyncio.wait_for(ws.recv(), 0.2)
                except asyncio.TimeoutError:
                    continue
                mono, real = time.monotonic(), time.time_ns()
                if not isinstance(frame, bytes):
                    undecodable.append("text frame %r" % frame[:80])
                    continue
                e = envelope_pb2.Envelope()
                try:
                    e.ParseFromString(frame)
                except Exception as error:  # DecodeError and friends
                    undecodable.append("%s (%d bytes)" % (error, len(frame)))
                    continue
                kind = e.WhichOneof("payload")
                if kind == "ball":
                    b = e.ball
                    records.append((mono, real, e.seq, kind, b.track_id, b.track_ended, b.measured, b.timestamp_ns))
                else:
                    ts = getattr(e, kind).timestamp_ns if kind == "prediction" else 0
                    records.append((mono, real, e.seq, kind, 0, False, False, ts))

    try:
        asyncio.run(run())
    except Exception as error:
        errors.append("%s: %s" % (type(error).__name__, error))
    ready.set()
    conn.send((records, undecodable, errors))
    conn.close()


class RobotClient:
    """A robot controller's connection (ws?topics=ball,prediction) in its own process, so that the
    test's own work never delays its reads; records every message's receipt time."""

    def __init__(self, ws_url, proto_python, topics=("ball", "prediction")):
        self.url = ws_url + "?topics=" + ",".join(topics)
        self._parent, child = multiprocessing.Pipe(duplex=False)
        self._ready, self._stop = multiprocessing.Event(), multiprocessing.Event()
        self._process = multiprocessing.Process(target=_robot_main, daemon=True,
                                                args=(self.url, proto_python, child, self._ready, self._stop))
        self.records, self.undecodable, self.errors = [], [], []

    def start(self, timeout=30):
        self._process.start()
        if not self._ready.wait(timeout):
            raise RuntimeError("the robot client did not connect in %d s" % timeout)
        return self

    def stop(self, timeout=60):
        self._stop.set()
        if self._parent.poll(timeout):
            self.records, self.undecodable, self.errors = self._parent.recv()
        else:
            self.errors = ["the robot client sent nothing back in %d s" % timeout]
        self._process.join(10)
        if self._process.is_alive():
            self._process.kill()
        return self


def tracks_ended_at(records, moments, before_s=0.05, after_s=0.02):
    """For each (start, end) moment with a ball track alive just before it: whether that track
    ended (track_ended) within `after_s` of the end. Returns (alive, ended)."""
    balls = [r for r in records if r[3] == "ball" and r[4] != 0]
    alive = ended = 0
    for t0, t1 in moments:
        before = [r for r in balls if t0 - before_s <= r[0] <= t0]
        if not before or before[-1][5]:
            continue
        track = before[-1][4]
        alive += 1
        if any(r[4] == track and r[5] and t0 <= r[0] <= t1 + after_s for r in balls):
            ended += 1
    return alive, ended


def ball_figures(records, t0=None, t1=None):
    """The ball stream as a robot sees it, over receipt times [t0, t1] (monotonic; None: all)."""
    recs = [r for r in records if (t0 is None or r[0] >= t0) and (t1 is None or r[0] <= t1)]
    balls = [r for r in recs if r[3] == "ball"]
    kinds = collections.Counter(r[3] for r in recs)
    seq_gaps = 0
    for a, b in zip(recs, recs[1:]):
        if b[2] > a[2] + 1:
            seq_gaps += b[2] - a[2] - 1
    gaps, latency = [], []
    worst = None
    last = {}          # track_id -> its last record
    ended = {}         # track_id -> receipt time of its track_ended message
    after_end = []     # (track_id, seconds after its end)
    for r in balls:
        mono, real, _, _, track, track_ended, _, stamp = r
        latency.append((real - stamp) * 1e-9)
        if track == 0:
            continue
        if track in ended:
            after_end.append((track, round(mono - ended[track], 3)))
        prev = last.get(track)
        if prev is not None and not prev[5]:
            gap = mono - prev[0]
            gaps.append(gap)
            if worst is None or gap > worst[0]:
                worst = (gap, track, prev[2], r[2])
        last[track] = r
        if track_ended:
            ended.setdefault(track, mono)
    end_time = balls[-1][0] if balls else 0.0
    # Tracks that stopped well before the end without a track_ended message.
    unended = sorted(t for t, r in last.items() if not r[5] and r[0] < end_time - 0.3)
    return {
        "messages": len(recs),
        "kinds": dict(kinds),
        "ball_messages": len(balls),
        "measured_share": round(sum(1 for r in balls if r[6]) / len(balls), 3) if balls else 0.0,
        "tracks": len(last),
        "tracks_ended": len(ended),
        "tracks_without_track_ended": unended,
        "messages_after_track_ended": after_end[:20],
        "seq_gaps": seq_gaps,
        "ball_gap_ms": spread(gaps, 1e3),
        "worst_gap": None if worst is None else {"ms": round(worst[0] * 1e3, 1), "track_id": worst[1],
                                                 "seq": [worst[2], worst[3]]},
        "ball_latency_ms": spread(latency, 1e3),
    }


# --- REST, timed ---------------------------------------------------------------------------------

class TimedRest:
    """REST calls that record each call's latency per route and every call that took longer than
    `limit_s` or answered an unexpected status (a new connection per call, as a robot would)."""

    def __init__(self, base, token, limit_s=REST_LIMIT_S):
        u = urllib.parse.urlparse(base)
        self.host, self.port, self.token, self.limit_s = u.hostname, u.port, token, limit_s
        self.samples = collections.defaultdict(list)
        self.statuses = collections.defaultdict(collections.Counter)
        self.failures = []
        self.patches = []  # (monotonic start, end) of each live config patch the storm sent
        self.controls = []  # the same for the GET /api/status calls between them
        self.lock = threading.Lock()

    def call(self, method, path, body=None, expect=(200,), route=None, auth=True):
        route = "%s %s" % (method, route or path)
        headers = {}
        data = None
        if body is not None:
            data = json.dumps(body).encode()
            headers["Content-Type"] = "application/json"
        if auth and self.token:
            headers["Authorization"] = "Bearer " + self.token
        t0 = time.monotonic()
        conn = http.client.HTTPConnection(self.host, self.port, timeout=10)
        try:
            conn.request(method, path, body=data, headers=headers)
            response = conn.getresponse()
            payload = response.read()
            status = response.status
        except (OSError, http.client.HTTPException) as error:
            status, payload = None, ("%s: %s" % (type(error).__name__, error)).encode()
        finally:
            conn.close()
        elapsed = time.monotonic() - t0
        try:
            reply = json.loads(payload) if payload[:1] in (b"{", b"[") else payload
        except ValueError:
            reply = payload
        with self.lock:
            self.samples[route].append(elapsed)
            self.statuses[route][status] += 1
            if status not in expect:
                self.failures.append("%s %s -> %s (expected %s): %s" % (method, path, status, "/".join(map(str, expect)),
                                                                       str(reply)[:300]))
            if elapsed > self.limit_s:
                self.failures.append("%s %s took %.0f ms (limit %.0f ms), status %s" % (
                    method, path, elapsed * 1e3, self.limit_s * 1e3, status))
        return status, reply

    def summary(self):
        out = {}
        for route in sorted(self.samples):
            s = spread(self.samples[route], 1e3)
            s["status"] = {str(k): v for k, v in sorted(self.statuses[route].items(), key=lambda kv: str(kv[0]))}
            out[route] = s
        return out


READ_PATHS = ("/healthz", "/api/status", "/api/rig", "/api/config", "/api/calibration", "/api/recordings",
              "/api/session", "/api/openapi.json")


def storm(rest, seconds, rally_s=3.0, notes=None, capture_wait_s=6.0, alive=None):
    """The REST storm: cycles of calibration start / capture / cancel, start / apply (409) /
    rollback / cancel, every read endpoint, and a recording (images none, once preview) that
    runs through `rally_s` of rally (the scene is the rally again between calibration sessions)
    before it is stopped, with a live config patch of the detector threshold and one of the
    hitting plane at a third and two thirds of the rally. `notes`
    (a list) gets what is worth printing but not a failure; `alive` (a callable) ends the storm
    when the server is gone."""
    notes = notes if notes is not None else []
    end = time.monotonic() + seconds
    cycle = 0
    stopping = None  # a recording whose stop answered 202
    scores = (0.11, 0.12, 0.13)
    while time.monotonic() < end:
        if alive is not None and not alive():
            rest.failures.append("the server died during storm cycle %d" % cycle)
            break
        cycle += 1
        # Calibration: start, capture (202 at once), cancel.
        status, p = rest.call("POST", "/api/calibration", {"mode": "intrinsics"}, expect=(201,))
        sid = p.get("id") if status == 201 and isinstance(p, dict) else None
        if sid:
            status, c = rest.call("POST", "/api/calibration/%s/capture" % sid, expect=(202,),
                                  route="/api/calibration/{id}/capture")
            capture_id = c.get("capture_id", c.get("captureId")) if isinstance(c, dict) else None
            if status == 202 and capture_id is None:
                rest.failures.append("POST /api/calibration/%s/capture: 202 without capture_id: %s" % (sid, str(c)[:200]))
            if cycle == 1 and status == 202 and capture_id is not None:
                # Once: the capture's result shows in the session's progress, while the rest answers.
                deadline = time.monotonic() + capture_wait_s
                result = None
                while time.monotonic() < deadline:
                    _, g = rest.call("GET", "/api/calibration/%s" % sid, route="/api/calibration/{id}")
                    last = g.get("lastCapture") if isinstance(g, dict) else None
                    if last and last.get("captureId") == capture_id and last.get("done"):
                        result = last
                        break
                    rest.call("GET", "/api/status")
                    time.sleep(0.1)
                notes.append("capture %s: %s" % (capture_id, json.dumps(result) if result else
                                                 "no lastCapture done in %.0f s" % capture_wait_s))
            rest.call("GET", "/api/calibration/%s" % sid, route="/api/calibration/{id}")
            rest.call("DELETE", "/api/calibration/%s" % sid, expect=(200,), route="/api/calibration/{id}")
        status, p = rest.call("POST", "/api/calibration", {"mode": "intrinsics"}, expect=(201,))
        sid = p.get("id") if status == 201 and isinstance(p, dict) else None
        if sid:
            rest.call("POST", "/api/calibration/%s/apply" % sid, expect=(409,), route="/api/calibration/{id}/apply")
            rest.call("POST", "/api/calibration/rollback", expect=(200, 409))
            rest.call("DELETE", "/api/calibration/%s" % sid, expect=(200,), route="/api/calibration/{id}")
        # Every read.
        for path in READ_PATHS:
            rest.call("GET", path)
        if sid:
            rest.call("GET", "/api/calibration/%s" % sid, route="/api/calibration/{id}")
        # A recording through the rally.
        if stopping is not None:
            wait_stopped(rest, stopping, notes)
            stopping = None
        images = "preview" if cycle == 2 else "none"
        status, r = rest.call("POST", "/api/recordings", {"images": images}, expect=(201,),
                              route="/api/recordings (%s)" % images)
        rid = r.get("id") if status == 201 and isinstance(r, dict) else None
        # The rally plays; every 0.25 s a live config patch (detector threshold or hitting plane,
        # in turn: the tracks must live through them) or a GET /api/status (the control moments
        # the patches' effect on the tracks is compared with).
        rally_end = min(end, time.monotonic() + rally_s)
        tick = 0
        while time.monotonic() < rally_end:
            time.sleep(min(0.125, max(0.0, rally_end - time.monotonic())))
            tick += 1
            t0 = time.monotonic()
            if tick % 2:
                rest.call("GET", "/api/status")
                rest.controls.append((t0, time.monotonic()))
            elif tick % 4 == 2:
                rest.call("PATCH", "/api/config", {"ball": {"detector": {"min_score": scores[(tick // 4) % len(scores)]}}},
                          route="/api/config (ball.detector.min_score)")
                rest.patches.append((t0, time.monotonic()))
            else:
                rest.call("PATCH", "/api/config", {"ball": {"tracker": {"forecast": {"hitting_plane_x": 1.4 + 0.1 * ((tick // 4) % 2)}}}},
                          route="/api/config (hitting_plane_x)")
                rest.patches.append((t0, time.monotonic()))
        if rid:
            status, r = rest.call("POST", "/api/recordings/%s/stop" % rid, expect=(200, 202),
                                  route="/api/recordings/{id}/stop")
            state = r.get("state") if isinstance(r, dict) else None
            if status == 202:
                if state != "RECORDING_STATE_STOPPING":
                    rest.failures.append("stop %s: 202 with state %s" % (rid, state))
                stopping = rid
            elif status == 200 and state not in ("RECORDING_STATE_STOPPED",):
                rest.failures.append("stop %s: 200 with state %s" % (rid, state))
            notes.append("recording %s (%s) stop: %s %s" % (rid, images, status, state))
    if stopping is not None:
        wait_stopped(rest, stopping, notes)
    return cycle


def wait_stopped(rest, rid, notes, timeout=10.0):
    """A stop that answered 202: GET /api/recordings shows it stopped within `timeout`."""
    deadline = time.monotonic() + timeout
    state = None
    while time.monotonic() < deadline:
        _, listing = rest.call("GET", "/api/recordings")
        for r in (listing.get("recordings", []) if isinstance(listing, dict) else []):
            if r.get("id") == rid:
                state = r.get("state")
        if state not in (None, "RECORDING_STATE_RECORDING", "RECORDING_STATE_STOPPING"):
            notes.append("recording %s: %s after its 202" % (rid, state))
            return state
        time.sleep(0.1)
    rest.failures.append("recording %s still %s %.0f s after its stop answered 202" % (rid, state, timeout))
    return state


def print_summary(title, ball, rest_summary, file=sys.stderr):
    print("==== %s ====" % title, file=file)
    print("robot: %d messages %s, %d ball messages over %d tracks (%d ended with track_ended), measured %.0f %%, "
          "%d seq gaps" % (ball["messages"], ball["kinds"], ball["ball_messages"], ball["tracks"],
                           ball["tracks_ended"], 100 * ball["measured_share"], ball["seq_gaps"]), file=file)
    for name, key in (("ball gap within a track", "ball_gap_ms"), ("ball latency (receipt - timestamp_ns)", "ball_latency_ms")):
        s = ball[key]
        print("  %-40s p50 %7s ms  p99 %7s ms  max %7s ms  (n %d)" % (name, s["p50"], s["p99"], s["max"], s["n"]),
              file=file)
    if ball["worst_gap"]:
        print("  worst gap: %s" % json.dumps(ball["worst_gap"]), file=file)
    if rest_summary:
        print("REST latency per route (ms):", file=file)
        for route, s in rest_summary.items():
            print("  %-52s n %4d  p50 %6s  p99 %6s  max %6s  status %s" % (
                route, s["n"], s["p50"], s["p99"], s["max"], s["status"]), file=file)


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--binary", required=True)
    parser.add_argument("--proto-python", required=True)
    parser.add_argument("--seconds", type=float, default=20.0, help="length of the REST storm")
    parser.add_argument("--rally-seconds", type=float, default=3.0, help="rally between calibration starts")
    parser.add_argument("--no-timing", action="store_true",
                        help="a sanitizer build (scripts/tsan.sh), several times slower: check what happens, "
                             "not gaps, answer times or message counts")
    args = parser.parse_args()
    global BALL_GAP_LIMIT_S
    if args.no_timing:
        BALL_GAP_LIMIT_S = float("inf")
    sys.path.insert(0, args.proto_python)
    from ttvision.v1 import ball_pb2
    failures = []
    if "track_ended" not in ball_pb2.BallState.DESCRIPTOR.fields_by_name:
        print("FAILED: %s has no BallState.track_ended (generated from an old proto)" % args.proto_python,
              file=sys.stderr)
        sys.exit(1)

    server = ServerProcess(args.binary, rig_config())
    robot = None
    try:
        robot = RobotClient(server.ws, args.proto_python).start()
        time.sleep(3.0)  # the rally under way
        rest = TimedRest(server.base, server.token, limit_s=float("inf") if args.no_timing else REST_LIMIT_S)
        notes = []
        t0 = time.monotonic()
        cycles = storm(rest, args.seconds, args.rally_seconds, notes, alive=lambda: server.process.poll() is None)
        storm_s = time.monotonic() - t0
        time.sleep(1.0)
        robot.stop()
        ball = ball_figures(robot.records)
        patched_alive, patched_ended = tracks_ended_at(robot.records, rest.patches)
        control_alive, control_ended = tracks_ended_at(robot.records, rest.controls)
        alive = server.process.poll() is None
        for note in notes:
            print("note: " + note, file=sys.stderr)
        print_summary("liveness: %d storm cycles over %.1f s" % (cycles, storm_s), ball, rest.summary())
        print("tracks at live config patches: %d patches, a ball track alive at %d, %d of those ended within 20 ms "
              "of the answer; at the GET /api/status between them (control): %d alive, %d ended" % (
                  len(rest.patches), patched_alive, patched_ended, control_alive, control_ended), file=sys.stderr)
        failures += rest.failures
        # A patch of a detector threshold or the hitting plane keeps the tracks: a track ends at a
        # patch only by chance, as often as at the control moments; a restart ends it at nearly every one.
        if patched_alive >= 8 and patched_ended >= 0.8 * patched_alive and \
                control_ended <= 0.4 * max(1, control_alive):
            failures.append("ball tracks ended at %d of the %d live config patches sent while one was alive "
                            "(at %d of %d control moments): a patch must not restart tracks" % (
                                patched_ended, patched_alive, control_ended, control_alive))
        if robot.errors:
            failures.append("robot client: " + "; ".join(robot.errors))
        if robot.undecodable:
            failures.append("%d messages did not decode as Envelope: %s" % (len(robot.undecodable), robot.undecodable[:3]))
        unknown = {k: n for k, n in ball["kinds"].items() if k not in ("ball", "prediction", "server_info")}
        if unknown:
            failures.append("messages outside ball,prediction: %s" % unknown)
        if ball["ball_gap_ms"]["max"] is not None and ball["ball_gap_ms"]["max"] >= BALL_GAP_LIMIT_S * 1e3:
            failures.append("ball gap within a track %.1f ms >= %.0f ms: %s" % (
                ball["ball_gap_ms"]["max"], BALL_GAP_LIMIT_S * 1e3, json.dumps(ball["worst_gap"])))
        if ball["tracks"] < (1 if args.no_timing else 5):
            failures.append("only %d tracks seen" % ball["tracks"])
        if ball["ball_messages"] < (1 if args.no_timing else 500):
            failures.append("only %d ball messages" % ball["ball_messages"])
        if ball["messages_after_track_ended"]:
            failures.append("ball messages after their track's track_ended (track, s after): %s"
                            % ball["messages_after_track_ended"])
        if ball["tracks_without_track_ended"]:
            text = "tracks that ended without a track_ended message: %s" % ball["tracks_without_track_ended"]
            if ball["seq_gaps"] == 0:
                failures.append(text)
            else:
                print("note: %s (the robot lost %d messages: not checked)" % (text, ball["seq_gaps"]), file=sys.stderr)
        if not alive:
            failures.append("the server exited during the storm with %s" % server.process.returncode)
        crashes = crash_lines(server)
        if crashes:
            failures.append("server stderr: %s" % crashes[:5])
    finally:
        if robot is not None and robot._process.is_alive():
            robot.stop(10)
        code = server.stop()
        if code != 0:
            failures.insert(0, "serve exited with %s: %s" % (code, "".join(line[:300] for line in server.errors[-20:]).strip()))
    if failures:
        print("FAILED:\n  " + "\n  ".join(failures[:40]) + ("\n  ... %d more" % (len(failures) - 40) if len(failures) > 40 else ""),
              file=sys.stderr)
        sys.exit(1)
    print("ok", file=sys.stderr)


if __name__ == "__main__":
    main()
