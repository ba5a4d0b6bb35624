"""A drone in Python (grpcio): stubs are generated from proto/ at run time with grpc_tools.

Usage: drone_client.py GRPC_HOST:PORT PROTO_DIR FRAMES
Opens a session, streams FRAMES raw RGB8 + raw u16 frames plus one bad frame, checks the
acks, closes the session and prints one JSON line with the session id and counts.
"""
import json
import struct
import sys
import tempfile

import grpc

from stubs import load_stubs

W, H = 32, 24


def main():
    addr, proto_dir, n = sys.argv[1], sys.argv[2], int(sys.argv[3])
    with tempfile.TemporaryDirectory() as out:
        pb, pb_grpc = load_stubs(proto_dir, out)
        ch = grpc.insecure_channel(addr)
        stub = pb_grpc.IngestStub(ch)
        k = pb.CameraIntrinsics(fx=525.0, fy=525.0, cx=15.5, cy=11.5, width=W, height=H)
        sid = stub.OpenSession(pb.OpenSessionRequest(drone_id="py-drone", intrinsics=k,
                                                     depth_scale=1000.0)).session_id

        def frames():
            for seq in range(1, n + 1):
                rgb = bytes((x * 7 + seq) % 256 for x in range(W * H * 3))
                depth = struct.pack(f"<{W * H}H", *[1000 + seq + i for i in range(W * H)])
                yield pb.Frame(session_id=sid, seq=seq, timestamp_ns=seq * 33_000_000,
                               color=pb.Image(encoding=pb.ENCODING_RAW_RGB8, width=W, height=H, data=rgb),
                               depth=pb.Image(encoding=pb.ENCODING_RAW_U16, width=W, height=H, data=depth))
            # A bad one: colour bytes that are no JPEG.
            yield pb.Frame(session_id=sid, seq=n + 1,
                           color=pb.Image(encoding=pb.ENCODING_JPEG, data=b"nope"))

        acks = list(stub.StreamFrames(frames()))
        assert [a.seq for a in acks] == list(range(1, n + 2)), acks
        assert all(a.status == pb.ACK_STORED for a in acks[:n]), acks
        assert acks[n].status == pb.ACK_REJECTED and "JPEG" in acks[n].reason, acks[n]
        c = stub.CloseSession(pb.CloseSessionRequest(session_id=sid))
        print(json.dumps({"session_id": sid, "received": c.frames_received,
                          "stored": c.frames_stored, "rejected": c.frames_rejected,
                          "reason": acks[n].reason}))


if __name__ == "__main__":
    main()
