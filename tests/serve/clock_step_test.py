"""The host's realtime clock stepped by +2 s and then by -2 s under a running `ttvision serve`
(the simulated rig, 320x256 at 150 fps), as an NTP or PTP correction or a person setting the date
would step it, while a robot controller streams ball,prediction in its own process.

The server runs under libfaketime (LD_PRELOAD, realtime only: FAKETIME_DONT_FAKE_MONOTONIC), whose
offset the test changes through FAKETIME_TIMESTAMP_FILE; nothing on the host is changed.

Checks (properties, no rates): the stream never pauses (no gap over 1 s within a ball track or
between racket messages, which stream all the time, across both steps), /healthz answers throughout, /api/status counts both steps with the
last one's size (hostClock), the ball timestamps after each step have moved by the step against
the robot's own clock, no ball track's timestamps go back (a track that lived across the -2 s
step ended with track_ended), balls are tracked again after each step, and SIGTERM ends the server
with 0 and no crash in its stderr.

    python3 tests/serve/clock_step_test.py --binary build/bin/ttvision --proto-python build/python
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
import urllib.request

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
from liveness_test import RobotClient, crash_lines, rig_config  # noqa: E402
from server_process import ServerProcess  # noqa: E402

FAKETIME_LIBS = ("/usr/lib/x86_64-linux-gnu/faketime/libfaketimeMT.so.1",
                 "/usr/lib/aarch64-linux-gnu/faketime/libfaketimeMT.so.1")
STEP_S = 2.0
PHASE_S = 6.0
GAP_LIMIT_S = 1.0


def get_json(url, timeout=10):
    with urllib.request.urlopen(url, timeout=timeout) as r:
        return json.load(r)


def rest(base, method, path, body=None):
    request = urllib.request.Request(base + path, data=None if body is None else json.dumps(body).encode(), method=method)
    request.add_header("Authorization", "Bearer test-token")
    request.add_header("Content-Type", "application/json")
    with urllib.request.urlopen(request, timeout=60) as r:
        return r.status, json.load(r)


def set_offset(path, seconds):
    tmp = path + ".tmp"
    with open(tmp, "w") as f:
        f.write("%+g\n" % seconds)
    os.replace(tmp, path)


def ball_offsets(records, t0, t1):
    """Median of (ball timestamp - the robot's receipt time) over receipt times [t0, t1], s."""
    values = sorted((r[7] - r[1]) * 1e-9 for r in records if r[3] == "ball" and t0 <= r[0] <= t1 and r[7] > 0)
    return values[len(values) // 2] if values else None


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--binary", required=True)
    parser.add_argument("--proto-python", required=True)
    args = parser.parse_args()
    lib = next((p for p in FAKETIME_LIBS if os.path.exists(p)), None)
    if lib is None:
        print("SKIP: libfaketime is not installed (Debian package faketime)")
        return 0

    work = tempfile.mkdtemp(prefix="ttv-clock-")
    offset_file = os.path.join(work, "faketime")
    set_offset(offset_file, 0)
    env = {"LD_PRELOAD": lib, "FAKETIME_TIMESTAMP_FILE": offset_file, "FAKETIME_DONT_FAKE_MONOTONIC": "1",
           "FAKETIME_CACHE_DURATION": "1", "ASAN_OPTIONS": "verify_asan_link_order=0:" + os.environ.get("ASAN_OPTIONS", "")}
    server = ServerProcess(args.binary, rig_config(), env=env)
    failures = []
    try:
        robot = RobotClient(server.ws, args.proto_python, topics=("ball", "prediction", "racket")).start()
        health_failures = []

        def phase(seconds):
            end = time.monotonic() + seconds
            while time.monotonic() < end:
                try:
                    with urllib.request.urlopen(server.base + "/healthz", timeout=5) as r:
                        if r.status != 200:
                            health_failures.append(r.status)
                except OSError as error:
                    health_failures.append(str(error))
                time.sleep(0.25)

        # A recording across both steps: it must keep every frame set processed meanwhile.
        _, started = rest(server.base, "POST", "/api/recordings", {})
        processed_at_start = int(get_json(server.base + "/api/status")["frameSetsProcessed"])
        phase(PHASE_S)
        t_ahead = time.monotonic()
        set_offset(offset_file, STEP_S)
        phase(PHASE_S)
        status_ahead = get_json(server.base + "/api/status")
        t_back = time.monotonic()
        set_offset(offset_file, 0)
        phase(PHASE_S)
        status_back = get_json(server.base + "/api/status")
        processed_at_stop = int(status_back["frameSetsProcessed"])
        rest(server.base, "POST", "/api/recordings/%s/stop" % started["id"])
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            listing = get_json(server.base + "/api/recordings")
            entry = next((r for r in listing["recordings"] if r["id"] == started["id"]), {})
            if entry.get("state") not in ("RECORDING_STATE_RECORDING", "RECORDING_STATE_STOPPING"):
                break
            time.sleep(0.3)
        path = os.path.join(server.dir, "recordings", started["id"] + ".mcap")
        read = subprocess.run(["node", os.path.join(HERE, "..", "mcap", "read_mcap.mjs"), path],
                              capture_output=True, text=True, timeout=300)
        recorded = json.loads(read.stdout) if read.returncode == 0 else None
        robot.stop()
    finally:
        code = server.stop()
    records = robot.records

    balls = [r for r in records if r[3] == "ball"]
    receipt = [r[0] for r in balls]
    # The stream as the robot sees it: the longest wait between two messages of one ball track
    # (between rallies no ball is in play), and where it was against the steps.
    worst_gap, worst_at = None, None
    previous = {}
    for r in balls:
        if r[4] == 0:
            continue
        p = previous.get(r[4])
        if p is not None and (worst_gap is None or r[0] - p > worst_gap):
            worst_gap, worst_at = r[0] - p, round(p - t_ahead, 2)
        previous[r[4]] = r[0]
    rackets = [r[0] for r in records if r[3] == "racket"]
    racket_gap = max((b - a for a, b in zip(rackets, rackets[1:])), default=None)
    all_gaps = sorted(((b - a, round(a - t_ahead, 2)) for a, b in zip(receipt, receipt[1:])), reverse=True)[:3]
    before = ball_offsets(records, t_ahead - 4.0, t_ahead - 0.5)
    ahead = ball_offsets(records, t_ahead + 2.0, t_back - 0.5)
    back = ball_offsets(records, t_back + 2.0, t_back + PHASE_S - 0.5)
    clock_ahead = status_ahead.get("hostClock", {})
    clock_back = status_back.get("hostClock", {})
    # No track's timestamps go back, and every track alive at the backward step ended.
    last_stamp, went_back = {}, []
    for r in balls:
        track, stamp = r[4], r[7]
        if track == 0:
            continue
        if track in last_stamp and stamp < last_stamp[track]:
            went_back.append((track, round((last_stamp[track] - stamp) * 1e-9, 3)))
        last_stamp[track] = stamp
    # A ball track alive just before the step back must end (track_ended) within 0.5 s of it.
    alive_back = [r for r in balls if r[4] != 0 and t_back - 0.1 <= r[0] <= t_back]
    alive_track = alive_back[-1][4] if alive_back and not alive_back[-1][5] else None
    ended_back = alive_track is None or any(r[4] == alive_track and r[5] for r in balls
                                            if t_back <= r[0] <= t_back + 2.5)
    tracked_after = [sum(1 for r in balls if r[4] != 0 and r[6] and t + 2.0 <= r[0] <= t + PHASE_S) for t in (t_ahead, t_back)]
    figures = {
        "ball_messages": len(balls),
        "worst_gap_within_a_track_s": None if worst_gap is None else round(worst_gap, 3),
        "its_start_after_the_+2s_step_s": worst_at,
        "longest_waits_between_ball_messages_s": [(round(g, 3), at) for g, at in all_gaps],
        "racket_messages": len(rackets),
        "longest_wait_between_racket_messages_s": None if racket_gap is None else round(racket_gap, 3),
        "frame_sets_processed": [status_ahead.get("frameSetsProcessed"), status_back.get("frameSetsProcessed")],
        "stamp_minus_receipt_s": {"before": before, "after_+2s": ahead, "after_-2s": back},
        "host_clock_after_+2s": clock_ahead,
        "host_clock_after_-2s": clock_back,
        "measured_balls_after_each_step": tracked_after,
        "track_stamps_going_back": went_back[:10],
        "ball_track_alive_at_the_step_back": alive_track,
        "it_ended": ended_back,
        "health_failures": health_failures[:5],
        "recording": {"state": entry.get("state"), "read_by_mcap_core": recorded is not None,
                      "error": read.stderr.strip()[-300:],
                      "frame_sets": (recorded or {}).get("topics", {}).get("/frame_sets", {}).get("count", 0),
                      "frame_sets_processed_meanwhile": processed_at_stop - processed_at_start},
        "exit_code": code,
    }
    print(json.dumps(figures, indent=1))

    def check(ok, what):
        if not ok:
            failures.append(what)

    check(robot.errors == [] and robot.undecodable == [], "robot client errors: %s %s" % (robot.errors, robot.undecodable[:3]))
    check(len(balls) > 100, "too few ball messages: %d" % len(balls))
    check(worst_gap is not None and worst_gap <= GAP_LIMIT_S, "a ball track paused for %s s" % worst_gap)
    check(racket_gap is not None and racket_gap <= GAP_LIMIT_S, "the racket stream paused for %s s" % racket_gap)
    check(not health_failures, "/healthz failed: %s" % health_failures[:5])
    check(int(clock_ahead.get("steps", 0)) >= 1 and abs(float(clock_ahead.get("lastStepS", 0)) - STEP_S) < 0.1,
          "the +2 s step not in status: %s" % clock_ahead)
    check(int(clock_back.get("steps", 0)) >= 2 and abs(float(clock_back.get("lastStepS", 0)) + STEP_S) < 0.1,
          "the -2 s step not in status: %s" % clock_back)
    check(None not in (before, ahead, back), "no ball messages in a phase: %s %s %s" % (before, ahead, back))
    if None not in (before, ahead, back):
        check(abs(ahead - before - STEP_S) < 0.2, "timestamps did not move by +2 s: %.3f -> %.3f" % (before, ahead))
        check(abs(back - before) < 0.2, "timestamps did not come back by 2 s: %.3f -> %.3f" % (before, back))
    check(not went_back, "tracks whose timestamps went back: %s" % went_back[:5])
    check(ended_back, "ball track %s, alive at the step back, did not end" % alive_track)
    check(all(n > 20 for n in tracked_after), "balls not tracked again after a step: %s" % tracked_after)
    r = figures["recording"]
    check(r["state"] == "RECORDING_STATE_STOPPED" and r["read_by_mcap_core"], "the recording across the steps: %s" % r)
    # Started a little after the first count and stopped a little after the last: about equal.
    check(r["frame_sets"] >= 0.95 * r["frame_sets_processed_meanwhile"], "the recording lost frame sets: %s" % r)
    check(code == 0, "exit code %s" % code)
    crashes = crash_lines(server)
    check(not crashes, "crash lines in stderr: %s" % crashes[:5])
    for f in failures:
        print("FAIL:", f)
    print("clock_step_test: %s" % ("FAIL" if failures else "ok"))
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
