#!/usr/bin/env python3
"""Regenerates the seed corpora tests/fuzz/corpus/NAME from real outputs of the ttvision binary
(a tiny simulated dataset, a predict run, a recording of a live server) and the test fixtures.
Inputs found by fuzzing (crashes fixed, kept as regressions) live beside the seeds as
corpus/NAME/finding-*; this script leaves them alone.

    /usr/bin/python3 tests/fuzz/make_seeds.py --binary build/bin/ttvision
"""

import argparse
import glob
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
import urllib.request

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
CUT = b"\n--8<--\n"
sys.path.insert(0, os.path.join(ROOT, "tests", "serve"))
from server_process import free_port  # noqa: E402


def put(name, seed, data):
    folder = os.path.join(HERE, "corpus", name)
    os.makedirs(folder, exist_ok=True)
    with open(os.path.join(folder, "seed-" + seed), "wb") as f:
        f.write(data if isinstance(data, bytes) else data.encode())


def read(path, limit=None):
    with open(path, "rb") as f:
        data = f.read()
    return data if limit is None else data[:limit]


def head_lines(path, n):
    with open(path, "rb") as f:
        return b"".join(f.readline() for _ in range(n))


def record_mcap(binary, work):
    """A one-second recording of a live server's tiny simulated rig."""
    port = free_port()
    config = os.path.join(work, "serve.yaml")
    with open(config, "w") as f:
        f.write("log_level: warning\nserver: {port: %d, token: seed, recordings_dir: %s/rec, "
                "web_root: %s/web, preview_rate_hz: 2}\nsource: {type: sim, image_width: 160, "
                "image_height: 128, frame_rate: 20}\ncalibration: {file: %s/cal/rig.yaml}\n"
                % (port, work, work, work))
    server = subprocess.Popen([binary, "serve", "--config", config], cwd=ROOT,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        base = "http://127.0.0.1:%d" % port
        for _ in range(100):
            try:
                urllib.request.urlopen(base + "/healthz", timeout=1)
                break
            except OSError:
                time.sleep(0.1)
        headers = {"Authorization": "Bearer seed", "Content-Type": "application/json"}
        start = urllib.request.Request(base + "/api/recordings", data=b'{"images": "preview"}',
                                       headers=headers, method="POST")
        rec = json.load(urllib.request.urlopen(start, timeout=10))
        time.sleep(1.0)
        stop = urllib.request.Request(base + "/api/recordings/%s/stop" % rec["id"], data=b"{}",
                                      headers=headers, method="POST")
        urllib.request.urlopen(stop, timeout=30)
        time.sleep(0.5)
    finally:
        server.terminate()
        server.wait(timeout=30)
    return glob.glob(os.path.join(work, "rec", "*.mcap"))[0]


def http(method, target, body=None, token=True, extra=""):
    lines = ["%s %s HTTP/1.1" % (method, target), "Host: 127.0.0.1"]
    if token:
        lines.append("Authorization: Bearer fuzz-token")
    if body is not None:
        lines += ["Content-Type: application/json", "Content-Length: %d" % len(body)]
    if extra:
        lines.append(extra)
    return ("\r\n".join(lines) + "\r\n\r\n" + (body or "")).encode()


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--binary", default=os.path.join(ROOT, "build/bin/ttvision"))
    args = parser.parse_args()
    binary = os.path.abspath(args.binary)
    for folder in glob.glob(os.path.join(HERE, "corpus", "*", "seed-*")):
        os.remove(folder)
    work = tempfile.mkdtemp(prefix="ttv-seeds-")
    try:
        # Configuration files.
        put("app_config", "default", read(os.path.join(ROOT, "config/ttvision.yaml")))
        for path in sorted(glob.glob(os.path.join(ROOT, "tests/fixtures/config/*.yaml"))):
            put("app_config", os.path.basename(path), read(path))
        put("rig_yaml", "two_cameras", read(os.path.join(ROOT, "tests/fixtures/rig/two_cameras.yaml")))
        for path in sorted(glob.glob(os.path.join(ROOT, "tests/fixtures/kalibr/*.yaml"))):
            put("kalibr_camchain", os.path.basename(path), read(path))
        put("kalibr_camchain", "flow-two",
            "cam0: {camera_model: pinhole, distortion_model: none, intrinsics: [800, 810, 320, 240], resolution: [640, 480]}\n"
            "cam1: {camera_model: pinhole, distortion_model: radtan, distortion_coeffs: [0.1, -0.01, 0.001, 0], "
            "intrinsics: [800, 800, 320, 240], resolution: [640, 480], "
            "T_cn_cnm1: [[1, 0, 0, -0.2], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]}\n")

        # A tiny simulated dataset.
        dataset = os.path.join(work, "ds")
        subprocess.run([binary, "simulate", "--scenario", "rally", "--duration", "0.1", "--size",
                        "160x128", "--out", dataset], check=True, stdout=subprocess.DEVNULL)
        rig = read(os.path.join(dataset, "rig.yaml"))
        put("rig_yaml", "simulated", rig)
        put("dataset", "simulated", rig + CUT + head_lines(os.path.join(dataset, "frames.csv"), 6))
        put("dataset", "builtin_rig", CUT + b"frame,timestamp_ns,cam0,cam1\n0,0,cam0/000000.png,cam1/000000.png\n")
        put("truth_jsonl", "simulated", rig + CUT + head_lines(os.path.join(dataset, "truth.jsonl"), 4))

        # predict: observations in, Envelope JSONL out (the results format).
        rows = ["t,x,y,z"]
        x, y, z, vx, vy, vz = 1.2, 0.0, 0.3, -5.5, -0.2, 0.4
        for i in range(40):
            t = 1.0 + i / 150.0
            rows.append("%.6f,%.5f,%.5f,%.5f" % (t, x + vx * i / 150.0, y + vy * i / 150.0,
                                                 z + vz * i / 150.0 - 4.9 * (i / 150.0) ** 2))
        csv = "\n".join(rows) + "\n"
        put("predict_csv", "flight", b"\x00" + csv.encode())
        put("predict_csv", "strict_bad_row", b"\x01" + (csv + "1.5,x,0,0\n").encode())
        obs = os.path.join(work, "obs.csv")
        with open(obs, "w") as f:
            f.write(csv)
        out = os.path.join(work, "p.jsonl")
        subprocess.run([binary, "predict", "--observations", obs, "--out", out], check=True,
                       stdout=subprocess.DEVNULL)
        put("results_jsonl", "predict", head_lines(out, 3))
        index = {"trajectories": [{"name": "a", "spin": [0, -150, 0],
                                   "bounces": [{"t": 1.2, "position": [0.1, 0, 0.02], "refined": True}]}]}
        put("flight_set", "one_flight", json.dumps(index).encode() + CUT + csv.encode())
        put("tracker_options", "options", b"drag_kd: 4.8e-4\nspin_window: 30\nforecast:\n  path_horizon_s: 1.0\n"
            + CUT + b"bounce_model: linear\nlinear: {kx: 0.78, ky: 0.63, kz: 0.78, bx: 0.14, bz: 0.18}\n")

        # Poses: a swing's 40 poses.
        poses = ["t,x,y,z,nx,ny,nz"]
        for i in range(40):
            poses.append("%.6f,%.4f,0.1,0.2,0,0.6,0.8" % (i / 150.0, 1.5 - 0.02 * i))
        put("pose_csv", "swing", "\n".join(poses) + "\n")
        for name in ("strokes_pose.bin", "strokes_gate.bin"):
            put("stroke_model", name, read(os.path.join(ROOT, "config/models", name)))

        # OpenCV's stereo_calib output: its sample intrinsics and an extrinsics file.
        intrinsics = "/usr/share/doc/opencv-doc/examples/data/intrinsics.yml"
        if os.path.exists(intrinsics):
            extrinsics = ("%YAML:1.0\nR: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n"
                          "   data: [ 1., 0., 0., 0., 1., 0., 0., 0., 1. ]\nT: !!opencv-matrix\n"
                          "   rows: 3\n   cols: 1\n   dt: d\n   data: [ -3.3, 0.02, 0.01 ]\n")
            put("stereo_calib", "sample", read(intrinsics) + CUT + extrinsics.encode())

        # A recording, whole and cut short (the reader's recovery).
        mcap = read(record_mcap(binary, work))
        put("mcap", "recording", mcap)
        put("mcap", "cut_short", mcap[: len(mcap) // 2])

        # HTTP: one request per route (with the token), and some without it.
        scenario = '{"scenario": "serve"}'
        for i, request in enumerate([
                http("GET", "/healthz", token=False),
                http("GET", "/api/status", token=False),
                http("GET", "/api/openapi.json", token=False),
                http("GET", "/api/config"),
                http("PATCH", "/api/config", '{"ball": {"roi": false}}'),
                http("GET", "/api/rig"),
                http("POST", "/api/sim/scenario", scenario),
                http("GET", "/api/session", token=False),
                http("POST", "/api/session", '{"token": "fuzz-token"}', token=False),
                http("GET", "/api/recordings"),
                http("POST", "/api/recordings", '{"images": "preview", "cameras": ["cam0"]}'),
                http("POST", "/api/recordings/@ID@/stop", "{}"),
                http("GET", "/api/recordings/@ID@", extra="Range: bytes=0-99"),
                http("DELETE", "/api/recordings/@ID@"),
                http("POST", "/api/calibration", '{"mode": "intrinsics", "board": {"type": "checkerboard", "columns": 9, "rows": 6, "square_m": 0.025}}'),
                http("GET", "/api/calibration"),
                http("POST", "/api/calibration/rollback", "{}"),
                http("GET", "/api/calibration/@ID@"),
                http("POST", "/api/calibration/@ID@/capture", "{}"),
                http("POST", "/api/calibration/@ID@/solve", "{}"),
                http("POST", "/api/calibration/@ID@/apply", "{}"),
                http("DELETE", "/api/calibration/@ID@"),
                http("POST", "/api/recordings", '{"images": "preview"}', token=False),
                http("GET", "/ws", token=False, extra="Upgrade: websocket\r\nConnection: Upgrade\r\n"
                     "Sec-WebSocket-Version: 13\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ=="),
                http("GET", "/index.html?x=%41%42", token=False),
                http("GET", "/healthz", token=False) + http("GET", "/api/rig", token=False),
                http("POST", "/api/sim/outage", '{"camera": "cam1", "seconds": 0.5}'),
                http("GET", "/foxglove", token=False, extra="Upgrade: websocket\r\nConnection: Upgrade\r\n"
                     "Sec-WebSocket-Version: 13\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n"
                     "Sec-WebSocket-Protocol: foxglove.websocket.v1")]):
            put("http_server", "%02d" % i, request)

        for i, message in enumerate([b'\x01{"topics": ["ball", "racket"]}', b'\x01{"topics": "ball,stroke"}',
                                     b'\x01{"topics": ["nope"]}', b'\x00{"topics": "ball"}',
                                     b'\x01{"op": "subscribe", "subscriptions": [{"id": 1, "channelId": 3}]}',
                                     b'\x01{"op": "unsubscribe", "subscriptionIds": [1, 2]}',
                                     b'\x01{"op": "getParameters", "parameterNames": []}']):
            put("ws_subscribe", "%02d" % i, message)
        for i, name in enumerate([b"20261221-101500", b"../etc/passwd", b"a%2Fb", b"x=1&y=%20z", b"calib_slot-1"]):
            put("request_names", "%02d" % i, name)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    for folder in sorted(glob.glob(os.path.join(HERE, "corpus", "*"))):
        files = os.listdir(folder)
        print("%-16s %3d files, %7d bytes" % (os.path.basename(folder), len(files),
                                              sum(os.path.getsize(os.path.join(folder, f)) for f in files)))


if __name__ == "__main__":
    main()
