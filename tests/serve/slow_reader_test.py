"""NOT IN CTEST YET: it fails today (the reader falls 19 s behind and is closed after 36 s); it is
the check for the per-client flow control planned in issue 21's note (the server's own pings
measuring each client's lag, stream topics held back while it exceeds server.client_max_lag_s).

A WebSocket client that reads the default topics far slower than the server publishes them
(one message per 20 ms: 50 a second against about 280) stays connected and keeps a bounded lag.

A stream topic's queue per client is capped in bytes (server.client_queue_bytes, 1 MiB), and 1 MiB
of 150 Hz ball messages is about 45 s of them: by bytes alone, a reader at about 56 % of the rate fell 31 s behind in
77 s, its answers to the server's keep-alive pings waited behind that backlog, and the server
closed it for silence. Stream messages that waited longer than server.client_max_lag_s (2 s
here, the default) in the server's queue are now dropped, but such a reader's backlog sits in the
socket buffers and the client library's own, out of the queue's reach.

The reader keeps its socket's receive buffer small (64 KiB, as a real-time client should: Linux
autotunes an unset one up to 6 MB, where a slow application's backlog would sit beyond anything
the server can drop).

Checks (properties): the connection stays open for the whole run; after the first 10 s, every
status message the reader gets (status is never dropped, it waits its turn) is less than 8 s old
by the host clock (today: 19 s and growing); the seq numbers show the drops;
SIGTERM ends the server with 0.

    python3 tests/serve/slow_reader_test.py --binary build/bin/ttvision --proto-python build/python
"""

import argparse
import asyncio
import os
import socket
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
from liveness_test import crash_lines  # noqa: E402
from server_process import SIM_CONFIG, ServerProcess  # noqa: E402

RUN_S = 60.0
SETTLE_S = 10.0
MAX_LAG_S = 8.0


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

    server = ServerProcess(args.binary, SIM_CONFIG)
    failures = []
    lags = []  # (t since connect, lag of a status message)
    counts = {"messages": 0, "seq_gaps": 0, "closed": None}

    async def read():
        t0 = time.monotonic()
        last_seq = None
        sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 64 * 1024)  # before connect: the window
        sock.connect(("127.0.0.1", server.port))
        try:
            async with websockets.connect(server.ws, sock=sock, max_size=16 << 20, ping_interval=None) as ws:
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
    print("slow_reader_test: %s" % ("FAIL" if failures else "ok"))
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
