"""ttvision's Python client: the protobuf WebSocket stream and the REST API.

Runs on Debian's python3-websockets and python3-protobuf, with the message code generated from
proto/ (see _proto.py for where it is looked for).

    from ttvision_client import Client, SyncClient, Rest
"""

from ._proto import Envelope, ball_pb2, camera_pb2, envelope_pb2, racket_pb2, server_info_pb2, status_pb2, stroke_pb2
from .client import DEFAULT_TOPICS, TOPICS, Client, LatestState, SyncClient, payload_name, stream
from .rest import ApiError, Rest, rest

__version__ = "0.1.0"
__all__ = ["Client", "SyncClient", "LatestState", "Rest", "ApiError", "Envelope", "stream", "rest", "TOPICS",
           "DEFAULT_TOPICS", "payload_name", "ball_pb2", "camera_pb2", "envelope_pb2", "racket_pb2",
           "server_info_pb2", "status_pb2", "stroke_pb2"]
