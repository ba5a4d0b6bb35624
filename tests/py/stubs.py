"""The drone API's Python stubs, generated from proto/ at run time with grpc_tools."""
import sys

from grpc_tools import protoc


def load_stubs(proto_dir, out):
    """Generates ingest_pb2 and ingest_pb2_grpc into `out` and imports them."""
    rc = protoc.main(["protoc", f"-I{proto_dir}", f"--python_out={out}",
                      f"--grpc_python_out={out}", "groundstation/v1/ingest.proto"])
    if rc != 0:
        raise SystemExit(f"protoc failed: {rc}")
    sys.path.insert(0, out)
    from groundstation.v1 import ingest_pb2, ingest_pb2_grpc  # noqa: E402
    return ingest_pb2, ingest_pb2_grpc
