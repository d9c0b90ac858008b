"""The WebSocket stream: a client that reconnects, dispatches to callbacks, and keeps the
latest state, for asyncio (Client) and for plain threads (SyncClient).

    client = Client("ws://127.0.0.1:8080/ws", topics=["ball", "prediction"])
    client.on("prediction", lambda p: print(p.hitting_plane.point.timestamp_ns))
    await client.run()            # until client.close(); reconnects by itself

    with SyncClient(topics=["ball"]) as c:
        ball = c.wait("ball", timeout=5)
        print(c.latest.ball.position)
"""

import asyncio
import collections
import queue
import threading
import time

try:
    import websockets  # Debian: python3-websockets
except ImportError as _error:
    import sys as _sys
    raise ImportError("ttvision_client needs websockets for Python (Debian: python3-websockets); this is %s"
                      % _sys.executable) from _error

from ._proto import Envelope

# Topics as the server names them (the ?topics= query and the {"topics": [...]} message).
TOPICS = ("ball", "prediction", "racket", "stroke", "status", "calibration", "recording", "bounce", "preview",
          "observations")
DEFAULT_TOPICS = ("ball", "prediction", "racket", "stroke", "status", "calibration", "recording", "bounce")
# Envelope payload field per topic, where the two differ.
_PAYLOAD_OF_TOPIC = {"preview": "image"}


def payload_name(topic):
    """The Envelope payload field a topic's messages arrive in ("preview" -> "image")."""
    return _PAYLOAD_OF_TOPIC.get(topic, topic)


class LatestState:
    """The newest message of each kind, safe to read from any thread.

    Attributes are the payload names (ball, prediction, racket, stroke, status, calibration,
    recording, bounce, server_info), None until one arrives; `images` and `observations` are dicts by
    camera. `age(kind)` is the seconds since the newest of that kind arrived (inf if none).
    """

    _KINDS = ("server_info", "ball", "prediction", "racket", "stroke", "status", "calibration", "recording",
              "bounce")

    def __init__(self):
        self._lock = threading.Lock()
        self._values = dict.fromkeys(self._KINDS)
        self._received = {}
        self.images = {}
        self.observations = {}

    def update(self, envelope):
        kind = envelope.WhichOneof("payload")
        if kind is None:
            return
        value = getattr(envelope, kind)
        with self._lock:
            if kind == "image":
                self.images[value.camera] = value
            elif kind == "observations":
                self.observations[value.camera] = value
            else:
                self._values[kind] = value
            self._received[kind] = time.monotonic()

    def __getattr__(self, name):
        values = self.__dict__.get("_values")
        if values is not None and name in values:
            with self.__dict__["_lock"]:
                return values[name]
        raise AttributeError(name)

    def age(self, kind):
        with self._lock:
            t = self._received.get(kind)
        return time.monotonic() - t if t is not None else float("inf")


class Stats:
    def __init__(self):
        self.connects = 0        # connections opened
        self.messages = 0        # envelopes decoded
        self.gaps = 0            # messages the server dropped for this client (seq gaps)
        self.last_error = ""     # why the last connection ended or failed
        self.connected = False


class Client:
    """An asyncio client of the stream. Reconnects with a growing delay (min_backoff_s doubling
    to max_backoff_s) unless reconnect=False; `on(kind, callback)` registers a callback per
    payload kind ("ball", "prediction", "racket", "stroke", "status", "calibration",
    "recording", "bounce", "image", "observations", "server_info") that gets the payload, or "*" for
    every Envelope; coroutine callbacks are awaited. Callbacks run in the reader: keep them
    short (a slow one makes the server drop this client's oldest stream messages, which `stats.gaps` counts).
    """

    def __init__(self, url="ws://127.0.0.1:8080/ws", topics=None, token=None, reconnect=True,
                 min_backoff_s=0.5, max_backoff_s=5.0, max_size=16 << 20, open_timeout_s=10):
        self.url = url
        self.topics = list(topics) if topics else list(DEFAULT_TOPICS)
        unknown = [t for t in self.topics if t not in TOPICS]
        if unknown:
            raise ValueError("unknown topics %s (known: %s)" % (unknown, ", ".join(TOPICS)))
        self.token = token
        self.reconnect = reconnect
        self.min_backoff_s, self.max_backoff_s = min_backoff_s, max_backoff_s
        self.max_size, self.open_timeout_s = max_size, open_timeout_s
        self.latest = LatestState()
        self.stats = Stats()
        self._callbacks = collections.defaultdict(list)
        self._ws = None
        self._closed = asyncio.Event()  # bound to a loop only when first awaited

    def on(self, kind, callback):
        self._callbacks[kind].append(callback)
        return callback

    async def set_topics(self, topics):
        """Changes the topics, on the open connection too (the server's one text message)."""
        import json
        self.topics = list(topics)
        if self._ws is not None:
            await self._ws.send(json.dumps({"topics": self.topics}))

    def close(self):
        """Ends run() and messages(); call it from the client's event loop."""
        self._closed.set()
        if self._ws is not None:
            asyncio.ensure_future(self._ws.close())

    async def messages(self):
        """Yields every Envelope, across reconnects, until close(); the first of each connection
        is server_info."""
        delay = self.min_backoff_s
        while not self._closed.is_set():
            url = self.url + ("&" if "?" in self.url else "?") + "topics=" + ",".join(self.topics)
            headers = {"Authorization": "Bearer " + self.token} if self.token else None
            try:
                async with websockets.connect(url, extra_headers=headers, max_size=self.max_size,
                                              open_timeout=self.open_timeout_s, ping_interval=20,
                                              ping_timeout=20) as ws:
                    self._ws = ws
                    self.stats.connects += 1
                    self.stats.connected = True
                    delay = self.min_backoff_s
                    last_seq = None
                    async for frame in ws:
                        if isinstance(frame, str):
                            continue  # the server sends binary frames only
                        envelope = Envelope()
                        envelope.ParseFromString(frame)
                        if last_seq is not None and envelope.seq > last_seq + 1:
                            self.stats.gaps += envelope.seq - last_seq - 1
                        last_seq = envelope.seq
                        self.stats.messages += 1
                        self.latest.update(envelope)
                        yield envelope
                    self.stats.last_error = "closed by the server (%s)" % (ws.close_reason or ws.close_code)
            except (OSError, asyncio.TimeoutError, websockets.exceptions.WebSocketException) as error:
                self.stats.last_error = "%s: %s" % (type(error).__name__, error)
                if isinstance(error, websockets.exceptions.InvalidStatusCode) and error.status_code in (400, 401):
                    if not self.reconnect:
                        raise
            finally:
                self._ws = None
                self.stats.connected = False
            if not self.reconnect or self._closed.is_set():
                return
            try:
                await asyncio.wait_for(self._closed.wait(), timeout=delay)
            except asyncio.TimeoutError:
                pass
            delay = min(delay * 2, self.max_backoff_s)

    async def run(self):
        """Dispatches every message to the callbacks until close() (or, with reconnect=False,
        until the connection ends)."""
        async for envelope in self.messages():
            for callback in self._callbacks.get("*", ()):
                await _call(callback, envelope)
            kind = envelope.WhichOneof("payload")
            for callback in self._callbacks.get(kind, ()):
                await _call(callback, getattr(envelope, kind))


async def _call(callback, value):
    result = callback(value)
    if asyncio.iscoroutine(result):
        await result


class SyncClient:
    """The same client for code without asyncio: a background thread runs it.

    `latest` is the LatestState; `on(kind, callback)` callbacks run in that thread; `get()`
    takes the next Envelope from a bounded queue (the oldest are dropped when nobody reads,
    counted in `dropped`); `wait(kind, timeout)` returns the next payload of a kind.
    """

    def __init__(self, url="ws://127.0.0.1:8080/ws", topics=None, token=None, reconnect=True, queue_size=1000,
                 **options):
        self._client = Client(url, topics, token, reconnect, **options)
        self.latest, self.stats = self._client.latest, self._client.stats
        self._queue = queue.Queue(maxsize=queue_size)
        self.dropped = 0
        self._waiters = []
        self._waiters_lock = threading.Lock()
        self._loop = asyncio.new_event_loop()
        self._client.on("*", self._on_envelope)
        self._thread = threading.Thread(target=self._run, name="ttvision-client", daemon=True)
        self._thread.start()

    def _run(self):
        asyncio.set_event_loop(self._loop)
        try:
            self._loop.run_until_complete(self._client.run())
        except Exception as error:  # reconnect=False and the server refused
            self.stats.last_error = "%s: %s" % (type(error).__name__, error)

    def _on_envelope(self, envelope):
        while True:
            try:
                self._queue.put_nowait(envelope)
                break
            except queue.Full:
                try:
                    self._queue.get_nowait()
                    self.dropped += 1
                except queue.Empty:
                    pass
        kind = envelope.WhichOneof("payload")
        with self._waiters_lock:
            for waiter in list(self._waiters):
                if waiter[0] == kind and not waiter[1].is_set():
                    value = getattr(envelope, kind)
                    if waiter[3] is None or waiter[3](value):
                        waiter[2].append(value)
                        waiter[1].set()

    def on(self, kind, callback):
        return self._client.on(kind, callback)

    def get(self, timeout=None):
        """The next Envelope; raises queue.Empty after `timeout` seconds."""
        return self._queue.get(timeout=timeout)

    def wait(self, kind, timeout=10.0, where=None):
        """The next payload of `kind` to arrive; raises TimeoutError. With `where` (a predicate
        on the payload), the first for which it holds, the newest one already received included
        (so a message that came before the call is not missed)."""
        waiter = (kind, threading.Event(), [], where)
        with self._waiters_lock:
            if where is not None:
                newest = getattr(self.latest, kind, None) if kind in LatestState._KINDS else None
                if newest is not None and where(newest):
                    return newest
            self._waiters.append(waiter)
        try:
            if not waiter[1].wait(timeout):
                raise TimeoutError("no %s message in %.1f s (%s)" % (kind, timeout, self.stats.last_error or "connected"))
            return waiter[2][0]
        finally:
            with self._waiters_lock:
                self._waiters.remove(waiter)

    def set_topics(self, topics):
        asyncio.run_coroutine_threadsafe(self._client.set_topics(topics), self._loop).result(10)

    def close(self):
        if self._loop.is_running():
            self._loop.call_soon_threadsafe(self._client.close)
        self._thread.join(10)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


async def stream(url, topics=None, token=None, max_size=16 << 20):
    """Yields decoded Envelopes from one connection (no reconnect); the first is server_info.
    Raises when the connection fails or ends abnormally."""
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
