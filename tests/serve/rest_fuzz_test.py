"""REST fuzz: bad input to every route of `ttvision serve` (the simulated rig, 320x256) gets a
4xx with the error body, never a 5xx, a hang or a dropped connection, and the server serves on.

Routes: every one in GET /api/openapi.json plus the known ones. Bodies: invalid JSON, JSON that is
not an object, unknown fields, every known field with the wrong type (string for a number, a
number for a string, an object for a list, a list for an object, null), numbers out of range or
not representable (1e400, -1e400, -1e9, 1e9, 1e30, 2**70, negative counts), NaN-like strings,
empty and very long strings (within the 64 KiB body limit), nested wrong types (board: "x",
placements: [1], cameras: [1]), deep nesting, and scenario "files" that are not (a directory,
/dev/null, /dev/zero: an endless file must be refused at once, not read; the server is killed
after 3 s without an answer). Paths: bad ids (.., %00, bad escapes, very long, unknown) and
methods no route has.

Each must answer 4xx with {"error": {"code": str, "message": str}}; for an unknown field or a
wrong type the message names the field (snake_case or lowerCamelCase). A case whose value may be
legitimate (null, a large finite number, a path as a scenario file) must only not be 5xx; when it
is accepted the test undoes it (stops the recording, cancels the session, restores the setting)
and lists it. Valid bodies are checked to still work (201/202/200), before and after. Afterwards
/healthz is 200, the stream still delivers ball messages, the process is alive, its stderr shows
no crash and SIGTERM ends it with 0. Prints the counts per status code.

    python3 tests/serve/rest_fuzz_test.py --binary build/bin/ttvision --proto-python build/python
"""

import argparse
import asyncio
import collections
import http.client
import json
import math
import os
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
from liveness_test import crash_lines, rig_config  # noqa: E402
from server_process import ServerProcess  # noqa: E402

MUST = "4xx"      # must answer 4xx with the error body
NO5XX = "no5xx"   # may be accepted; must not be 5xx


class Raw(str):
    """JSON text written as is (1e400, NaN, 2**70 ...)."""


def encode(value):
    if isinstance(value, Raw):
        return str(value)
    if isinstance(value, dict):
        return "{" + ",".join(json.dumps(k) + ":" + encode(v) for k, v in value.items()) + "}"
    if isinstance(value, list):
        return "[" + ",".join(encode(v) for v in value) + "]"
    return json.dumps(value)


def camel(name):
    head, *rest = name.split("_")
    return head + "".join(p[:1].upper() + p[1:] for p in rest)


# --- the bodies' fields ------------------------------------------------------------------------
# kind: string | enum | int32 | int64 | number | bool | strlist | object | objlist;
# lo/hi: the valid range (lo_open: lo itself invalid); values inside may be accepted.

def F(kind, lo=None, hi=None, lo_open=False, fields=None, required=False, enum=None, ctx=None):
    """ctx: the sibling fields under which this one matters (a ChArUco board's marker size)."""
    return {"kind": kind, "lo": lo, "hi": hi, "lo_open": lo_open, "fields": fields or {}, "required": required,
            "enum": enum, "ctx": ctx or {}}


BOARD = {"type": F("enum", enum=["checkerboard", "charuco"]), "columns": F("int32", 3, None),
         "rows": F("int32", 3, None), "square_m": F("number", 0, None, lo_open=True),
         "marker_m": F("number", 0, None, lo_open=True, ctx={"type": "charuco"}),
         "dictionary": F("string", ctx={"type": "charuco"})}
PLACEMENT = {"x_m": F("number"), "y_m": F("number"), "yaw_deg": F("number")}

# method, path -> (base body that is valid without the field under test, fields, send the token)
BODY_ROUTES = {
    ("POST", "/api/recordings"): ({"images": "none"}, {
        "images": F("enum", enum=["none", "preview", "lossless"]), "cameras": F("strlist"),
        "image_rate_hz": F("number", 0, None)}, True),
    ("POST", "/api/sim/scenario"): ({"scenario": "rally"}, {
        "scenario": F("string", required=True), "seed": F("int64", 0, None)}, True),
    ("POST", "/api/session"): ({}, {"token": F("string")}, False),
    ("POST", "/api/calibration"): ({"mode": "intrinsics"}, {
        "mode": F("enum", enum=["intrinsics", "extrinsics", "table", "full"], required=True),
        "cameras": F("strlist"), "board": F("object", fields=BOARD), "auto_capture": F("bool"),
        "intrinsics_views": F("int32", 4, None), "intrinsics_coverage": F("number", 0, 1),
        "extrinsics_views": F("int32", 1, None), "table_views": F("int32", 1, None),
        "max_rms_px": F("number", 0, None, lo_open=True), "placements": F("objlist", fields=PLACEMENT)}, True),
}

KNOWN_ROUTES = [
    ("GET", "/healthz"), ("GET", "/api/openapi.json"), ("GET", "/api/status"), ("GET", "/api/rig"),
    ("GET", "/api/config"), ("PATCH", "/api/config"), ("POST", "/api/sim/scenario"), ("GET", "/api/session"),
    ("POST", "/api/session"), ("GET", "/api/recordings"), ("POST", "/api/recordings"),
    ("GET", "/api/recordings/{id}"), ("DELETE", "/api/recordings/{id}"), ("POST", "/api/recordings/{id}/stop"),
    ("GET", "/api/calibration"), ("POST", "/api/calibration"), ("GET", "/api/calibration/{id}"),
    ("DELETE", "/api/calibration/{id}"), ("POST", "/api/calibration/{id}/capture"),
    ("POST", "/api/calibration/{id}/solve"), ("POST", "/api/calibration/{id}/apply"),
    ("POST", "/api/calibration/rollback"),
]

LONG = "x" * 60000  # the body stays under server.max_body_bytes (64 KiB); "x" * 300 is longer than a file name


def fields_from_schema(schema):
    """The fields of an OpenAPI request body schema, for routes this test does not know."""
    out = {}
    for name, s in (schema or {}).get("properties", {}).items():
        t = s.get("type")
        if t == "string":
            out[name] = F("enum", enum=s["enum"]) if "enum" in s else F("string")
        elif t == "integer":
            out[name] = F("int64", s.get("minimum"), s.get("maximum"))
        elif t == "number":
            out[name] = F("number", s.get("minimum"), s.get("maximum"))
        elif t == "boolean":
            out[name] = F("bool")
        elif t == "array":
            items = s.get("items", {})
            out[name] = F("objlist", fields=fields_from_schema(items)) if items.get("type") == "object" else F("strlist")
        elif t == "object":
            out[name] = F("object", fields=fields_from_schema(s))
    for name in (schema or {}).get("required", []):
        if name in out:
            out[name]["required"] = True
    return out


def number_cases(spec):
    """(JSON value, expectation) for a numeric field: out of range or not representable: 4xx."""
    integer = spec["kind"] in ("int32", "int64")
    lo, hi = spec["lo"], spec["hi"]
    limit = 2 ** 31 if spec["kind"] == "int32" else 2 ** 63

    def expect(v):
        if v is None or not math.isfinite(v):
            return MUST
        if integer and (v != int(v) or not -limit <= v < limit):
            return MUST
        if lo is not None and (v < lo or (spec["lo_open"] and v == lo)):
            return MUST
        if hi is not None and v > hi:
            return MUST
        return NO5XX
    cases = [(Raw("1e400"), MUST), (Raw("-1e400"), MUST), (Raw("-1e9"), expect(-1e9)), (Raw("1e9"), expect(1e9)),
             (Raw("1e30"), expect(1e30)), (Raw(str(2 ** 70)), expect(float(2 ** 70))),
             (Raw(str(-2 ** 70)), expect(-float(2 ** 70))), (-1, expect(-1)),
             ("NaN", MUST), ("Infinity", MUST), ("-Infinity", MUST), ("1e400", MUST)]
    if integer:
        cases += [(1.5, MUST), (Raw(str(2 ** 31)), expect(2 ** 31)), (0, expect(0))]
    else:
        cases += [(0, expect(0))]
    if hi is not None:
        cases.append((hi + 1, MUST))
    return cases


def field_cases(name, spec):
    """(label, value, expectation, field named in the message or None) for one field."""
    k = spec["kind"]
    out = []
    wrong = {"string": [1, 2.5, True, {}, ["x"]], "enum": [1, 2.5, True, {}, ["none"]],
             "int32": ["many", True, {}, [1]], "int64": ["many", True, {}, [1]],
             "number": ["far", True, {}, [1.0]], "bool": ["yes", 1, {}, [True]],
             "strlist": ["cam0", {}, 1, True, [1], [{}], [["cam0"]]],
             "object": ["x", [], 1, True], "objlist": [{}, "x", 1, [1], ["x"], [[]]]}[k]
    for v in wrong:
        out.append(("wrong type %s" % encode(v)[:20], v, MUST, name))
    out.append(("null", None, MUST if spec["required"] else NO5XX, None))
    if k in ("string", "enum"):
        for v in ("", LONG, "x" * 300, "no_such_value", "\u0000", "%00", "../../../../etc/passwd", "\ud800"):
            if k == "enum" or name == "token":
                exp = MUST  # not one of the names; a wrong token is 401
            elif name == "scenario":
                exp = NO5XX if v.startswith("..") or v == "\ud800" else MUST  # a scenario may be a file
            else:
                exp = NO5XX if v in ("", "\ud800") else MUST
            out.append(("value %r" % v[:24], v, exp, None))
    elif k in ("int32", "int64", "number"):
        for v, exp in number_cases(spec):
            out.append(("value %s" % encode(v)[:24], v, exp, None))
    elif k == "strlist":
        for v in ([""], ["cam9"], [LONG], ["cam0", "cam0", "nope"], [None]):
            out.append(("value %s" % encode(v)[:24], v, NO5XX if v == [None] else MUST, None))
    elif k == "object":
        for sub, subspec in spec["fields"].items():
            for label, v, exp, named in field_cases(sub, subspec):
                body = dict(subspec["ctx"])
                body[sub] = v
                out.append(("%s.%s" % (sub, label), body, exp, named))
        out.append(("unknown nested field", {"no_such_nested": 1}, MUST, "no_such_nested"))
    elif k == "objlist":
        for sub, subspec in spec["fields"].items():
            for label, v, exp, named in field_cases(sub, subspec):
                if subspec["kind"] == "number" and exp == NO5XX:
                    continue
                out.append(("[%s.%s]" % (sub, label), [{sub: v}], exp, named))
        out.append(("unknown nested field", [{"no_such_nested": 1}], MUST, "no_such_nested"))
    return out


GARBAGE = [
    ("invalid JSON {", b"{", MUST),
    ("invalid JSON unquoted", b"{images: none}", MUST),
    ("invalid JSON missing value", b'{"a": }', MUST),
    ("invalid JSON trailing comma", b'{"a": 1,}', MUST),
    ("invalid JSON NaN literal", b'{"a": NaN}', MUST),
    ("invalid JSON nul byte", b"\x00", MUST),
    ("invalid UTF-8", b'{"a": "\xff\xfe"}', MUST),
    ("JSON array", b"[]", MUST),
    ("JSON array of object", b'[{"mode": "full"}]', MUST),
    ("JSON string", b'"images"', MUST),
    ("JSON number", b"42", MUST),
    ("JSON 1e400", b"1e400", MUST),
    ("JSON true", b"true", MUST),
    ("JSON null", b"null", MUST),
    ("deep nesting", b"[" * 20000 + b"]" * 20000, MUST),
    ("deep object nesting", b'{"a":' * 8000 + b"1" + b"}" * 8000, MUST),
    ("unknown field", b'{"no_such_field": 1}', MUST),
    ("empty body", b"", NO5XX),
    ("whitespace body", b"   ", NO5XX),
]

BAD_IDS = ["nope", "does-not-exist-20260101-000000", "..", "%2e%2e", "..%2F..%2Fetc%2Fpasswd", "%00", "a%00b", "%zz",
           "%", "%FF%FE", "%F0%9F%98%80", "%5c..%5cetc", "rec%20id", "~root", "x" * 4096, ".", "-1"]
ODD_IDS = ["%2F"]  # an escaped slash: the path may be read as /api/recordings// (a listing)


class ServerDied(Exception):
    pass


class Fuzz:
    def __init__(self, server, token):
        self.server, self.token = server, token
        self.results = []  # (route, label, status, ok, why)
        self.failures = []
        self.accepted = []
        self.codes = collections.Counter()
        self.codes_per_route = collections.defaultdict(collections.Counter)

    def send(self, method, target, body=None, auth=True, content_type="application/json", timeout=15):
        conn = http.client.HTTPConnection("127.0.0.1", self.server.port, timeout=timeout)
        try:
            conn.putrequest(method, target, skip_accept_encoding=True)
            if auth:
                conn.putheader("Authorization", "Bearer " + self.token)
            if body is not None:
                conn.putheader("Content-Type", content_type)
                conn.putheader("Content-Length", str(len(body)))
            elif method in ("POST", "PATCH", "PUT"):
                conn.putheader("Content-Length", "0")
            conn.endheaders()
            if body:
                conn.send(body)
            response = conn.getresponse()
            return response.status, response.read(), None
        except (OSError, http.client.HTTPException) as error:
            return None, b"", "%s: %s" % (type(error).__name__, error)
        finally:
            conn.close()

    def case(self, route, label, method, target, body, expect, named=None, auth=True, timeout=15):
        """One request; `expect` MUST, NO5XX or a tuple of statuses. Returns (status, JSON or None)."""
        raw = body if isinstance(body, (bytes, type(None))) else encode(body).encode("utf-8", "surrogatepass")
        t0 = time.monotonic()
        status, data, error = self.send(method, target, raw, auth, timeout=timeout)
        elapsed = time.monotonic() - t0
        self.codes[status] += 1
        self.codes_per_route[route][status] += 1
        reply = None
        try:
            reply = json.loads(data) if data else None
        except ValueError:
            pass
        why = []
        shown = "%s %s %s" % (method, target[:80], (raw or b"")[:120])
        if error:
            why.append("no answer (%s)" % error)
        elif status >= 500:
            why.append("%d" % status)
        elif expect == MUST and not 400 <= status < 500:
            why.append("%d, expected 4xx" % status)
        elif isinstance(expect, tuple) and status not in expect:
            why.append("%d, expected %s" % (status, "/".join(map(str, expect))))
        if status is not None and status >= 400:
            e = reply.get("error") if isinstance(reply, dict) else None
            if not (isinstance(e, dict) and isinstance(e.get("code"), str) and isinstance(e.get("message"), str)):
                why.append("error body is not {error: {code, message}}: %r" % data[:120])
            elif named and 400 <= status < 500 and named not in e["message"] and camel(named) not in e["message"]:
                why.append("message does not name %s: %r" % (named, e["message"][:160]))
        if elapsed > 5.0:
            why.append("took %.1f s" % elapsed)
        if why:
            self.failures.append("%s: %s [%s]" % (shown, "; ".join(why), label))
        elif status is not None and status < 300 and expect in (MUST, NO5XX) and method != "GET":
            self.accepted.append("%s -> %d [%s]" % (shown, status, label))
        self.results.append((route, label, status))
        if error and self.server.process.poll() is not None:
            raise ServerDied("the server died (exit %s) on %s [%s]" % (self.server.process.returncode, shown, label))
        return status, reply

    # --- cleaning up what a tolerated case started --------------------------------------------
    def undo(self, method, path, status, reply):
        if status is None or status >= 300:
            return
        if path == "/api/recordings" and isinstance(reply, dict) and reply.get("id"):
            self.stop_recording(reply["id"])
        elif path == "/api/calibration" and isinstance(reply, dict) and reply.get("id"):
            self.send("DELETE", "/api/calibration/" + reply["id"])
        elif path == "/api/config":
            self.send("PATCH", "/api/config", json.dumps(
                {"ball": {"detector": {"min_score": 0.12}, "tracker": {"forecast": {"hitting_plane_x": 1.5}}},
                 "log_level": "warning"}).encode())

    def stop_recording(self, rid, timeout=15.0):
        status, data, _ = self.send("POST", "/api/recordings/%s/stop" % rid)
        deadline = time.monotonic() + timeout
        while status == 202 and time.monotonic() < deadline:
            _, listing, _ = self.send("GET", "/api/recordings", auth=False)
            states = {r["id"]: r["state"] for r in json.loads(listing).get("recordings", [])}
            if states.get(rid) not in ("RECORDING_STATE_RECORDING", "RECORDING_STATE_STOPPING"):
                return states.get(rid)
            time.sleep(0.1)
        return status


def routes_of(openapi):
    routes, bodies = list(KNOWN_ROUTES), {}
    for path, item in (openapi.get("paths") or {}).items():
        for method, op in item.items():
            key = (method.upper(), path)
            if key not in routes:
                routes.append(key)
            schema = (((op.get("requestBody") or {}).get("content") or {}).get("application/json") or {}).get("schema")
            if schema:
                bodies[key] = schema
    return routes, bodies


def stream_balls(ws_url, seconds):
    import websockets
    from ttvision.v1 import envelope_pb2

    async def run():
        n, bad = 0, 0
        async with websockets.connect(ws_url + "?topics=ball", max_size=16 << 20, open_timeout=10) as ws:
            end = time.monotonic() + seconds
            while time.monotonic() < end:
                try:
                    frame = await asyncio.wait_for(ws.recv(), max(0.01, end - time.monotonic()))
                except asyncio.TimeoutError:
                    break
                e = envelope_pb2.Envelope()
                try:
                    e.ParseFromString(frame)
                except Exception:
                    bad += 1
                    continue
                n += e.WhichOneof("payload") == "ball"
        return n, bad
    return asyncio.run(run())


def valid_checks(fz, label):
    """Valid bodies still work: the server does not refuse everything."""
    r = "valid " + label
    fz.case("POST /api/session", r, "POST", "/api/session", {"token": fz.token}, (200,), auth=False)
    status, rec = fz.case("POST /api/recordings", r, "POST", "/api/recordings",
                          {"images": "none", "cameras": ["cam0"], "image_rate_hz": 0}, (201,))
    if status == 201:
        rid = rec["id"]
        status, stopped = fz.case("POST /api/recordings/{id}/stop", r, "POST", "/api/recordings/%s/stop" % rid, None,
                                  (200, 202))
        if status == 202:
            fz.stop_recording(rid)
        fz.case("GET /api/recordings/{id}", r, "GET", "/api/recordings/" + rid, None, (200,), auth=False)
        fz.case("POST /api/recordings/{id}/stop", r + " (stopped)", "POST", "/api/recordings/%s/stop" % rid, None, NO5XX)
        fz.case("DELETE /api/recordings/{id}", r, "DELETE", "/api/recordings/" + rid, None, (204,))
        fz.case("GET /api/recordings/{id}", r + " (deleted)", "GET", "/api/recordings/" + rid, None, (404,))
    full = {"mode": "intrinsics", "cameras": ["cam0"], "auto_capture": False,
            "board": {"type": "checkerboard", "columns": 10, "rows": 7, "square_m": 0.06},
            "intrinsics_views": 6, "intrinsics_coverage": 0.3, "extrinsics_views": 6, "table_views": 1,
            "max_rms_px": 1.0, "placements": [{"x_m": -0.685, "y_m": 0.0, "yaw_deg": 0}]}
    for body in (full, {"mode": "intrinsics", "autoCapture": False, "intrinsicsViews": 6}):
        status, p = fz.case("POST /api/calibration", r, "POST", "/api/calibration", body, (201,))
        if status == 201:
            sid = p["id"]
            fz.case("POST /api/calibration/{id}/capture", r, "POST", "/api/calibration/%s/capture" % sid, None, (202,))
            fz.case("GET /api/calibration/{id}", r, "GET", "/api/calibration/" + sid, None, (200,), auth=False)
            fz.case("DELETE /api/calibration/{id}", r, "DELETE", "/api/calibration/" + sid, None, (200,))
    fz.case("PATCH /api/config", r, "PATCH", "/api/config",
            {"ball": {"tracker": {"forecast": {"hitting_plane_x": 1.5}}, "detector": {"min_score": 0.12}}}, (200,))
    fz.case("POST /api/sim/scenario", r, "POST", "/api/sim/scenario", {"scenario": "rally", "seed": 1}, (202,))
    for path in ("/healthz", "/api/status", "/api/rig", "/api/config", "/api/calibration", "/api/recordings",
                 "/api/session", "/api/openapi.json"):
        fz.case("GET " + path, r, "GET", path, None, (200,), auth=False)


def config_cases():
    """(label, body, expectation, field to name) for PATCH /api/config."""
    hp = lambda v: {"ball": {"tracker": {"forecast": {"hitting_plane_x": v}}}}  # noqa: E731
    ms = lambda v: {"ball": {"detector": {"min_score": v}}}  # noqa: E731
    cases = [
        ("hitting plane -1e9", hp(Raw("-1e9")), (400,), None),
        ("hitting plane 1e400", hp(Raw("1e400")), (400,), None),
        ("hitting plane -1e400", hp(Raw("-1e400")), (400,), None),
        ("hitting plane NaN", hp("NaN"), MUST, None),
        ("hitting plane Infinity", hp("Infinity"), MUST, None),
        ("hitting plane 1e30", hp(Raw("1e30")), MUST, None),
        ("hitting plane 1e9", hp(Raw("1e9")), NO5XX, None),
        ("hitting plane 2**70", hp(Raw(str(2 ** 70))), NO5XX, None),
        ("hitting plane null", hp(None), NO5XX, None),
        ("hitting plane empty string", hp(""), MUST, "hitting_plane_x"),
        ("hitting plane long string", hp(LONG), MUST, "hitting_plane_x"),
        ("unknown detector key", {"ball": {"detector": {"no_such_key": 1}}}, (400,), "no_such_key"),
        ("unknown section", {"no_such_section": {"a": 1}}, (400,), "no_such_section"),
        ("unknown top-level scalar", {"no_such_key": 1}, (400,), "no_such_key"),
        ("unknown forecast key", {"ball": {"tracker": {"forecast": {"hitting_plane_x": 1.5, "no_such_key2": 1}}}},
         (400,), "no_such_key2"),
        ("not live: server.port", {"server": {"port": 1}}, (409,), "server.port"),
        ("not live: source.seed", {"source": {"seed": 3}}, (409,), "source.seed"),
        ("not live: source.type", {"source": {"type": "dataset"}}, (409,), "source.type"),
        ("not live: server.port string", {"server": {"port": "x"}}, MUST, None),
        ("min_score -1e9", ms(Raw("-1e9")), NO5XX, None),
        ("min_score 1e400", ms(Raw("1e400")), (400,), None),
        ("min_score NaN", ms("NaN"), MUST, None),
        ("log_level number", {"log_level": 5}, MUST, "log_level"),
        ("log_level unknown", {"log_level": "loud"}, MUST, "log_level"),
        ("log_level long", {"log_level": LONG}, MUST, "log_level"),
        ("cameras list", {"cameras": []}, MUST, "cameras"),
        ("cameras string", {"cameras": "cam0"}, MUST, "cameras"),
        ("cameras unknown camera", {"cameras": {"cam9": {"exposure_s": 0.002}}}, MUST, "cam9"),
        ("cameras exposure string", {"cameras": {"cam0": {"exposure_s": "x"}}}, MUST, None),
        ("cameras exposure 1e400", {"cameras": {"cam0": {"exposure_s": Raw("1e400")}}}, MUST, None),
        ("cameras exposure -1", {"cameras": {"cam0": {"exposure_s": -1}}}, MUST, None),
        ("cameras unknown setting", {"cameras": {"cam0": {"no_such_setting": 1}}}, MUST, None),
        ("cameras setting null", {"cameras": {"cam0": None}}, MUST, None),
    ]
    for label, v in (("string", "x"), ("number", 1), ("list", [1]), ("true", True)):
        cases.append(("ball %s" % label, {"ball": v}, MUST, "ball"))
        cases.append(("ball.detector %s" % label, {"ball": {"detector": v}}, MUST, "detector"))
        cases.append(("ball.tracker.forecast %s" % label, {"ball": {"tracker": {"forecast": v}}}, MUST, "forecast"))
    for label, v in (("string", "far"), ("true", True), ("object", {}), ("list", [1.4])):
        cases.append(("hitting plane %s" % label, hp(v), (400,), "hitting_plane_x"))
        cases.append(("min_score %s" % label, ms(v), (400,), "min_score"))
    return cases


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--binary", required=True)
    parser.add_argument("--proto-python", required=True)
    args = parser.parse_args()
    sys.path.insert(0, args.proto_python)

    server = ServerProcess(args.binary, rig_config(320, 256, 150))
    fz = Fuzz(server, server.token)
    failures = []
    try:
        time.sleep(1.0)
        valid_checks(fz, "before")
        if fz.failures:
            failures.append("valid requests refused before the fuzz")
        status, doc, _ = fz.send("GET", "/api/openapi.json", auth=False)
        openapi = json.loads(doc) if status == 200 else {}
        routes, schemas = routes_of(openapi)

        # A session that is not collecting and an active one, for the id routes.
        _, data, _ = fz.send("POST", "/api/calibration", b'{"mode": "intrinsics", "auto_capture": false}')
        cancelled = json.loads(data).get("id", "nope")
        fz.send("DELETE", "/api/calibration/" + cancelled)

        for method, path in routes:
            route = "%s %s" % (method, path)
            # Bodies.
            if (method, path) == ("PATCH", "/api/config"):
                for label, body, expect, named in config_cases():
                    status, reply = fz.case(route, label, method, path, body, expect, named)
                    fz.undo(method, path, status, reply)
            if (method, path) in BODY_ROUTES or (method, path) in schemas:
                base, fields, auth = BODY_ROUTES.get((method, path), ({}, fields_from_schema(schemas.get((method, path))), True))
                for name, spec in fields_from_schema(schemas.get((method, path))).items():
                    fields.setdefault(name, spec)  # a field the server documents and this test does not know yet
                for name, spec in fields.items():
                    for label, value, expect, named in field_cases(name, spec):
                        body = dict(base)
                        body[name] = value
                        status, reply = fz.case(route, "%s %s" % (name, label), method, path, body, expect, named, auth)
                        fz.undo(method, path, status, reply)
                for label, value in (("unknown field", 1), ("unknown field null", None), ("unknown field object", {})):
                    body = dict(base)
                    body["no_such_field"] = value
                    status, reply = fz.case(route, label, method, path, body, MUST, "no_such_field", auth)
                    fz.undo(method, path, status, reply)
                # camelCase and snake_case of an unknown name; a known name with different case.
                body = dict(base)
                body["NoSuchField"] = 1
                fz.case(route, "unknown CamelCase field", method, path, body, MUST, "NoSuchField", auth)
            # Garbage bodies, to every route (with a bad id where it has one).
            target = path.replace("{id}", "nope")
            has_body = (method, path) in BODY_ROUTES or (method, path) in schemas
            for label, raw, expect in GARBAGE:
                if not has_body:
                    expect = MUST if "{id}" in path else NO5XX
                auth = (method, path) != ("POST", "/api/session")
                status, reply = fz.case(route, label, method, target, raw, expect, None, auth)
                if "{id}" not in path:
                    fz.undo(method, path, status, reply)
            # Bad ids.
            if "{id}" in path:
                for bad in BAD_IDS:
                    fz.case(route, "id %r" % bad[:20], method, path.replace("{id}", bad), None, MUST)
                for odd in ODD_IDS:
                    fz.case(route, "id %r" % odd, method, path.replace("{id}", odd), None, NO5XX)
                if path.startswith("/api/calibration/{id}") and method == "POST":
                    fz.case(route, "cancelled session", method, path.replace("{id}", cancelled), None, MUST)
            # A method no route has.
            fz.case(route, "method PUT", "PUT", path.replace("{id}", "nope"), b"{}", MUST)
        fz.case("TRACE /api/status", "method TRACE", "TRACE", "/api/status", None, MUST)
        fz.case("GET /api/nothing", "unknown route", "GET", "/api/nothing", None, MUST, auth=False)
        fz.case("GET /api/status?x", "odd query", "GET", "/api/status?%zz=%00&a=" + "b" * 4000, None, NO5XX)
        # Scenario files that are not files: a directory, an empty device, an endless one (it
        # must be refused at once, not read into memory: on no answer the server is killed).
        for path, expect in (("/", NO5XX), ("/dev/null", NO5XX), ("/dev/zero", MUST)):
            status, _ = fz.case("POST /api/sim/scenario", "scenario file %s" % path, "POST", "/api/sim/scenario",
                                {"scenario": path}, expect, timeout=3)
            if status is None and server.process.poll() is None:
                rss = server.rss_kib() // 1024
                server.process.kill()
                raise ServerDied("no answer in 3 s to POST /api/sim/scenario {\"scenario\": \"%s\"} (server RSS %d MiB): "
                                 "killed" % (path, rss))

        # After the storm.
        before = len(fz.failures)
        valid_checks(fz, "after")
        if len(fz.failures) > before:
            failures.append("valid requests refused after the fuzz")
        time.sleep(1.0)
        status, data, error = fz.send("GET", "/healthz", auth=False)
        if status != 200:
            failures.append("/healthz after the fuzz: %s %s" % (status, error or data[:100]))
        balls, bad = stream_balls(server.ws, 5.0)
        print("after the fuzz: %d ball messages in 5 s, %d undecodable" % (balls, bad), file=sys.stderr)
        if balls < 20:
            failures.append("the stream delivered only %d ball messages in 5 s after the fuzz" % balls)
        if bad:
            failures.append("%d stream messages did not decode" % bad)
        if server.process.poll() is not None:
            failures.append("the server exited with %s" % server.process.returncode)
        crashes = crash_lines(server)
        if crashes:
            failures.append("server stderr: %s" % crashes[:5])

        # Summary.
        print("==== REST fuzz: %d requests over %d routes ====" % (len(fz.results), len(routes)), file=sys.stderr)
        print("status codes: %s" % {str(k): v for k, v in sorted(fz.codes.items(), key=lambda kv: str(kv[0]))},
              file=sys.stderr)
        for route in sorted(fz.codes_per_route):
            c = fz.codes_per_route[route]
            print("  %-40s %s" % (route, {str(k): v for k, v in sorted(c.items(), key=lambda kv: str(kv[0]))}),
                  file=sys.stderr)
        if fz.accepted:
            print("accepted (tolerated values; undone): %d" % len(fz.accepted), file=sys.stderr)
            for line in fz.accepted[:60]:
                print("  " + line, file=sys.stderr)
        failures += fz.failures
    except ServerDied as died:
        failures += fz.failures
        failures.insert(0, str(died))
    finally:
        code = server.stop()
        if code != 0:
            failures.insert(0, "serve exited with %s: %s" % (code, "".join(line[:300] for line in server.errors[-20:]).strip()))
    if failures:
        print("FAILED (%d):\n  " % len(failures) + "\n  ".join(f[:400] for f in failures[:80])
              + ("\n  ... %d more" % (len(failures) - 80) if len(failures) > 80 else ""), file=sys.stderr)
        sys.exit(1)
    print("ok", file=sys.stderr)


if __name__ == "__main__":
    main()
