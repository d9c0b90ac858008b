"""The REST API: JSON in and out; every 4xx/5xx carries {"error": {"code", "message"}}."""

import json
import time
import urllib.error
import urllib.request


class ApiError(Exception):
    """A REST call answered 4xx/5xx; `status`, `code` and `message` come from the server."""

    def __init__(self, status, code, message, method="", path=""):
        super().__init__("%s %s: %d %s: %s" % (method, path, status, code, message))
        self.status, self.code, self.message = status, code, message


def rest(base_url, method, path, body=None, token=None, raw=None, timeout=30):
    """One REST call; returns (status, parsed JSON or bytes, headers). Never raises for 4xx/5xx."""
    data = raw if raw is not None else (json.dumps(body).encode() if body is not None else None)
    request = urllib.request.Request(base_url + path, data=data, method=method)
    if data is not None:
        request.add_header("Content-Type", "application/json")
    if token:
        request.add_header("Authorization", "Bearer " + token)
    try:
        with urllib.request.urlopen(request, timeout=timeout) as response:
            payload = response.read()
            status, headers = response.status, dict(response.headers)
    except urllib.error.HTTPError as error:
        payload, status, headers = error.read(), error.code, dict(error.headers)
    if headers.get("Content-Type", "").startswith("application/json") and payload:
        return status, json.loads(payload), headers
    return status, payload, headers


class Rest:
    """REST calls against one server, raising ApiError with the server's reason on failure.

        api = Rest("http://127.0.0.1:8080", token="...")
        api.get("/api/status")
        rec = api.post("/api/recordings", {"images": "preview"})
        api.stop_recording(rec["id"])            # waits for the file to be finished
        api.capture(session_id)                  # waits for the capture's result: the cameras kept
    """

    def __init__(self, base_url="http://127.0.0.1:8080", token=None, timeout=30):
        self.base_url, self.token, self.timeout = base_url.rstrip("/"), token, timeout

    def call(self, method, path, body=None):
        return self.call_status(method, path, body)[1]

    def call_status(self, method, path, body=None):
        """Like call(), but returns (status, reply), for the calls that may answer 200 or 202."""
        status, reply, _ = rest(self.base_url, method, path, body, self.token, timeout=self.timeout)
        if status >= 400:
            error = reply.get("error", {}) if isinstance(reply, dict) else {}
            raise ApiError(status, error.get("code", "http_error"), error.get("message", str(reply)[:200]),
                           method, path)
        return status, reply

    def get(self, path):
        return self.call("GET", path)

    def post(self, path, body=None):
        return self.call("POST", path, body)

    def patch(self, path, body):
        return self.call("PATCH", path, body)

    def delete(self, path):
        return self.call("DELETE", path)

    def capture(self, session_id, timeout=30.0, poll_s=0.2):
        """Asks a calibration session to keep the views of the next frame set in which the board is
        found, and waits for the result. Returns the cameras whose views were kept.

        POST /api/calibration/{id}/capture answers 202 at once with the session's progress and a
        "capture_id"; the result appears later in the progress as "lastCapture" ({captureId, done,
        ok, cameras, message}, also on the /calibration topic). This polls GET
        /api/calibration/{id} every `poll_s` until lastCapture is done for that capture_id.
        Raises ApiError (status 409, code "not_captured", the server's message) when nothing was
        kept (the board was not found, the session ended), ApiError for a refused request, and
        TimeoutError when there is no result after `timeout` seconds. A server that answers 200
        with {"captured": [...]} (before the 202) is understood too.
        """
        path = "/api/calibration/%s/capture" % session_id
        status, reply = self.call_status("POST", path)
        if status == 200 and isinstance(reply, dict) and "captured" in reply:
            return list(reply["captured"])
        capture_id = reply.get("capture_id", reply.get("captureId")) if isinstance(reply, dict) else None
        if capture_id is None:
            raise ApiError(status, "bad_reply", "no capture_id in the reply: %s" % str(reply)[:200], "POST", path)
        deadline = time.monotonic() + timeout
        while True:
            last = reply.get("lastCapture") or reply.get("last_capture") or {}
            if last.get("captureId", last.get("capture_id")) == capture_id and last.get("done"):
                if last.get("ok"):
                    return list(last.get("cameras", []))
                raise ApiError(409, "not_captured", last.get("message") or "no views were kept", "POST", path)
            state = reply.get("state", "")
            if state in ("CALIBRATION_STATE_CANCELLED", "CALIBRATION_STATE_FAILED", "CALIBRATION_STATE_APPLIED"):
                raise ApiError(409, "not_captured", "the session is %s: capture %s has no result" % (
                    state.replace("CALIBRATION_STATE_", "").lower(), capture_id), "POST", path)
            if time.monotonic() >= deadline:
                raise TimeoutError("capture %s of session %s: no result after %.0f s" % (capture_id, session_id, timeout))
            time.sleep(poll_s)
            reply = self.get("/api/calibration/" + session_id)

    def stop_recording(self, recording_id, wait=True, timeout=30.0, poll_s=0.2):
        """Stops a recording; returns its state (RecordingStatus in protobuf's JSON mapping, plus path).

        POST /api/recordings/{id}/stop answers 200 with the final state when the writer finishes
        the file quickly, else 202 with state RECORDING_STATE_STOPPING while it writes the
        summary, index and footer (the final state then goes out on /recording). With wait=True
        (the default) a 202 is followed by polling GET /api/recordings every `poll_s` until the
        recording is no longer recording or stopping, and its entry there is returned
        (RECORDING_STATE_STOPPED, or RECORDING_STATE_FAILED with the message); TimeoutError after
        `timeout` seconds. With wait=False the 200 or 202 body is returned as it came. Raises
        ApiError when the stop is refused (404: no such recording).
        """
        status, reply = self.call_status("POST", "/api/recordings/%s/stop" % recording_id)
        if status != 202 or not wait:
            return reply
        deadline = time.monotonic() + timeout
        while True:
            listing = self.get("/api/recordings")
            entry = next((r for r in listing.get("recordings", []) if r.get("id") == recording_id), None)
            if entry is not None and entry.get("state") not in ("RECORDING_STATE_RECORDING", "RECORDING_STATE_STOPPING"):
                return entry
            if time.monotonic() >= deadline:
                raise TimeoutError("recording %s: still %s %.0f s after its stop" % (
                    recording_id, entry.get("state") if entry else "unlisted", timeout))
            time.sleep(poll_s)
