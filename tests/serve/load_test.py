"""Load: `ttvision serve` on the simulated rig with 50 WebSocket clients reading the full stream
and one client that never reads.

ctest asserts only what holds on a busy two-core machine:
  - every message every reader got decodes as an Envelope;
  - a reader's seq gaps are only on the droppable topics (ball, prediction, racket, preview): every
    reader has every status and stroke message (never dropped, README "The live server") that
    any reader got while all were connected, and stroke ids have no hole;
  - the stalled client's messages are dropped (status messagesDropped > 0) while the server's
    RSS stays bounded (under 300 MiB over its rate without clients, and under 64 MiB of growth
    over the second half of the run);
  - the pipeline keeps running: its rate with the clients is at least 50 % of its rate without
    (a wide margin, to catch a stall, not to measure);
  - every client finishes and the status counts every client.
It prints the figures (rate without and with the clients and the change in %, RSS, messages per
client, drops) as JSON on stderr.

    python3 tests/serve/load_test.py --binary build/bin/ttvision --proto-python build/python

--figures (a quiet machine, not ctest): the default rig size (480x384), 50 readers and the
stalled client (the readers at niceness 10, so that their own Python work does not starve the
robot or the server), and a robot client (ball,prediction) in its own process; prints the rate
change in % and the robot's ball latency (receipt minus timestamp_ns, the end of exposure) p50/p99
without and with the readers. --storm adds the REST storm of liveness_test.py while the readers
run and prints the robot's latency during it:

    python3 tests/serve/load_test.py --binary build/bin/ttvision --proto-python build/python --figures --storm
"""

import argparse
import asyncio
import base64
import hashlib
import json
import multiprocessing
import os
import socket
import statistics
import sys
import time
import urllib.request

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from liveness_test import (RobotClient, TimedRest, ball_figures, crash_lines, print_summary, rig_config,  # noqa: E402
                           storm)
from server_process import ServerProcess  # noqa: E402

DROPPABLE = ("ball", "prediction", "racket", "image")  # Envelope payloads of ball, prediction, racket, preview
KEPT = ("status", "stroke", "calibration", "recording", "server_info")  # never dropped
# --figures: the readers run at this niceness, so that on a small machine their own Python work
# does not starve the robot client (its latency is the server's, not the test's) or the server.
READER_NICE = 10


def status(base):
    with urllib.request.urlopen(base + "/api/status", timeout=10) as r:
        return json.loads(r.read())


def sample_fps(server, seconds):
    """Frame sets processed per second over `seconds`, from the counters."""
    a = status(server.base)
    t0 = time.monotonic()
    rss = []
    while time.monotonic() - t0 < seconds:
        time.sleep(1.0)
        rss.append(server.rss_kib())
    b = status(server.base)
    dt = time.monotonic() - t0
    fps = (int(b["frameSetsProcessed"]) - int(a["frameSetsProcessed"])) / dt
    return fps, rss, b


def reader_process(url, clients, seconds, proto_python, out_queue, nice=0):
    """`clients` readers of the full stream in one process. Each keeps every frame it got and
    decodes them all once the readers are done (so that decoding does not take the machine from
    the pipeline while its rate is measured), keeping what the checks need: counts, seq gaps, the
    never-dropped messages (by content) and the span of publish times it saw."""
    if nice:
        os.nice(nice)
    sys.path.insert(0, proto_python)
    import websockets
    from ttvision.v1 import envelope_pb2

    async def one():
        frames, error = [], ""
        try:
            async with websockets.connect(url, max_size=16 << 20, ping_interval=None, open_timeout=30) as ws:
                end = time.monotonic() + seconds
                while time.monotonic() < end:
                    try:
                        frames.append(await asyncio.wait_for(ws.recv(), max(0.01, end - time.monotonic())))
                    except asyncio.TimeoutError:
                        break
        except Exception as e:
            error = "%s: %s" % (type(e).__name__, e)
        return frames, error

    def decode(frames, error):
        r = {"messages": len(frames), "bytes": sum(len(f) for f in frames), "undecodable": [], "gaps": 0,
             "gap_events": 0, "out_of_order": 0, "kinds": {}, "kept": [], "stroke_ids": [], "first_pub": None,
             "last_pub": None, "error": error}
        last_seq = None
        for frame in frames:
            e = envelope_pb2.Envelope()
            try:
                if not isinstance(frame, bytes):
                    raise ValueError("a text frame")
                e.ParseFromString(frame)
            except Exception as error:
                r["undecodable"].append(str(error)[:100])
                continue
            kind = e.WhichOneof("payload")
            r["kinds"][kind] = r["kinds"].get(kind, 0) + 1
            if last_seq is not None:
                if e.seq > last_seq + 1:
                    r["gaps"] += e.seq - last_seq - 1
                    r["gap_events"] += 1
                elif e.seq <= last_seq:
                    r["out_of_order"] += 1
            last_seq = e.seq
            if kind != "server_info":
                pub = e.publish_time_ns
                r["first_pub"] = pub if r["first_pub"] is None else min(r["first_pub"], pub)
                r["last_pub"] = pub if r["last_pub"] is None else max(r["last_pub"], pub)
            if kind in ("status", "stroke"):
                payload = getattr(e, kind).SerializeToString(deterministic=True)
                r["kept"].append((kind, e.publish_time_ns, hashlib.sha1(payload).hexdigest()[:16]))
            if kind == "stroke":
                r["stroke_ids"].append(e.stroke.stroke_id)
        return r

    async def all_clients():
        return await asyncio.gather(*[one() for _ in range(clients)])

    got = asyncio.run(all_clients())
    out_queue.put([decode(frames, error) for frames, error in got])


def stalled_client(port):
    """Completes the WebSocket handshake, then never reads."""
    s = socket.create_connection(("127.0.0.1", port))
    s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
    key = base64.b64encode(os.urandom(16)).decode()
    s.sendall(("GET /ws?topics=ball,prediction,racket,stroke,status,preview HTTP/1.1\r\nHost: 127.0.0.1\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
               "Sec-WebSocket-Key: %s\r\nSec-WebSocket-Version: 13\r\n\r\n" % key).encode())
    response = b""
    while b"\r\n\r\n" not in response:
        response += s.recv(1)
    assert b" 101 " in response, response
    return s


def check_readers(results, margin_ns=1_500_000_000):
    """Failures: undecodable messages; a status or stroke message one reader got while every reader
    was connected and another did not; holes in the stroke ids."""
    failures = []
    for i, r in enumerate(results):
        if r["error"]:
            failures.append("reader %d: %s" % (i, r["error"]))
        if r["undecodable"]:
            failures.append("reader %d: %d messages did not decode: %s" % (i, len(r["undecodable"]), r["undecodable"][:2]))
        ids = r["stroke_ids"]
        holes = [(a, b) for a, b in zip(ids, ids[1:]) if b > a + 1]
        if holes:
            failures.append("reader %d: stroke ids skip %s" % (i, holes[:5]))
    spans = [(r["first_pub"], r["last_pub"]) for r in results if r["first_pub"] is not None]
    if len(spans) < len(results):
        failures.append("%d readers got no stream message" % (len(results) - len(spans)))
        return failures, 0
    lo = max(a for a, _ in spans) + margin_ns
    hi = min(b for _, b in spans) - margin_ns
    common = set()
    for r in results:
        common |= {(k, h) for k, pub, h in r["kept"] if lo <= pub <= hi}
    for i, r in enumerate(results):
        have = {(k, h) for k, _, h in r["kept"]}
        missing = common - have
        if missing:
            failures.append("reader %d lacks %d of the %d status/stroke messages every reader should have: %s" % (
                i, len(missing), len(common), sorted(k for k, _ in missing)[:5]))
    return failures, len(common)


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--binary", required=True)
    parser.add_argument("--proto-python", required=True)
    parser.add_argument("--clients", type=int, default=50)
    parser.add_argument("--processes", type=int, default=5)
    parser.add_argument("--seconds", type=float, default=20.0, help="the readers' time (ctest mode)")
    parser.add_argument("--figures", action="store_true",
                        help="a quiet machine's figures: 480x384, the robot client's latency (not for ctest)")
    parser.add_argument("--storm", action="store_true", help="with --figures: also the REST storm of liveness_test.py")
    parser.add_argument("--window", type=float, default=10.0, help="--figures: seconds per measuring window")
    args = parser.parse_args()
    if args.storm and not args.figures:
        parser.error("--storm needs --figures")

    width, height = (480, 384) if args.figures else (320, 256)
    # Small per-topic queues so that the stalled client reaches its cap within the run.
    server = ServerProcess(args.binary, rig_config(width, height, 0, client_queue_bytes=262144))
    failures, notes = [], []
    robot = None
    figures = {"mode": "figures" if args.figures else "ctest", "image_size": "%dx%d" % (width, height)}
    try:
        time.sleep(2.0)  # warm up
        base_fps, base_rss, _ = sample_fps(server, args.window if args.figures else 5.0)
        windows = {}
        if args.figures:
            robot = RobotClient(server.ws, args.proto_python).start()
            time.sleep(1.0)
            t = time.monotonic()
            robot_fps, _, _ = sample_fps(server, args.window)
            windows["robot only"] = (t, time.monotonic())
            figures["fps_robot_only"] = round(robot_fps, 2)
            reader_seconds = 2.0 + 2 * args.window + (args.window + 2.0 if args.storm else 0.0) + 2.0
        else:
            reader_seconds = args.seconds
        stalled = stalled_client(server.port)
        out = multiprocessing.Queue()
        per = args.clients // args.processes
        workers = [multiprocessing.Process(target=reader_process,
                                           args=(server.ws, per, reader_seconds, args.proto_python, out,
                                                 READER_NICE if args.figures else 0))
                   for _ in range(args.processes)]
        for w in workers:
            w.start()
        time.sleep(2.0)  # all connected
        # Two windows, the better one counts: on two cores the readers' own start-up and bursts
        # can starve the pipeline for a few seconds.
        window = args.window if args.figures else (args.seconds - 4.0) / 2
        t = time.monotonic()
        fps_a, rss_a, _ = sample_fps(server, window)
        fps_b, rss_b, load_status = sample_fps(server, window)
        windows["50 readers"] = (t, time.monotonic())
        load_fps, load_rss = max(fps_a, fps_b), rss_a + rss_b
        if args.storm:
            rest = TimedRest(server.base, server.token)
            t = time.monotonic()
            a = status(server.base)
            storm(rest, args.window, rally_s=2.0, notes=notes, alive=lambda: server.process.poll() is None)
            b = status(server.base)
            windows["50 readers + REST storm"] = (t, time.monotonic())
            figures["fps_during_storm"] = round((int(b["frameSetsProcessed"]) - int(a["frameSetsProcessed"]))
                                                / (time.monotonic() - t), 2)
            figures["storm_rest_over_limit_or_unexpected"] = len(rest.failures)
            figures["storm_rest"] = rest.summary()
            for f in rest.failures[:10]:
                notes.append("storm: " + f)
        results = []
        for _ in workers:
            results.extend(out.get(timeout=120))
        for w in workers:
            w.join(30)
        after = status(server.base)
        stalled.close()
        counts = [r["messages"] for r in results]
        rates = [n / reader_seconds for n in counts]
        reader_failures, common = check_readers(results)
        figures.update({
            "clients": len(results),
            "fps_without_clients": round(base_fps, 2),
            "fps_with_clients": round(load_fps, 2),
            "fps_with_clients_windows": [round(fps_a, 2), round(fps_b, 2)],
            "fps_change_percent": round(100.0 * (load_fps - base_fps) / base_fps, 2) if base_fps else None,
            "rss_mib_without_clients": round(max(base_rss) / 1024, 1),
            "rss_mib_with_clients_max": round(max(load_rss) / 1024, 1),
            "rss_mib_samples": [round(r / 1024, 1) for r in load_rss],
            "messages_per_client_per_s_min": round(min(rates), 1) if rates else 0,
            "messages_per_client_per_s_median": round(statistics.median(rates), 1) if rates else 0,
            "mbytes_per_s_all_clients": round(sum(r["bytes"] for r in results) / reader_seconds / 1e6, 2),
            "reader_seq_gaps_total": sum(r["gaps"] for r in results),
            "readers_with_gaps": sum(1 for r in results if r["gaps"]),
            "reader_out_of_order": sum(r["out_of_order"] for r in results),
            "kept_messages_checked_per_reader": common,
            "messages_dropped_by_server": int(after["messagesDropped"]),
            "frame_sets_dropped": int(after["frameSetsDropped"]),
            "clients_reported": load_status["clients"],
        })
        if robot is not None:
            robot.stop()
            for name, (t0, t1) in windows.items():
                b = ball_figures(robot.records, t0, t1)
                figures["robot_ball_latency_ms " + name] = {k: b["ball_latency_ms"][k] for k in ("n", "p50", "p99", "max")}
                figures["robot_ball_gap_ms " + name] = {k: b["ball_gap_ms"][k] for k in ("p50", "p99", "max")}
            if robot.undecodable or robot.errors:
                failures.append("robot client: %s %s" % (robot.errors, robot.undecodable[:3]))
        print(json.dumps(figures, indent=1), file=sys.stderr)
        for note in notes:
            print("note: " + note, file=sys.stderr)
        if args.figures:
            print("==== figures (%s) ====" % figures["image_size"], file=sys.stderr)
            print("pipeline rate: %.1f fps without clients, %.1f with %d readers + 1 stalled: %+.1f %%" % (
                base_fps, load_fps, len(results), figures["fps_change_percent"]), file=sys.stderr)
            for name in windows:
                s = figures["robot_ball_latency_ms " + name]
                print("robot ball latency (end of exposure to receipt), %-24s p50 %s ms  p99 %s ms  (n %d)" % (
                    name + ":", s["p50"], s["p99"], s["n"]), file=sys.stderr)
            if args.storm:
                print_summary("REST during the storm", ball_figures(robot.records, *windows["50 readers + REST storm"]),
                              figures["storm_rest"])

        failures += reader_failures
        if load_fps < 0.5 * base_fps:
            failures.append("the pipeline nearly stopped: %.1f fps with clients, %.1f without" % (load_fps, base_fps))
        if len(results) != args.clients:
            failures.append("not every client finished (%d of %d)" % (len(results), args.clients))
        if int(after["messagesDropped"]) == 0:
            failures.append("the stalled client's stream messages were never dropped")
        # Bounded: the stalled client's queue holds at most client_queue_bytes per stream topic.
        if max(load_rss) > max(base_rss) + 300 * 1024:
            failures.append("memory grew by more than 300 MiB under load")
        tail = load_rss[len(load_rss) // 2:]
        if tail and max(tail) - min(tail) > 64 * 1024:
            failures.append("memory still growing in the second half of the run")
        if load_status["clients"] < args.clients + 1:
            failures.append("status does not count every client (%s)" % load_status["clients"])
        if server.process.poll() is not None:
            failures.append("the server exited with %s" % server.process.returncode)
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
        print("FAILED: " + "; ".join(failures), file=sys.stderr)
        sys.exit(1)
    print("ok", file=sys.stderr)


if __name__ == "__main__":
    main()
