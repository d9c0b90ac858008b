"""A WebSocket client that reads the default topics far slower than the server publishes them
(one message per 20 ms: 50 a second against about 280) stays connected and keeps a bounded lag.

Why it needs the server's flow control: a slow reader's backlog sits mostly in the socket buffers
(Linux autotunes a receive buffer up to 6 MB) and in the client library's own queue, out of reach
of anything the server drops from its own queue. Before the flow control, such a reader fell 19 s
behind in 30 s, its answers to the keep-alive pings waited behind the backlog, and the server
closed it for silence after 36 s. Now the server pings every client every 0.1 s, learns from the
answers what it has read and how fast it reads, and holds its stream topics back while what it
has not read would take more than half of server.client_max_lag_s (2 s) to read
(net/flow_control.h).

The reader uses a default socket (its receive buffer autotuned), as most clients do.

Checks (properties): the connection stays open for the whole run; after the first 10 s, every
status message the reader gets (status is never dropped, it waits its turn) is less than 4 s old
by the host clock (twice the lag limit); the seq numbers show the drops; SIGTERM ends the server
with 0.

    python3 tests/serve/slow_reader_test.py --binary build/bin/ttvision --proto-python build/python
"""

import argparse
import asyncio
import os
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
from liveness_test import crash_lines  # noqa: E402
from server_process import SIM_CONFIG, ServerProcess  # noqa: E402

RUN_S = 60.0
SETTLE_S = 10.0
MAX_LAG_S = 4.0


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--binary", required=True)
    parser.add_argument("--proto-python", required=True)
    parser.add_argument("--seconds", type=float, default=RUN_S)
    parser.add_argument("--per-message-s", type=float, default=0.02)
    args = parser.parse_args()
    sys.path.insert(0, args.proto_python)
    import websockets
    from ttvision.v1 import envelope_pb2

    server = ServerProcess(args.binary, SIM_CONFIG.replace("log_level: warning", "log_level: info"))
    failures = []
    lags = []  # (t since connect, lag of a status message)
    counts = {"messages": 0, "seq_gaps": 0, "closed": None}

    async def read():
        t0 = time.monotonic()
        last_seq = None
        try:
            async with websockets.connect(server.ws, max_size=16 << 20, ping_interval=None) as ws:
                while time.monotonic() - t0 < args.seconds:
                    frame = await asyncio.wait_for(ws.recv(), 10)
                    e = envelope_pb2.Envelope()
                    e.ParseFromString(frame)
                    counts["messages"] += 1
                    if last_seq is not None and e.seq > last_seq + 1:
                        counts["seq_gaps"] += 1
                    last_seq = e.seq
                    if e.WhichOneof("payload") == "status":
                        lags.append((time.monotonic() - t0, time.time() - e.status.timestamp_ns * 1e-9))
                    await asyncio.sleep(args.per_message_s)  # a slow consumer
        except Exception as error:  # noqa: BLE001 - any end of the connection is the finding
            counts["closed"] = "%s after %.1f s: %s" % (type(error).__name__, time.monotonic() - t0, error)

    asyncio.run(read())
    code = server.stop()
    crashes = crash_lines(server)
    settled = [lag for t, lag in lags if t >= SETTLE_S]
    worst = max(settled) if settled else None
    print("messages %d, seq gaps %d, status messages %d, lag after %.0f s: max %s s, last %s s" % (
        counts["messages"], counts["seq_gaps"], len(lags), SETTLE_S,
        "%.2f" % worst if worst is not None else "-", "%.2f" % settled[-1] if settled else "-"))
    if counts["closed"]:
        failures.append("the slow reader was disconnected: " + counts["closed"])
    if not settled:
        failures.append("no status message reached the reader after %.0f s" % SETTLE_S)
    elif worst >= MAX_LAG_S:
        failures.append("a status message was %.1f s old when read (limit %.0f s): the lag grows" % (worst, MAX_LAG_S))
    if counts["seq_gaps"] == 0:
        failures.append("no seq gap: the reader was not slower than the stream, nothing was tested")
    if code != 0:
        failures.append("exit code %s" % code)
    if crashes:
        failures.append("crash lines: %s" % crashes[:3])
    for f in failures:
        print("FAIL:", f)
    if failures:
        print("server log (last lines):\n" + "".join((server.lines + server.errors)[-30:]))
    print("slow_reader_test: %s" % ("FAIL" if failures else "ok"))
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
