"""The C++ client (clients/cpp, its example latency_logger) against a live `ttvision serve` on
the simulated rig: it receives and decodes every topic (calibration and recording messages are
made to happen over REST meanwhile), logs latency per message, and survives a server restart."""

import argparse
import json
import os
import subprocess
import sys
import threading
import time
import unittest

ARGS = None
HERE = os.path.dirname(os.path.abspath(__file__))
KINDS = "server_info,ball,prediction,racket,stroke,status,calibration,recording,image,observations"


def setUpModule():
    global rest, ServerProcess, CONFIG, free_port
    sys.path.insert(0, os.path.join(HERE, "..", "..", "clients", "python"))
    sys.path.insert(0, os.path.join(HERE, "..", "serve"))
    os.environ["TTVISION_PROTO_PYTHON"] = ARGS.proto_python
    from ttvision_client import rest as rest_function
    import server_process
    rest, ServerProcess, free_port = rest_function, server_process.ServerProcess, server_process.free_port
    CONFIG = server_process.SIM_CONFIG


class CppClientTest(unittest.TestCase):
    def test_every_topic_decoded_and_latency_logged(self):
        server = ServerProcess(ARGS.binary, CONFIG)
        try:
            logger = subprocess.Popen([ARGS.logger, "--url", server.ws, "--topics",
                                       "ball,prediction,racket,stroke,status,calibration,recording,preview,observations",
                                       "--seconds", "150", "--require", KINDS, "--verbose"],
                                      stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
            time.sleep(2.0)
            status, session, _ = rest(server.base, "POST", "/api/calibration",
                                      {"mode": "intrinsics", "cameras": ["cam0"], "auto_capture": False}, "test-token")
            self.assertEqual(status, 201, session)
            time.sleep(1.0)
            rest(server.base, "DELETE", "/api/calibration/" + session["id"], None, "test-token")
            status, rec, _ = rest(server.base, "POST", "/api/recordings", {"images": "none"}, "test-token")
            self.assertEqual(status, 201, rec)
            time.sleep(1.0)
            rest(server.base, "POST", "/api/recordings/%s/stop" % rec["id"], None, "test-token")
            out, err = logger.communicate(timeout=200)
            self.assertEqual(logger.returncode, 0, err)
            lines = out.splitlines()
            summary = json.loads(lines[-1])
            self.assertEqual(set(summary["kinds"]), set(KINDS.split(",")))
            self.assertEqual(summary["connects"], 1)
            ball = summary["kinds"]["ball"]
            self.assertGreater(ball["count"], 10)
            # Publication to receipt: a property, not a speed (on a busy machine the client reads
            # late): the server's flow control keeps a late reader within server.client_max_lag_s.
            self.assertGreater(ball["publish_p50_ms"], 0)
            self.assertLess(ball["publish_p50_ms"], 2000)
            self.assertGreater(ball["exposure_p50_ms"], 0)
            self.assertTrue(any(line.startswith("ball ") and "after exposure" in line for line in lines))
            print("latency_logger: %s" % json.dumps({k: v for k, v in summary["kinds"].items()
                                                      if k in ("ball", "racket", "prediction")}), file=sys.stderr)
        finally:
            self.assertEqual(server.stop(), 0)

    def test_survives_a_server_restart(self):
        port = free_port()
        server = ServerProcess(ARGS.binary, CONFIG, port=port)
        logger = subprocess.Popen([ARGS.logger, "--url", "ws://127.0.0.1:%d/ws" % port, "--topics", "status",
                                   "--seconds", "25"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        try:
            time.sleep(3.0)
            self.assertEqual(server.stop(), 0)
            time.sleep(1.0)
            server = ServerProcess(ARGS.binary, CONFIG, port=port)
            out, err = logger.communicate(timeout=60)
            self.assertEqual(logger.returncode, 0, err)
            summary = json.loads(out.splitlines()[-1])
            self.assertEqual(summary["connects"], 2, summary)
            self.assertEqual(summary["kinds"]["server_info"]["count"], 2)
            self.assertGreaterEqual(summary["kinds"]["status"]["count"], 10)
        finally:
            if logger.poll() is None:
                logger.kill()
            self.assertEqual(server.stop(), 0)


if __name__ == "__main__":
    parser = argparse.ArgumentParser()
    parser.add_argument("--binary", required=True)
    parser.add_argument("--logger", required=True)
    parser.add_argument("--proto-python", required=True)
    ARGS, rest_args = parser.parse_known_args()
    unittest.main(argv=[sys.argv[0]] + rest_args, verbosity=2)
