"""python3 -m ttvision_client listen [--url URL] [--topics ball,stroke] [--seconds S] [--summary]

Prints the stream, one line per message on a terminal; a JSON summary (counts per kind and the
last message of each) when piped or with --summary.
"""

import argparse
import asyncio
import json
import os
import sys
import time

from google.protobuf import json_format

from .client import Client


async def _listen(args):
    counts, last = {}, {}
    start = time.monotonic()
    summary_only = args.summary or not sys.stdout.isatty()
    client = Client(args.url, args.topics.split(",") if args.topics else None, args.token)

    async def run():
        async for envelope in client.messages():
            kind = envelope.WhichOneof("payload")
            counts[kind] = counts.get(kind, 0) + 1
            last[kind] = envelope
            if not summary_only:
                print(kind, envelope.seq, getattr(envelope, kind).ListFields()[:3])
    try:
        await asyncio.wait_for(run(), timeout=args.seconds)
    except asyncio.TimeoutError:
        pass
    out = {"seconds": round(time.monotonic() - start, 3), "counts": counts, "connects": client.stats.connects,
           "gaps": client.stats.gaps, "last_error": client.stats.last_error,
           "last": {k: json_format.MessageToDict(getattr(v, k)) for k, v in last.items() if k != "image"}}
    print(json.dumps(out, indent=None if summary_only else 2))


def main(argv=None):
    parser = argparse.ArgumentParser(prog="python3 -m ttvision_client", description="ttvision stream client")
    sub = parser.add_subparsers(dest="command", required=True)
    listen = sub.add_parser("listen", help="print the stream (a JSON summary when piped or --summary)")
    listen.add_argument("--url", default="ws://127.0.0.1:8080/ws")
    listen.add_argument("--topics", default="", help="e.g. ball,prediction,racket,stroke,status")
    listen.add_argument("--token", default=os.environ.get("TTVISION_TOKEN"))
    listen.add_argument("--seconds", type=float, default=10.0)
    listen.add_argument("--summary", action="store_true")
    args = parser.parse_args(argv)
    if args.command == "listen":
        asyncio.run(_listen(args))


if __name__ == "__main__":
    main()
