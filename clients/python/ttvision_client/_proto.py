"""Finds the message classes generated from proto/ (package ttvision.v1).

In order: a folder named by TTVISION_PROTO_PYTHON; the `ttvision` package already importable
(installed beside this one); the build tree's <repo>/build/python, which `ninja` fills.
"""

import os
import sys

_HERE = os.path.dirname(os.path.abspath(__file__))


def _import():
    try:
        import google.protobuf  # noqa: F401
    except ImportError as error:
        raise ImportError("ttvision_client needs protobuf for Python (Debian: python3-protobuf); this is %s"
                          % sys.executable) from error
    folder = os.environ.get("TTVISION_PROTO_PYTHON")
    if folder:
        sys.path.insert(0, folder)
    try:
        from ttvision.v1 import envelope_pb2  # noqa: F401
    except ImportError:
        in_tree = os.path.join(_HERE, "..", "..", "..", "build", "python")
        sys.path.insert(0, os.path.abspath(in_tree))
        try:
            from ttvision.v1 import envelope_pb2  # noqa: F401
        except ImportError as error:
            raise ImportError(
                "ttvision_client: the generated message code (ttvision/v1/*_pb2.py) was not found; build the "
                "project (it writes build/python) or set TTVISION_PROTO_PYTHON to that folder") from error
    from ttvision.v1 import envelope_pb2
    return envelope_pb2


envelope_pb2 = _import()
from ttvision.v1 import ball_pb2, camera_pb2, racket_pb2, server_info_pb2, status_pb2, stroke_pb2  # noqa: E402

Envelope = envelope_pb2.Envelope
