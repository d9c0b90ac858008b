"""Starts `ttvision serve` on a free port for the end-to-end tests and stops it with SIGTERM."""

import os
import re
import signal
import socket
import subprocess
import tempfile
import threading
import time


class ServerProcess:
    def __init__(self, binary, config_text, token="test-token", env=None, port=0):
        self.dir = tempfile.mkdtemp(prefix="ttv-serve-")
        self.token = token
        self.config_path = os.path.join(self.dir, "ttvision.yaml")
        os.makedirs(os.path.join(self.dir, "web"))
        with open(os.path.join(self.dir, "web", "index.html"), "w") as f:
            f.write("<!doctype html><title>ttvision</title>")
        with open(self.config_path, "w") as f:
            f.write(config_text.replace("@DIR@", self.dir))
        full_env = dict(os.environ)
        full_env.update(env or {})
        self.process = subprocess.Popen(
            [binary, "serve", "--config", self.config_path, "--port", str(port)],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=full_env)
        self.lines = []
        self.errors = []
        self.port = None
        ready = threading.Event()

        def read_stdout():
            for line in self.process.stdout:
                self.lines.append(line)
                match = re.search(r"listening on http://[^:]+:(\d+)", line)
                if match:
                    self.port = int(match.group(1))
                    ready.set()
            ready.set()

        def read_stderr():
            for line in self.process.stderr:
                self.errors.append(line)

        threading.Thread(target=read_stdout, daemon=True).start()
        threading.Thread(target=read_stderr, daemon=True).start()
        if not ready.wait(120) or self.port is None:
            self.process.kill()
            raise RuntimeError("the server did not start: " + "".join(self.errors[-20:]))
        self.base = "http://127.0.0.1:%d" % self.port
        self.ws = "ws://127.0.0.1:%d/ws" % self.port

    def stop(self, timeout=30):
        """SIGTERM; returns the exit code."""
        if self.process.poll() is None:
            self.process.send_signal(signal.SIGTERM)
        try:
            return self.process.wait(timeout)
        except subprocess.TimeoutExpired:
            self.process.kill()
            return -9

    def rss_kib(self):
        with open("/proc/%d/status" % self.process.pid) as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1])
        return 0


SIM_CONFIG = """
log_level: warning
server:
  host: 127.0.0.1
  token: test-token
  recordings_dir: @DIR@/recordings
  web_root: @DIR@/web
source:
  type: sim
  scenario: rally
  image_width: 320
  image_height: 256
"""

# The calibration scenes at a size and rate where the board is found quickly, with few views.
CALIBRATION_CONFIG = """
log_level: info
server:
  host: 127.0.0.1
  token: test-token
  recordings_dir: @DIR@/recordings
  web_root: @DIR@/web
source:
  type: sim
  scenario: rally
  image_width: 960
  image_height: 768
  frame_rate: 50
calibration:
  file: @DIR@/calibration/rig.yaml
  intrinsics_views: 6
  intrinsics_coverage: 0.3
  extrinsics_views: 6
  table_views: 1
"""


def free_port():
    """A port free now, so that a restarted server can take the same one."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]
