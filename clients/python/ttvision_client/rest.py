"""The REST API: JSON in and out; every 4xx/5xx carries {"error": {"code", "message"}}."""

import json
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
        api.post("/api/recordings", {"images": "preview"})
    """

    def __init__(self, base_url="http://127.0.0.1:8080", token=None, timeout=30):
        self.base_url, self.token, self.timeout = base_url.rstrip("/"), token, timeout

    def call(self, method, path, body=None):
        status, reply, _ = rest(self.base_url, method, path, body, self.token, timeout=self.timeout)
        if status >= 400:
            error = reply.get("error", {}) if isinstance(reply, dict) else {}
            raise ApiError(status, error.get("code", "http_error"), error.get("message", str(reply)[:200]),
                           method, path)
        return reply

    def get(self, path):
        return self.call("GET", path)

    def post(self, path, body=None):
        return self.call("POST", path, body)

    def patch(self, path, body):
        return self.call("PATCH", path, body)

    def delete(self, path):
        return self.call("DELETE", path)
