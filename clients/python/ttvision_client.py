"""A small client of the ttvision WebSocket stream and REST API.

Runs on Debian's python3-websockets and python3-protobuf. The message classes are generated from
proto/ by the build (<build>/python/ttvision/v1/*_pb2.py); point TTVISION_PROTO_PYTHON at that
folder when it is not ../../build/python from here.

    python3 clients/python/ttvision_client.py listen --url ws://127.0.0.1:8080/ws --seconds 5
    python3 clients/python/ttvision_client.py listen --topics ball,stroke --summary

As a library:

    async for envelope in ttvision_client.stream("ws://127.0.0.1:8080/ws", topics=["ball"]):
        print(envelope.WhichOneof("payload"), envelope.seq)
"""

import argparse
import asyncio
import json
import os
import sys
import time
import urllib.error
import urllib.request

_HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.environ.get("TTVISION_PROTO_PYTHON", os.path.join(_HERE, "..", "..", "build", "python")))

import websockets  # noqa: E402  (Debian: python3-websockets)
from ttvision.v1 import envelope_pb2  # noqa: E402  (generated from proto/)

Envelope = envelope_pb2.Envelope


async def stream(url, topics=None, token=None, max_size=16 << 20):
    """Yields decoded ttvision.v1.Envelope messages; the first is server_info."""
    if topics:
        url += ("&" if "?" in url else "?") + "topics=" + ",".join(topics)
    headers = {"Authorization": "Bearer " + token} if token else None
    async with websockets.connect(url, extra_headers=headers, max_size=max_size,
                                  open_timeout=10, ping_interval=None) as ws:
        async for frame in ws:
            if isinstance(frame, str):
                raise ValueError("the stream sends binary frames only, got text")
            envelope = Envelope()
            envelope.ParseFromString(frame)
            yield envelope


def rest(base_url, method, path, body=None, token=None, raw=None):
    """One REST call; returns (status, parsed JSON or bytes, headers)."""
    data = raw if raw is not None else (json.dumps(body).encode() if body is not None else None)
    request = urllib.request.Request(base_url + path, data=data, method=method)
    if data is not None:
        request.add_header("Content-Type", "application/json")
    if token:
        request.add_header("Authorization", "Bearer " + token)
    try:
        with urllib.request.urlopen(request, timeout=30) as response:
            payload = response.read()
            status, headers = response.status, dict(response.headers)
    except urllib.error.HTTPError as error:
        payload, status, headers = error.read(), error.code, dict(error.headers)
    if headers.get("Content-Type", "").startswith("application/json") and payload:
        return status, json.loads(payload), headers
    return status, payload, headers


async def _listen(args):
    counts, first, last = {}, {}, {}
    start = time.monotonic()
    summary_only = args.summary or not sys.stdout.isatty()
    async def run():
        async for envelope in stream(args.url, args.topics.split(",") if args.topics else None, args.token):
            kind = envelope.WhichOneof("payload")
            counts[kind] = counts.get(kind, 0) + 1
            first.setdefault(kind, envelope)
            last[kind] = envelope
            if not summary_only:
                print(kind, envelope.seq, getattr(envelope, kind).ListFields()[:3])
    try:
        await asyncio.wait_for(run(), timeout=args.seconds)
    except asyncio.TimeoutError:
        pass
    from google.protobuf import json_format
    out = {"seconds": round(time.monotonic() - start, 3), "counts": counts,
           "last": {k: json_format.MessageToDict(getattr(v, k)) for k, v in last.items()
                    if k != "image"}}
    print(json.dumps(out, indent=None if summary_only else 2))


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    listen = sub.add_parser("listen", help="print the stream (a JSON summary when piped or --summary)")
    listen.add_argument("--url", default="ws://127.0.0.1:8080/ws")
    listen.add_argument("--topics", default="", help="e.g. ball,prediction,racket,stroke,status")
    listen.add_argument("--token", default=os.environ.get("TTVISION_TOKEN"))
    listen.add_argument("--seconds", type=float, default=10.0)
    listen.add_argument("--summary", action="store_true")
    args = parser.parse_args()
    if args.command == "listen":
        asyncio.run(_listen(args))


if __name__ == "__main__":
    main()
