"""Network faults against a running `ttvision serve` (the simulated rig, 320x256 at 150 fps) while
a robot controller streams ball,prediction in its own process. One phase per fault:

  storm      1000 WebSocket connections opened (100 at a time) and dropped, half of them
             without a close frame;
  flood      one client sends 10 000 messages a second for 3 s (subscriptions), then a binary
             message, which closes it;
  slowloris  twice server.max_connections (64 here) slow HTTP clients, each sending a byte of
             its headers every second, while a client polls /healthz;
  oversized  a 20 KiB header (the limit is 16 KiB), a 1 MiB body announced, 50 malformed
             requests.

Checks (properties that hold on a busy two-core machine, no rates): during and after every
phase /healthz answers 200 within 5 s; the robot's stream goes on (ball messages in every phase,
no gap over 1 s within a ball track); /api/status's network counters say what happened (connections
counted, open connections back to a handful after each phase, slow clients evicted or timed out
in slowloris, requests rejected in oversized, the flooding client closed); at the end the server
is alive, its stderr has no crash and SIGTERM ends it with 0. Prints each phase's figures.

    python3 tests/serve/fault_test.py --binary build/bin/ttvision --proto-python build/python
"""

import argparse
import asyncio
import json
import os
import socket
import sys
import time
import urllib.request

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
from liveness_test import RobotClient, crash_lines, rig_config  # noqa: E402
from server_process import ServerProcess  # noqa: E402

MAX_CONNECTIONS = 64
HEALTH_LIMIT_S = 5.0
GAP_LIMIT_S = 1.0
UPGRADE = ("GET /ws?topics=ball HTTP/1.1\r\nHost: 127.0.0.1\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
           "Sec-WebSocket-Version: 13\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n\r\n").encode()
CLOSE_FRAME = bytes([0x88, 0x82, 1, 2, 3, 4, 0x03 ^ 1, 0xE8 ^ 2])  # masked close, code 1000


def frame(payload, opcode=0x1):
    """A masked client frame (mask key 0: the payload unchanged)."""
    head = bytes([0x80 | opcode])
    n = len(payload)
    if n < 126:
        head += bytes([0x80 | n])
    elif n < 65536:
        head += bytes([0x80 | 126]) + n.to_bytes(2, "big")
    else:
        head += bytes([0x80 | 127]) + n.to_bytes(8, "big")
    return head + b"\0\0\0\0" + payload


def health(base):
    """(status, seconds) of GET /healthz."""
    t0 = time.monotonic()
    try:
        with urllib.request.urlopen(base + "/healthz", timeout=HEALTH_LIMIT_S + 5) as r:
            return r.status, time.monotonic() - t0
    except OSError as error:
        return str(error), time.monotonic() - t0


def network(base):
    """/api/status's network counters as ints (proto JSON writes 64-bit ones as strings)."""
    with urllib.request.urlopen(base + "/api/status", timeout=10) as r:
        return {k: int(v) for k, v in json.load(r).get("network", {}).items()}


def raw_exchange(port, request, timeout=10):
    """Sends `request` on a new connection; the first response line (b"" if none)."""
    with socket.create_connection(("127.0.0.1", port), timeout=timeout) as s:
        try:
            s.sendall(request)
        except OSError:
            pass
        data = b""
        try:
            while b"\r\n" not in data:
                chunk = s.recv(4096)
                if not chunk:
                    break
                data += chunk
        except OSError:
            pass
        return data.split(b"\r\n")[0]


async def storm(port, total=1000, concurrency=50):
    """Opens and drops `total` WebSocket connections, `concurrency` at a time. A connection the
    server refuses (at its limit while the dropped ones are still closing) is tried again, as a
    client would. Returns (opened, retries)."""
    opened = retries = 0

    async def one(i):
        nonlocal opened, retries
        for attempt in range(50):
            reader, writer = await asyncio.open_connection("127.0.0.1", port)
            writer.write(UPGRADE)
            await writer.drain()
            try:
                head = await asyncio.wait_for(reader.readuntil(b"\r\n\r\n"), 30)
            except (asyncio.IncompleteReadError, ConnectionError):
                writer.transport.abort()
                retries += 1
                await asyncio.sleep(0.05)
                continue
            assert head.startswith(b"HTTP/1.1 101"), head[:80]
            opened += 1
            if i % 2 == 0:
                writer.write(CLOSE_FRAME)
                await writer.drain()
                writer.close()
            else:
                writer.transport.abort()
            return

    for start in range(0, total, concurrency):
        await asyncio.gather(*(one(i) for i in range(start, min(total, start + concurrency))))
    return opened, retries


async def flood(port, per_second=10000, seconds=3.0):
    reader, writer = await asyncio.open_connection("127.0.0.1", port)
    writer.write(UPGRADE)
    await writer.drain()
    await asyncio.wait_for(reader.readuntil(b"\r\n\r\n"), 30)

    async def drain_reads():
        """Reads the server's frames (it streams to this client too) until its close frame."""
        try:
            while True:
                head = await reader.readexactly(2)
                n = head[1] & 0x7F
                if n == 126:
                    n = int.from_bytes(await reader.readexactly(2), "big")
                elif n == 127:
                    n = int.from_bytes(await reader.readexactly(8), "big")
                await reader.readexactly(n)
                if head[0] & 0x0F == 0x8:
                    return True
        except (OSError, asyncio.IncompleteReadError):
            return False
    draining = asyncio.ensure_future(drain_reads())
    message = frame(b'{"topics": "ball,prediction"}')
    sent, t0 = 0, time.monotonic()
    while time.monotonic() - t0 < seconds:
        batch = per_second // 100
        writer.write(message * batch)
        sent += batch
        await writer.drain()
        await asyncio.sleep(max(0.0, t0 + sent / per_second - time.monotonic()))
    writer.write(frame(b"\x01\x02", opcode=0x2))  # binary: refused, the client closed
    await writer.drain()
    try:
        closed = await asyncio.wait_for(draining, 20)
    except asyncio.TimeoutError:
        closed = False
        draining.cancel()
    writer.write(CLOSE_FRAME)
    writer.transport.abort()
    return sent, time.monotonic() - t0, closed


async def slowloris(base, port, clients, seconds):
    sockets = []
    healthy, answers = [], []

    async def slow(i):
        try:
            reader, writer = await asyncio.open_connection("127.0.0.1", port)
        except OSError:
            return
        sockets.append(writer)
        writer.write(b"GET /healthz HTTP/1.1\r\nHost: slow\r\nX-Slow-%d: " % i)
        t_end = time.monotonic() + seconds
        try:
            while time.monotonic() < t_end:
                await asyncio.sleep(1.0)
                writer.write(b"a")
                await writer.drain()
        except OSError:
            pass  # the server closed it: evicted or timed out

    async def poll():
        loop = asyncio.get_running_loop()
        t_end = time.monotonic() + seconds
        while time.monotonic() < t_end:
            await asyncio.sleep(0.5)
            status, took = await loop.run_in_executor(None, health, base)
            answers.append(took)
            healthy.append(status == 200 and took < HEALTH_LIMIT_S)

    await asyncio.gather(poll(), *(slow(i) for i in range(clients)))
    for w in sockets:
        w.transport.abort()
    return healthy, answers


def ball_gaps(records, t0, t1):
    """Ball messages received in [t0, t1], and the largest gap between consecutive messages of
    one track (non-zero track_id, the earlier not track_ended: between rallies there is no ball)."""
    balls = [r for r in records if r[3] == "ball" and t0 <= r[0] <= t1]
    gaps = [b[0] - a[0] for a, b in zip(balls, balls[1:]) if a[4] != 0 and a[4] == b[4] and not a[5]]
    return len(balls), max(gaps) if gaps else None


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--binary", required=True)
    parser.add_argument("--proto-python", required=True)
    args = parser.parse_args()

    config = rig_config(width=320, height=256, frame_rate=150)
    config = config.replace("  token: test-token\n", "  token: test-token\n  max_connections: %d\n  read_timeout_s: 4\n"
                            % MAX_CONNECTIONS)
    server = ServerProcess(args.binary, config)
    failures = []

    def check(condition, what):
        if not condition:
            failures.append(what)
        return condition

    robot = RobotClient(server.ws, args.proto_python).start()
    phases = []
    try:
        time.sleep(2.0)
        before = network(server.base)
        check(before.get("connections", 0) >= 1, "status has no network counters: %r" % before)

        def phase(name, run):
            t0 = time.monotonic()
            result = run()
            t1 = time.monotonic()
            time.sleep(1.0)  # let closes and timeouts settle
            status, took = health(server.base)
            check(status == 200 and took < HEALTH_LIMIT_S, "%s: /healthz after it: %s in %.1f s" % (name, status, took))
            n = network(server.base)
            check(n.get("openConnections", 0) <= 8, "%s: %s connections still open after it" % (name, n.get("openConnections")))
            phases.append((name, t0, t1, result, n))
            return result, n

        (opened, retries), n = phase("storm", lambda: asyncio.run(storm(server.port)))
        check(opened == 1000, "storm: %d of 1000 WebSocket connections opened (%d retries)" % (opened, retries))
        check(n.get("connections", 0) >= before.get("connections", 0) + 1000, "storm: connections not counted: %r" % n)

        (sent, took, closed), n = phase("flood", lambda: asyncio.run(flood(server.port)))
        check(closed, "flood: the client was not closed after its binary message")
        check(n.get("websocketClosed", 0) >= 1, "flood: websocket_closed not counted: %r" % n)

        (healthy, answers), n = phase("slowloris", lambda: asyncio.run(
            slowloris(server.base, server.port, 2 * MAX_CONNECTIONS, 12.0)))
        check(healthy and all(healthy), "slowloris: /healthz failed or was slow %d of %d times (%s s)"
              % (healthy.count(False), len(healthy), ", ".join("%.1f" % a for a in answers)))
        check(n.get("evicted", 0) + n.get("readTimeouts", 0) + n.get("refused", 0) >= MAX_CONNECTIONS,
              "slowloris: neither evictions nor timeouts counted: %r" % n)

        def oversized():
            lines = [raw_exchange(server.port, b"GET /healthz HTTP/1.1\r\nHost: x\r\nX-Big: " + b"a" * 20480 + b"\r\n\r\n"),
                     raw_exchange(server.port, b"POST /api/recordings HTTP/1.1\r\nHost: x\r\nAuthorization: Bearer test-token\r\n"
                                  b"Content-Type: application/json\r\nContent-Length: 1048576\r\n\r\n")]
            lines += [raw_exchange(server.port, b"GARBAGE %d\r\n\r\n" % i) for i in range(50)]
            return lines
        before_rejected = network(server.base).get("httpRejected", 0)
        lines, n = phase("oversized", oversized)
        check(lines[0].startswith(b"HTTP/1.1 431"), "oversized: a 20 KiB header got %r" % lines[0])
        check(lines[1].startswith(b"HTTP/1.1 413"), "oversized: a 1 MiB body got %r" % lines[1])
        check(all(line.startswith(b"HTTP/1.1 400") for line in lines[2:]),
              "oversized: malformed requests got %r" % sorted(set(lines[2:])))
        check(n.get("httpRejected", 0) >= before_rejected + 52, "oversized: http_rejected %s, was %s"
              % (n.get("httpRejected"), before_rejected))
        time.sleep(1.0)
    finally:
        robot.stop()
        alive = server.process.poll() is None
        crashes = crash_lines(server)
        code = server.stop()

    check(alive, "the server died")
    check(not crashes, "crash lines in stderr: %s" % crashes[:5])
    check(code == 0, "SIGTERM exit code %s" % code)
    check(not robot.errors and not robot.undecodable, "robot: %s %s" % (robot.errors[:3], robot.undecodable[:3]))
    for name, t0, t1, result, n in phases:
        count, gap = ball_gaps(robot.records, t0, t1 + 1.0)  # the phase and the second after it
        print("%-10s %5.1f s: robot %4d ball messages, largest gap %s s; network %s"
              % (name, t1 - t0, count, "%.3f" % gap if gap is not None else "-", json.dumps(n, sort_keys=True)))
        check(count > 0, "%s: the robot got no ball message" % name)
        check(gap is None or gap < GAP_LIMIT_S, "%s: the robot's stream stalled %.2f s" % (name, gap or 0))
    if failures:
        print("FAILED:\n  " + "\n  ".join(failures))
        return 1
    print("OK: every fault handled, the stream went on")
    return 0


if __name__ == "__main__":
    sys.exit(main())
