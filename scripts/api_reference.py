#!/usr/bin/env python3
"""Writes clients/API.md, the API reference, from the sources that define the API: the OpenAPI
document the server serves (`ttvision version --openapi`), the WebSocket topics, and every
message, field and enum of proto/ttvision/v1/*.proto with its comment (unit, frame).

    scripts/api_reference.py --binary build/bin/ttvision [--out clients/API.md] [--check]

--check: exit 1 when the file differs from what would be written (ctest docs_api_reference).
"""

import argparse
import glob
import json
import os
import re
import subprocess
import sys

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), ".."))

# Topic, payload field, content, dropped for slow clients, default.
TOPICS = [
    ("ball", "ball", "`BallState` per frame set while a ball is tracked", True, True),
    ("prediction", "prediction", "`BallPrediction`: path, next bounce, hitting-plane crossing", True, True),
    ("racket", "racket", "`RacketPose` per frame set while a racket is tracked", True, True),
    ("stroke", "stroke", "`StrokeEvent`, once per classified stroke", False, True),
    ("status", "status", "`PipelineStatus`, every second", False, True),
    ("calibration", "calibration", "`CalibrationProgress`, when a calibration session changes", False, True),
    ("recording", "recording", "`RecordingStatus`: a recording's state, size, messages and write rate", False, True),
    ("preview", "image", "`CameraImage` JPEG previews, `server.preview_rate_hz` per camera", True, False),
    ("observations", "observations", "`CameraObservations`: each camera's ball and racket detections", True, False),
]


def parse_proto(path):
    """[(kind, name, comment, [(label type, name, number, comment)])] in file order."""
    items, comment, current, depth = [], [], None, 0
    with open(path) as f:
        for raw in f:
            line = raw.strip()
            if line.startswith("//"):
                comment.append(line[2:].strip())
                continue
            m = re.match(r"(message|enum)\s+(\w+)\s*\{", line)
            if m:
                current = (m.group(1), m.group(2), " ".join(comment), [])
                items.append(current)
                comment = []
                continue
            if current and line.startswith("}"):
                if depth:
                    depth -= 1  # the end of a oneof
                else:
                    current = None
                comment = []
                continue
            if current:
                body, _, trailing = line.partition("//")
                trailing = " ".join(comment + [trailing.strip()]).strip()
                comment = []
                if current[0] == "message":
                    f_m = re.match(r"(repeated\s+)?([\w.]+)\s+(\w+)\s*=\s*(\d+)\s*;", body.strip())
                    if f_m:
                        kind = ("repeated " if f_m.group(1) else "") + f_m.group(2)
                        current[3].append((kind, f_m.group(3), int(f_m.group(4)), trailing))
                    elif body.strip().startswith("oneof"):
                        current[3].append(("oneof", body.strip().split()[1], 0, trailing))
                        depth += 1
                else:
                    e_m = re.match(r"(\w+)\s*=\s*(\d+)\s*;", body.strip())
                    if e_m:
                        current[3].append(("", e_m.group(1), int(e_m.group(2)), trailing))
            elif line and not line.startswith(("syntax", "package", "import")):
                comment = []
    return items


def cell(text):
    return text.replace("|", "\\|").replace("\n", " ").replace("<", "&lt;").replace(">", "&gt;")


def rest_section(doc):
    out = ["## REST", "",
           "JSON in and out. Every 4xx/5xx has the body `{\"error\": {\"code\": \"snake_case\", \"message\": \"...\"}}`.",
           "Bound to loopback, GETs are open and POST, PATCH and DELETE need `Authorization: Bearer <token>` (or the",
           "session cookie from `POST /api/session`); bound beyond loopback, everything does except `/healthz` and",
           "`GET /api/session`. The full OpenAPI 3 document is `GET /api/openapi.json` (also `ttvision version --openapi`).",
           "", "| method | path | what | token | request body | responses |", "|---|---|---|---|---|---|"]
    for path in sorted(doc["paths"]):
        for method, op in sorted(doc["paths"][path].items()):
            body = ""
            schema = op.get("requestBody", {}).get("content", {}).get("application/json", {}).get("schema", {})
            if schema.get("properties"):
                body = ", ".join("`%s`" % k for k in schema["properties"])
            elif schema:
                body = schema.get("type", "JSON")
            token = "yes" if op.get("security") else "no"
            responses = ", ".join(sorted(op.get("responses", {})))
            out.append("| %s | `%s` | %s | %s | %s | %s |" % (method.upper(), path, cell(op.get("summary", "")), token,
                                                             body, responses))
    return out


def ws_section():
    out = ["## WebSocket `/ws`", "",
           "Binary frames, one serialised `ttvision.v1.Envelope` each; the first of every connection is `server_info`.",
           "Choose topics with `/ws?topics=ball,stroke` or by sending the one text message allowed,",
           "`{\"topics\": [\"ball\", \"stroke\"]}`. `seq` counts per connection when a message is queued: a gap is what",
           "the server dropped for a slow client (only the topics marked droppable; the oldest first).",
           "`publish_time_ns` is when the server published the message (ns since the Unix epoch).",
           "", "| topic | Envelope field | content | droppable | by default |", "|---|---|---|---|---|"]
    for topic, field, content, droppable, default in TOPICS:
        out.append("| `%s` | `%s` | %s | %s | %s |" % (topic, field, content, "yes" if droppable else "no",
                                                     "yes" if default else "on request"))
    out += ["",
            "A slow reader is held back rather than let fall behind: the server pings every client every",
            "`server.client_ping_interval_s` (0.1 s), and while what the client has not read would take more than half",
            "of `server.client_max_lag_s` (2 s) to read at its measured rate, its droppable topics are dropped before",
            "queueing (seq gaps; `PipelineStatus.clientsLagging` counts such clients). Answer pings (every WebSocket",
            "library does) and read promptly.",
            "", "## Foxglove `/foxglove`", "",
            "Foxglove's WebSocket protocol (subprotocol `foxglove.websocket.v1`, the same authentication as `/ws`):",
            "`serverInfo`, then `advertise` with every channel (encoding and schema encoding `protobuf`, the schema a",
            "base64 FileDescriptorSet); `subscribe` / `unsubscribe`; each message as binary message data (opcode 1, u32",
            "subscription id, u64 time in ns, the payload). Channels: our topics with their payload types (`/ball`:",
            "`ttvision.v1.BallState`, ..., `/<camera>/image`, `/<camera>/observations`), and `/foxglove/scene`",
            "(`foxglove.SceneUpdate` in frame `table`: entities `table`, `ball`, `ball_trail`, `prediction`,",
            "`predicted_bounce`, `racket`, `bounce`), `/tf` (`foxglove.FrameTransforms`: each camera under `table`),",
            "`/<camera>/image/compressed` (`foxglove.CompressedImage`, the JPEG previews) and `/<camera>/calibration`",
            "(`foxglove.CameraCalibration`). A malformed or unsupported client message is answered with a `status`",
            "message naming the problem. Recordings carry the same Foxglove channels unless started with",
            "`\"foxglove\": false`."]
    return out


def proto_section():
    out = ["## Messages (`proto/ttvision/v1`)", "",
           "Package `ttvision.v1`. Units are SI; `table` is the table frame (origin at the centre of the playing",
           "surface, +x towards the robot, +y to the player's left, +z up); timestamps are ns since the Unix epoch at",
           "the end of exposure. Fields are only ever added, never renumbered, renamed, retyped or reused",
           "(`tests/proto_compat_test.cc`). In JSON (protobuf's mapping) names are lowerCamelCase and 64-bit integers",
           "are strings.", ""]
    for path in sorted(glob.glob(os.path.join(ROOT, "proto", "ttvision", "v1", "*.proto"))):
        out += ["### `%s`" % os.path.relpath(path, ROOT), ""]
        for kind, name, comment, fields in parse_proto(path):
            out.append("#### %s `%s`" % (kind, name))
            out.append("")
            if comment:
                out += [comment, ""]
            if kind == "message":
                out += ["| # | field | type | meaning |", "|---|---|---|---|"]
                for ftype, fname, number, fcomment in fields:
                    if ftype == "oneof":
                        out.append("| | `oneof %s` | | %s |" % (fname, cell(fcomment)))
                    else:
                        out.append("| %d | `%s` | `%s` | %s |" % (number, fname, ftype, cell(fcomment)))
            else:
                out += ["| value | name | meaning |", "|---|---|---|"]
                for _, vname, number, vcomment in fields:
                    out.append("| %d | `%s` | %s |" % (number, vname, cell(vcomment)))
            out.append("")
    return out


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--binary", default=os.path.join(ROOT, "build", "bin", "ttvision"))
    parser.add_argument("--out", default=os.path.join(ROOT, "clients", "API.md"))
    parser.add_argument("--check", action="store_true")
    args = parser.parse_args()
    doc = json.loads(subprocess.run([args.binary, "version", "--openapi"], capture_output=True, text=True,
                                    check=True).stdout)
    lines = ["# ttvision API reference", "",
             "Generated by `scripts/api_reference.py` from the OpenAPI document, the topic list and `proto/`;",
             "ctest `docs_api_reference` fails when it is stale. Clients: `clients/README.md`.", ""]
    with open(os.path.join(ROOT, "clients", "robot.md")) as f:
        robot = f.read().rstrip().split("\n")
    lines += rest_section(doc) + [""] + ws_section() + [""] + robot + [""] + proto_section()
    text = "\n".join(lines).rstrip() + "\n"
    if args.check:
        with open(args.out) as f:
            if f.read() != text:
                print("api_reference: %s is stale; run scripts/api_reference.py --binary %s" % (args.out, args.binary),
                      file=sys.stderr)
                return 1
        return 0
    with open(args.out, "w") as f:
        f.write(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
