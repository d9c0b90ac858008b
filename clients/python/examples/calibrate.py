#!/usr/bin/env python3
"""Calibrates the rig over REST, end to end: starts a session, lets the server collect views
from the live frames (the simulated rig shows its board by itself; with real cameras, move the
board as the progress says), solves when every step has its views, prints the quality report,
and applies the calibration to the running server (which keeps the previous one for
POST /api/calibration/rollback).

    PYTHONPATH=clients/python python3 clients/python/examples/calibrate.py --token TOKEN \\
        [--url http://127.0.0.1:8080] [--mode full|intrinsics|extrinsics|table] [--cameras cam0,cam1]
        [--timeout S] [--no-apply] [--report FILE.json] [--manual [--capture-every S]]

With --manual the server keeps no view by itself: the script asks for one every --capture-every
seconds (POST /api/calibration/{id}/capture answers 202 at once; the script waits for that
capture's result in the session's progress, lastCapture, and prints the cameras kept or why
none was). Progress is a line that updates itself on a terminal and a line per change when piped. Exit
status: 0 solved (and applied), 1 the session failed or timed out (it is cancelled), 2 a
request was refused (the server's reason is printed).
"""

import argparse
import json
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from ttvision_client import ApiError, Rest  # noqa: E402


def describe(p):
    cams = " ".join("%s %d%s %.0f%%" % (c["camera"], c["views"], "*" if c.get("boardVisible") else "",
                                         100 * c["coverage"]) for c in p["cameras"])
    extra = ""
    if p.get("step") in ("extrinsics", "table", "done"):
        extra = " | stereo views %d" % p.get("extrinsicsViews", 0)
    if p.get("placementViews"):
        extra += " | placements %s" % "/".join(str(v) for v in p["placementViews"])
    return "%s %s: %s%s" % (p["state"].replace("CALIBRATION_STATE_", "").lower(), p.get("step", ""), cams, extra)


class Progress:
    def __init__(self):
        self.tty = sys.stderr.isatty()
        self.last = None

    def show(self, line):
        if self.tty:
            sys.stderr.write("\r\033[K" + line[:200])
            sys.stderr.flush()
        elif line != self.last:
            print(line, file=sys.stderr, flush=True)
        self.last = line

    def done(self):
        if self.tty:
            sys.stderr.write("\n")


def capture(api, sid, progress, timeout):
    """One view asked for (--manual): prints the cameras kept or why none was; a refusal of the
    session itself (not collecting, gone) is raised."""
    try:
        cameras = api.capture(sid, timeout=min(timeout, 30.0))
        progress.show("captured: %s" % (", ".join(cameras) or "no camera"))
    except ApiError as error:
        if error.status != 409:
            raise
        progress.show("not captured: %s" % error.message)
    except TimeoutError as error:
        progress.show("not captured: %s" % error)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--url", default="http://127.0.0.1:8080")
    parser.add_argument("--token", default=os.environ.get("TTVISION_TOKEN"))
    parser.add_argument("--mode", default="full", choices=["full", "intrinsics", "extrinsics", "table"])
    parser.add_argument("--cameras", default="", help="comma-separated (default: every camera)")
    parser.add_argument("--timeout", type=float, default=600, help="seconds to collect views before giving up")
    parser.add_argument("--no-apply", action="store_true", help="solve and report, but keep the calibration in use")
    parser.add_argument("--report", default="", help="write the quality report here (JSON)")
    parser.add_argument("--manual", action="store_true", help="no automatic views: ask for one every --capture-every s")
    parser.add_argument("--capture-every", type=float, default=1.0, help="--manual: seconds between captures")
    args = parser.parse_args()

    api = Rest(args.url, args.token)
    body = {"mode": args.mode, "auto_capture": not args.manual}
    if args.cameras:
        body["cameras"] = args.cameras.split(",")
    try:
        p = api.post("/api/calibration", body)
    except ApiError as error:
        print("calibrate: %s" % error, file=sys.stderr)
        return 2
    sid = p["id"]
    print("calibrate: session %s (%s) started: %s" % (sid, args.mode, p.get("message", "")), file=sys.stderr)
    progress = Progress()
    try:
        deadline = time.time() + args.timeout
        while True:
            p = api.get("/api/calibration/" + sid)
            progress.show(describe(p))
            if p["step"] == "done" or p["state"] != "CALIBRATION_STATE_COLLECTING":
                break
            if time.time() > deadline:
                progress.done()
                print("calibrate: not enough views after %.0f s: %s" % (args.timeout, p.get("message", "")),
                      file=sys.stderr)
                api.delete("/api/calibration/" + sid)
                return 1
            if args.manual:
                capture(api, sid, progress, max(1.0, deadline - time.time()))
                time.sleep(args.capture_every)
            else:
                time.sleep(1.0)
        if p["state"] == "CALIBRATION_STATE_COLLECTING":
            api.post("/api/calibration/%s/solve" % sid)
        while p["state"] in ("CALIBRATION_STATE_COLLECTING", "CALIBRATION_STATE_SOLVING"):
            time.sleep(0.5)
            p = api.get("/api/calibration/" + sid)
            progress.show(describe(p))
        progress.done()
        if p["state"] != "CALIBRATION_STATE_SOLVED":
            print("calibrate: %s: %s" % (p["state"], p.get("message", "")), file=sys.stderr)
            if p["state"] == "CALIBRATION_STATE_FAILED":
                api.delete("/api/calibration/" + sid)
            return 1
        report = p.get("report", {})
        if args.report:
            with open(args.report, "w") as f:
                json.dump(report, f, indent=2)
        cameras = (report.get("bundle") or {}).get("cameras") or report.get("intrinsics") or []
        print("calibrate: solved, RMS %.3f px (%s)" % (report.get("rms_px", p.get("rmsPx", 0)),
              ", ".join("%s %.3f px" % (c["camera"], c["rms_px"]) for c in cameras)))
        for pair in (report.get("bundle") or {}).get("pairs", []):
            print("calibrate: %s-%s stereo RMS %.3f px, epipolar %.3f px over %d views" %
                  (pair["cameras"][0], pair["cameras"][1], pair["stereo_rms_px"], pair["epipolar_px"], pair["views"]))
        if args.no_apply:
            print("calibrate: not applied (--no-apply); POST /api/calibration/%s/apply applies it" % sid)
            return 0
        applied = api.post("/api/calibration/%s/apply" % sid)
        print("calibrate: applied %s to %s (previous kept: %s)" % (sid, applied.get("file", "?"),
                                                                    applied.get("previous", "")))
        return 0
    except ApiError as error:
        progress.done()
        print("calibrate: %s" % error, file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        progress.done()
        api.delete("/api/calibration/" + sid)
        print("calibrate: cancelled", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
