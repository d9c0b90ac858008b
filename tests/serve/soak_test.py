"""The soak: `ttvision serve` at the default rig (config/ttvision.yaml: the simulated corners4 rig,
480x384 at 150 Hz, ball, racket and strokes) for an hour while 20 WebSocket readers (default
topics) stay connected, a recording is started and stopped every minute, a calibration session
runs every 10 minutes (collect, solve, apply), and a camera goes dark for 15 s every 5 minutes
(POST /api/sim/outage, a fault drill of the simulated rig).

Checks at the end:
  - the server never stopped serving (/api/status answered every sample) and ends with 0 on
    SIGTERM, with no crash in its stderr;
  - RSS stays within +-5 % of its value at the 5-minute mark (--rss-after-s, --rss-tolerance);
  - no control message lost: every reader saw every recording stop (its RECORDING_STATE_STOPPED
    message), every calibration session's end (APPLIED), and the same strokes as every other
    reader; every stroke in a recording reached every reader; no reader disconnected;
  - every recording is read whole by @mcap/core (tests/mcap/read_mcap.mjs: both readers, CRCs,
    every message decoded), then deleted over REST;
  - every outage shows the camera DISCONNECTED in status and the camera streams again after it.

Writes DIR/soak.json (every figure and sample) and DIR/soak_rss.png (RSS and frame rate over
time, with the events marked).

    python3 tests/serve/soak_test.py --binary build/bin/ttvision --proto-python build/python \\
        --minutes 60 --out soak/

A short run (ctest serve_soak_short_e2e) uses shorter intervals: --minutes 2 --record-every-s 20
--calibrate-every-s 30 --outage-every-s 30 --outage-s 5 --rss-tolerance 0 (RSS not checked).
"""

import argparse
import asyncio
import json
import multiprocessing
import os
import subprocess
import sys
import threading
import time
import urllib.error
import urllib.request

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.abspath(os.path.join(HERE, "..", ".."))
sys.path.insert(0, HERE)
from liveness_test import crash_lines  # noqa: E402
from server_process import ServerProcess  # noqa: E402

CONTROL = ("stroke", "recording", "calibration")
# A camera whose outage ended must stream again within this (a status poll or two, a busy machine).
OUTAGE_RECOVERY_S = 10.0


# --- readers: WebSocket clients of the default topics, several per process ----------------------

def _readers_main(url, count, proto_python, conn, ready, stop):
    sys.path.insert(0, proto_python)
    import websockets
    from ttvision.v1 import envelope_pb2

    fields = envelope_pb2.Envelope.DESCRIPTOR.fields_by_name
    recording_states = {v.number: v.name for v in fields["recording"].message_type.fields_by_name["state"].enum_type.values}
    calibration_states = {v.number: v.name for v in fields["calibration"].message_type.fields_by_name["state"].enum_type.values}
    results = [{"messages": 0, "kinds": {}, "strokes": [], "recordings": [], "calibrations": [],
                "seq_gaps": 0, "disconnects": 0, "errors": [], "disconnected_at": [],
                "longest_gap_s": 0.0} for _ in range(count)]
    connected = [False] * count

    async def one(i):
        r = results[i]
        last_seq = None
        while not stop.is_set():
            try:
                async with websockets.connect(url, max_size=16 << 20, ping_interval=None, open_timeout=30) as ws:
                    connected[i] = True
                    if all(connected):
                        ready.set()
                    last_at = time.monotonic()
                    while not stop.is_set():
                        try:
                            frame = await asyncio.wait_for(ws.recv(), 0.5)
                        except asyncio.TimeoutError:
                            continue
                        now = time.monotonic()
                        r["longest_gap_s"] = max(r["longest_gap_s"], now - last_at)
                        last_at = now
                        e = envelope_pb2.Envelope()
                        e.ParseFromString(frame)
                        r["messages"] += 1
                        kind = e.WhichOneof("payload")
                        r["kinds"][kind] = r["kinds"].get(kind, 0) + 1
                        if last_seq is not None and e.seq > last_seq + 1:
                            r["seq_gaps"] += e.seq - last_seq - 1
                        last_seq = e.seq
                        if kind == "stroke":
                            r["strokes"].append((e.stroke.stroke_id, e.stroke.timestamp_ns))
                        elif kind == "recording":
                            r["recordings"].append((e.recording.id, recording_states[e.recording.state]))
                        elif kind == "calibration":
                            r["calibrations"].append((e.calibration.id, calibration_states[e.calibration.state]))
            except Exception as error:  # a lost connection is a finding: count it, reconnect
                if not stop.is_set():
                    r["disconnects"] += 1
                    r["disconnected_at"].append(time.time())  # wall clock: main() makes it relative
                    r["errors"].append("%s: %s" % (type(error).__name__, str(error)[:200]))
                    last_seq = None
                    await asyncio.sleep(1.0)

    async def run():
        await asyncio.gather(*(one(i) for i in range(count)))

    try:
        asyncio.run(run())
    except Exception as error:
        results[0]["errors"].append("%s: %s" % (type(error).__name__, error))
    ready.set()
    conn.send(results)
    conn.close()


class Readers:
    def __init__(self, ws_url, count, proto_python):
        self._parent, child = multiprocessing.Pipe(duplex=False)
        self._ready, self._stop = multiprocessing.Event(), multiprocessing.Event()
        self._process = multiprocessing.Process(target=_readers_main, daemon=True,
                                                args=(ws_url, count, proto_python, child, self._ready, self._stop))
        self.results = []

    def start(self, timeout=60):
        self._process.start()
        if not self._ready.wait(timeout):
            raise RuntimeError("the readers did not connect in %d s" % timeout)
        return self

    def stop(self, timeout=120):
        self._stop.set()
        self.results = self._parent.recv() if self._parent.poll(timeout) else []
        self._process.join(10)
        if self._process.is_alive():
            self._process.kill()
        return self.results


# --- REST --------------------------------------------------------------------------------------

class Api:
    def __init__(self, base, token):
        self.base, self.token = base, token

    def call(self, method, path, body=None, timeout=60):
        data = None if body is None else json.dumps(body).encode()
        request = urllib.request.Request(self.base + path, data=data, method=method)
        request.add_header("Authorization", "Bearer " + self.token)
        if data is not None:
            request.add_header("Content-Type", "application/json")
        try:
            with urllib.request.urlopen(request, timeout=timeout) as r:
                text = r.read()
                return r.status, (json.loads(text) if text else {})
        except urllib.error.HTTPError as error:
            text = error.read()
            try:
                return error.code, json.loads(text)
            except ValueError:
                return error.code, {"raw": text[:200].decode(errors="replace")}


def soak_config():
    """config/ttvision.yaml (the default rig) with the server on loopback, its files in the
    server's folder (@DIR@) and a calibration session small enough for 10 minutes."""
    import yaml
    with open(os.path.join(ROOT, "config", "ttvision.yaml")) as f:
        config = yaml.safe_load(f)
    config["log_level"] = "warning"
    server = config.setdefault("server", {})
    server.update({"host": "127.0.0.1", "token": "soak-token", "recordings_dir": "@DIR@/recordings",
                   "web_root": "@DIR@/web"})
    calibration = config.setdefault("calibration", {})
    calibration.update({"file": "@DIR@/calibration/rig.yaml", "intrinsics_views": 6,
                        "intrinsics_coverage": 0.3, "extrinsics_views": 6, "table_views": 1})
    # The model paths are relative to the config file, which moves to the server's folder.
    for key in ("model_path", "gate_path"):
        value = config.get("stroke", {}).get(key)
        if value and not os.path.isabs(value):
            config["stroke"][key] = os.path.join(ROOT, "config", value)
    return yaml.safe_dump(config)


def calibrate(api, deadline_s):
    """One full session: collect (automatic views), solve, apply. Returns (id, final state, detail)."""
    status, p = api.call("POST", "/api/calibration", {"mode": "full"})
    if status != 201:
        return None, "not started", "%s %s" % (status, p)
    sid = p["id"]
    end = time.monotonic() + deadline_s
    while time.monotonic() < end:
        _, p = api.call("GET", "/api/calibration/" + sid)
        if p.get("step") == "done" or p.get("state") != "CALIBRATION_STATE_COLLECTING":
            break
        time.sleep(1.0)
    if p.get("state") == "CALIBRATION_STATE_COLLECTING":
        api.call("POST", "/api/calibration/%s/solve" % sid)
    while p.get("state") in ("CALIBRATION_STATE_COLLECTING", "CALIBRATION_STATE_SOLVING") and time.monotonic() < end:
        time.sleep(0.5)
        _, p = api.call("GET", "/api/calibration/" + sid)
    if p.get("state") != "CALIBRATION_STATE_SOLVED":
        api.call("DELETE", "/api/calibration/" + sid)
        return sid, p.get("state"), p.get("message", "")
    status, a = api.call("POST", "/api/calibration/%s/apply" % sid)
    _, p = api.call("GET", "/api/calibration/" + sid)
    return sid, p.get("state"), "rms %.3f px, apply %s" % (float(p.get("rmsPx", 0)), status)


def read_mcap(path):
    r = subprocess.run(["node", os.path.join(ROOT, "tests", "mcap", "read_mcap.mjs"), path],
                       capture_output=True, text=True, timeout=600)
    if r.returncode != 0:
        return None, r.stderr.strip()[-400:]
    return json.loads(r.stdout), ""


def plot(figures, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    samples = figures["samples"]
    t = [s["t_s"] / 60 for s in samples]
    fig, (a, b) = plt.subplots(2, 1, figsize=(10, 6), sharex=True)
    a.plot(t, [s["rss_mib"] for s in samples], color="tab:blue")
    ref = figures["rss"].get("reference_mib")
    if ref:
        tol = figures["rss"]["tolerance"]
        a.axhspan(ref * (1 - tol), ref * (1 + tol), color="tab:green", alpha=0.12, label="+-%d %% of the %g-min value" % (
            round(tol * 100), figures["rss"]["after_s"] / 60))
        a.legend(loc="lower right")
    a.set_ylabel("RSS, MiB")
    a.set_title("ttvision serve soak: default rig, %d readers, %.0f min" % (figures["readers"], figures["minutes"]))
    b.plot(t, [s["fps"] for s in samples], color="tab:orange")
    b.set_ylabel("frame sets / s")
    b.set_xlabel("minutes")
    for kind, colour in (("outage", "tab:red"), ("calibration", "tab:purple")):
        for e in figures["events"]:
            if e["kind"] == kind:
                for ax in (a, b):
                    ax.axvline(e["t_s"] / 60, color=colour, alpha=0.35, lw=1)
    b.text(0.01, 0.05, "red: camera outages, purple: calibration sessions", transform=b.transAxes, fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=100)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--binary", required=True)
    parser.add_argument("--proto-python", required=True)
    parser.add_argument("--out", default="soak")
    parser.add_argument("--minutes", type=float, default=60.0)
    parser.add_argument("--readers", type=int, default=20)
    parser.add_argument("--record-every-s", type=float, default=60.0)
    parser.add_argument("--calibrate-every-s", type=float, default=600.0)
    parser.add_argument("--outage-every-s", type=float, default=300.0)
    parser.add_argument("--outage-s", type=float, default=15.0)
    parser.add_argument("--sample-every-s", type=float, default=10.0)
    parser.add_argument("--rss-after-s", type=float, default=300.0)
    parser.add_argument("--rss-tolerance", type=float, default=0.05, help="0: not checked")
    args = parser.parse_args()
    os.makedirs(args.out, exist_ok=True)
    server = ServerProcess(args.binary, soak_config(), token="soak-token")
    api = Api(server.base, "soak-token")
    _, rig = api.call("GET", "/api/rig")
    cameras = [c["name"] for c in rig["cameras"]]
    per_process = (args.readers + 1) // 2
    readers = [Readers(server.ws, n, args.proto_python).start()
               for n in (per_process, args.readers - per_process) if n > 0]
    failures, events, samples, recordings, calibrations, outages = [], [], [], [], [], []
    t0 = time.monotonic()
    t0_wall = time.time()
    duration = args.minutes * 60.0
    next_sample = 0.0
    next_record = 0.0
    next_calibration = min(args.calibrate_every_s, 120.0)
    next_outage = min(args.outage_every_s, 150.0)
    recording = None      # (id, started at)
    calibration = None    # thread, result holder
    outage = None         # the outage under way
    status_failures = 0
    progress = sys.stderr.isatty()
    while True:
        now = time.monotonic() - t0
        if now >= duration and recording is None and calibration is None and outage is None:
            break
        if server.process.poll() is not None:
            failures.append("the server exited with %s at %.0f s" % (server.process.returncode, now))
            break
        if now >= next_sample:
            next_sample += args.sample_every_s
            code, s = api.call("GET", "/api/status", timeout=10)
            if code != 200:
                status_failures += 1
                s = {}
            samples.append({"t_s": round(now, 1), "rss_mib": round(server.rss_kib() / 1024.0, 2),
                            "fps": float(s.get("fps", 0)), "clients": int(s.get("clients", 0)),
                            "frame_sets_processed": int(s.get("frameSetsProcessed", 0)),
                            "frame_sets_dropped": int(s.get("frameSetsDropped", 0)),
                            "messages_dropped": int(s.get("messagesDropped", 0)),
                            "network": s.get("network", {}),
                            "states": {c["name"]: c["state"].replace("CAMERA_STATE_", "") for c in s.get("cameras", [])},
                            "in_calibration": calibration is not None})
            if outage is not None and samples[-1]["states"].get(outage["camera"]) == "DISCONNECTED":
                outage["seen_disconnected"] = True
            if progress:
                last = samples[-1]
                print("\r%5.1f / %.0f min  RSS %.1f MiB  %.0f fps  recordings %d  calibrations %d  outages %d   " % (
                    now / 60, args.minutes, last["rss_mib"], last["fps"], len(recordings), len(calibrations),
                    len(outages)), end="", file=sys.stderr, flush=True)
        # A recording every minute: started on the minute, stopped 10 s before the next.
        if recording is None and now >= next_record and now < duration:
            code, r = api.call("POST", "/api/recordings", {})
            if code in (200, 201):
                recording = (r["id"], now)
                events.append({"kind": "recording", "t_s": round(now, 1), "id": r["id"]})
            else:
                failures.append("recording not started at %.0f s: %s %s" % (now, code, r))
            next_record += args.record_every_s
        if recording is not None and now >= recording[1] + args.record_every_s - 10.0:
            rid = recording[0]
            code, r = api.call("POST", "/api/recordings/%s/stop" % rid)
            deadline = time.monotonic() + 60
            state = r.get("state")
            while state in ("RECORDING_STATE_RECORDING", "RECORDING_STATE_STOPPING") and time.monotonic() < deadline:
                time.sleep(0.3)
                _, listing = api.call("GET", "/api/recordings")
                entry = next((x for x in listing.get("recordings", []) if x.get("id") == rid), {})
                state = entry.get("state")
            path = os.path.join(server.dir, "recordings", rid + ".mcap")
            summary, error = read_mcap(path) if os.path.exists(path) else (None, "no file " + path)
            size = os.path.getsize(path) if os.path.exists(path) else 0
            topics = (summary or {}).get("topics", {})
            strokes = topics.get("/stroke", {})
            recordings.append({"id": rid, "state": state, "bytes": size, "read": summary is not None, "error": error,
                               "messages": sum(v.get("count", 0) for v in topics.values()) if topics else 0,
                               "strokes": strokes.get("count", 0),
                               # publish time = the stroke's timestamp_ns (CONTRACTS.md)
                               "first_stroke_ns": int(strokes.get("first_publish_time", 0)),
                               "last_stroke_ns": int(strokes.get("last_publish_time", 0))})
            api.call("DELETE", "/api/recordings/" + rid)
            recording = None
        # A calibration session every 10 minutes, in its own thread.
        if calibration is None and now >= next_calibration and now < duration:
            holder = {}
            thread = threading.Thread(target=lambda: holder.update(result=calibrate(api, 480.0)), daemon=True)
            thread.start()
            calibration = (thread, holder, now)
            next_calibration += args.calibrate_every_s
        if calibration is not None and not calibration[0].is_alive():
            sid, state, detail = calibration[1].get("result", (None, "crashed", ""))
            calibrations.append({"id": sid, "state": state, "detail": detail, "t_s": round(calibration[2], 1),
                                 "took_s": round(now - calibration[2], 1)})
            events.append({"kind": "calibration", "t_s": round(calibration[2], 1), "id": sid})
            calibration = None
        # A camera dark for 15 s every 5 minutes. Its end is reckoned from the moment the POST
        # answered (the server sets it then); it must be seen gone while it lasts and streaming
        # again within OUTAGE_RECOVERY_S of its end.
        if outage is None and now >= next_outage and now < duration:
            camera = cameras[len(outages) % len(cameras)]
            code, r = api.call("POST", "/api/sim/outage", {"camera": camera, "seconds": args.outage_s})
            answered = time.monotonic() - t0
            if code != 202:
                failures.append("outage of %s refused: %s %s" % (camera, code, r))
            outage = {"camera": camera, "t_s": round(now, 1), "post_s": round(answered - now, 3),
                      "ends_s": answered + args.outage_s, "seen_disconnected": False}
            events.append({"kind": "outage", "t_s": round(now, 1), "camera": camera})
            next_outage += args.outage_every_s
        if outage is not None:
            _, s = api.call("GET", "/api/status", timeout=10)
            c = next((c for c in s.get("cameras", []) if c["name"] == outage["camera"]), {})
            polled = time.monotonic() - t0
            if polled < outage["ends_s"] - 0.5:
                # Polled while it lasts: status must show the camera gone.
                outage["seen_disconnected"] |= c.get("state") == "CAMERA_STATE_DISCONNECTED"
            elif polled >= outage["ends_s"] + 1.0 and (c.get("state") == "CAMERA_STATE_STREAMING"
                                                      or polled >= outage["ends_s"] + OUTAGE_RECOVERY_S):
                outage.update({"state_after": c.get("state"), "message_after": c.get("message", ""),
                               "recovered_after_s": round(polled - outage["ends_s"], 1),
                               "activity_after": s.get("activityDetail", "")})
                del outage["ends_s"]
                outages.append(outage)
                outage = None
        time.sleep(0.2)
    if progress:
        print(file=sys.stderr)
    results = [r for group in readers for r in group.stop()]
    code = server.stop(timeout=60)
    crashes = crash_lines(server)

    # RSS against its value at --rss-after-s.
    after = [s for s in samples if s["t_s"] >= args.rss_after_s]
    reference = after[0]["rss_mib"] if after else None
    rss = {"after_s": args.rss_after_s, "tolerance": args.rss_tolerance, "reference_mib": reference,
           "first_mib": samples[0]["rss_mib"] if samples else None,
           "min_after_mib": min((s["rss_mib"] for s in after), default=None),
           "max_after_mib": max((s["rss_mib"] for s in after), default=None),
           "last_mib": samples[-1]["rss_mib"] if samples else None}
    # The same outside calibration sessions (a session holds a second simulated scene while each
    # step's is built, and its board detections).
    outside = [s["rss_mib"] for s in after if not s.get("in_calibration")]
    rss["min_after_outside_sessions_mib"] = min(outside, default=None)
    rss["max_after_outside_sessions_mib"] = max(outside, default=None)
    # Control messages per reader.
    stopped_ids = {r["id"] for r in recordings if r["state"] == "RECORDING_STATE_STOPPED"}
    applied_ids = {c["id"] for c in calibrations if c["state"] == "CALIBRATION_STATE_APPLIED"}
    all_strokes = set()
    for r in results:
        all_strokes.update(tuple(s) for s in r["strokes"])
    per_reader = []
    for i, r in enumerate(results):
        seen_stopped = {rid for rid, st in r["recordings"] if st == "RECORDING_STATE_STOPPED"}
        seen_applied = {sid for sid, st in r["calibrations"] if st == "CALIBRATION_STATE_APPLIED"}
        per_reader.append({"messages": r["messages"], "strokes": len(set(map(tuple, r["strokes"]))),
                           "recordings_stopped_missing": sorted(stopped_ids - seen_stopped),
                           "calibrations_missing": sorted(applied_ids - seen_applied),
                           "strokes_missing": len(all_strokes - set(map(tuple, r["strokes"]))),
                           "seq_gaps": r["seq_gaps"], "disconnects": r["disconnects"], "errors": r["errors"][:3],
                           "disconnected_at_s": [round(t - t0_wall, 1) for t in r["disconnected_at"]],
                           "longest_gap_s": round(r["longest_gap_s"], 2)})
    # Every stroke of each recording (between its first and last) reached the readers.
    stroke_times = sorted(t for _, t in all_strokes)
    recording_strokes = []
    for rec in recordings:
        first, last = rec["first_stroke_ns"], rec["last_stroke_ns"]
        if rec["strokes"] and first and last:
            seen = sum(1 for t in stroke_times if first <= t <= last)
            recording_strokes.append((rec["id"], rec["strokes"], seen))
    figures = {
        "minutes": args.minutes, "readers": args.readers, "cameras": cameras,
        "frame_sets_processed": samples[-1]["frame_sets_processed"] if samples else 0,
        "fps_median": sorted(s["fps"] for s in samples)[len(samples) // 2] if samples else 0,
        "messages_dropped_for_slow_readers": samples[-1]["messages_dropped"] if samples else 0,
        "rss": rss, "status_failures": status_failures, "exit_code": code, "crash_lines": crashes[:5],
        "recordings": {"count": len(recordings), "stopped": len(stopped_ids),
                       "read_by_mcap_core": sum(1 for r in recordings if r["read"]),
                       "bytes_total": sum(r["bytes"] for r in recordings),
                       "failed": [r for r in recordings if not r["read"] or r["state"] != "RECORDING_STATE_STOPPED"][:5],
                       "strokes_in_recordings_vs_readers": recording_strokes},
        "calibrations": calibrations, "outages": outages, "strokes_seen": len(all_strokes),
        "per_reader": per_reader, "events": events, "samples": samples,
    }
    # The server's own account (warnings and errors, e.g. a reader closed for not reading).
    with open(os.path.join(args.out, "server.log"), "w") as f:
        f.writelines(server.errors)
    with open(os.path.join(args.out, "soak.json"), "w") as f:
        json.dump(figures, f, indent=1)
    try:
        plot(figures, os.path.join(args.out, "soak_rss.png"))
    except ImportError as error:
        print("no plot (%s): python3-matplotlib is missing" % error, file=sys.stderr)

    def check(ok, what):
        if not ok:
            failures.append(what)

    check(code == 0, "exit code %s" % code)
    check(not crashes, "crash lines: %s" % crashes[:3])
    check(status_failures == 0, "/api/status failed %d times" % status_failures)
    check(len(results) == args.readers, "%d of %d readers reported" % (len(results), args.readers))
    if args.rss_tolerance > 0:
        check(reference is not None, "no RSS sample after %.0f s" % args.rss_after_s)
        if reference:
            worst = max(abs(rss["min_after_mib"] - reference), abs(rss["max_after_mib"] - reference)) / reference
            rss["worst_deviation"] = round(worst, 4)
            check(worst <= args.rss_tolerance, "RSS moved %.1f %% from %.1f MiB (tolerance %.0f %%)" % (
                100 * worst, reference, 100 * args.rss_tolerance))
    check(recordings and all(r["read"] and r["state"] == "RECORDING_STATE_STOPPED" for r in recordings),
          "recordings not stopped or not readable: %s" % figures["recordings"]["failed"])
    check(calibrations and all(c["state"] == "CALIBRATION_STATE_APPLIED" for c in calibrations),
          "calibration sessions that did not apply: %s" % calibrations)
    check(outages and all(o["seen_disconnected"] and o["state_after"] == "CAMERA_STATE_STREAMING" for o in outages),
          "outages not shown or not recovered: %s" % outages)
    for i, r in enumerate(per_reader):
        check(not r["recordings_stopped_missing"] and not r["calibrations_missing"] and r["strokes_missing"] == 0,
              "reader %d lost control messages: %s" % (i, r))
        check(r["disconnects"] == 0, "reader %d was disconnected: %s" % (i, r["errors"]))
    for rid, in_file, seen in recording_strokes:
        check(seen >= in_file, "recording %s has %d strokes, the readers saw %d in its span" % (rid, in_file, seen))
    summary = {k: v for k, v in figures.items() if k not in ("samples", "events", "per_reader")}
    summary["per_reader_messages"] = [r["messages"] for r in per_reader]
    print(json.dumps(summary, indent=1))
    for f in failures:
        print("FAIL:", f)
    print("soak_test: %s" % ("FAIL" if failures else "ok"))
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
