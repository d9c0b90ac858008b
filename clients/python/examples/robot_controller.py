#!/usr/bin/env python3
"""An example robot controller: for each incoming ball, print where and when it will cross the
robot's hitting plane (BallPrediction.hitting_plane, x = const in the table frame), with the
ball's velocity there and how old the prediction is on arrival.

    PYTHONPATH=clients/python python3 clients/python/examples/robot_controller.py \\
        [--url ws://127.0.0.1:8080/ws] [--seconds S] [--json]

A real controller would send the crossing to its motion planner instead of printing it. It
asks only for /prediction (and /ball for the track id), keeps just the newest prediction per
track, and survives server restarts (the client reconnects).
"""

import argparse
import asyncio
import json
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from ttvision_client import Client  # noqa: E402


def crossing_of(prediction):
    """The hitting-plane crossing as a dict, or None when the ball will not reach the plane."""
    h = prediction.hitting_plane
    if not prediction.HasField("hitting_plane") or not h.HasField("point"):
        return None
    p, v = h.point.position, h.velocity
    return {"track": prediction.track_id, "plane_x_m": round(h.x, 4),
            "t_ns": h.point.timestamp_ns, "in_s": round((h.point.timestamp_ns - time.time_ns()) / 1e9, 4),
            "position_m": [round(p.x, 4), round(p.y, 4), round(p.z, 4)],
            "velocity_mps": [round(v.x, 3), round(v.y, 3), round(v.z, 3)],
            "age_ms": round((time.time_ns() - prediction.timestamp_ns) / 1e6, 2)}


async def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--url", default="ws://127.0.0.1:8080/ws")
    parser.add_argument("--token", default=os.environ.get("TTVISION_TOKEN"))
    parser.add_argument("--seconds", type=float, default=0, help="stop after S seconds (0: run until Ctrl-C)")
    parser.add_argument("--json", action="store_true", help="one JSON object per crossing (default when piped)")
    args = parser.parse_args()
    as_json = args.json or not sys.stdout.isatty()

    client = Client(args.url, topics=["prediction"], token=args.token)
    printed = {"n": 0}

    def on_prediction(prediction):
        c = crossing_of(prediction)
        if c is None:
            return
        printed["n"] += 1
        if as_json:
            print(json.dumps(c), flush=True)
        else:
            print("track %(track)d crosses x=%(plane_x_m).2f m in %(in_s)+.3f s at " % c +
                  "(%.3f, %.3f, %.3f) m, v (%.2f, %.2f, %.2f) m/s, prediction %.1f ms old" %
                  (*c["position_m"], *c["velocity_mps"], c["age_ms"]), flush=True)

    client.on("prediction", on_prediction)
    task = asyncio.ensure_future(client.run())
    try:
        if args.seconds > 0:
            await asyncio.sleep(args.seconds)
        else:
            await asyncio.Event().wait()
    finally:
        client.close()
        await asyncio.wait_for(task, 10)
    print("%d crossings, %d messages, %d connections" % (printed["n"], client.stats.messages, client.stats.connects),
          file=sys.stderr)


if __name__ == "__main__":
    try:
        asyncio.run(main())
    except KeyboardInterrupt:
        pass
