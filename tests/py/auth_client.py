"""Auth refusals seen by a Python grpcio drone (stubs generated from proto/ at run time).

Usage: auth_client.py GRPC_HOST:PORT PROTO_DIR TOKENS_JSON
TOKENS_JSON: {"drone_a": T, "drone_b": T, "operator": T, "revoked": T, "unknown": T};
drone_a is bound to drone id "drone-a", drone_b to "drone-b".
Prints one JSON line: each case's gRPC status code name ("OK" when it went through).
"""
import json
import struct
import sys
import tempfile

import grpc

from stubs import load_stubs

W, H = 16, 12


def code(call):
    try:
        r = call()
        return "OK", r
    except grpc.RpcError as e:
        return e.code().name, None


def main():
    addr, proto_dir, tokens = sys.argv[1], sys.argv[2], json.loads(sys.argv[3])
    with tempfile.TemporaryDirectory() as out:
        pb, pb_grpc = load_stubs(proto_dir, out)
        stub = pb_grpc.IngestStub(grpc.insecure_channel(addr))
        k = pb.CameraIntrinsics(fx=100.0, fy=100.0, cx=7.5, cy=5.5, width=W, height=H)

        def open_req(drone):
            return pb.OpenSessionRequest(drone_id=drone, intrinsics=k, depth_scale=1000.0)

        def md(name):
            return None if name is None else [("authorization", f"Bearer {tokens[name]}")]

        def frame(sid, seq):
            return pb.Frame(session_id=sid, seq=seq, timestamp_ns=seq,
                            color=pb.Image(encoding=pb.ENCODING_RAW_RGB8, width=W, height=H,
                                           data=bytes(W * H * 3)),
                            depth=pb.Image(encoding=pb.ENCODING_RAW_U16, width=W, height=H,
                                           data=struct.pack(f"<{W * H}H", *([1500] * (W * H)))))

        res = {}
        for case, tok in [("open_no_token", None), ("open_unknown", "unknown"),
                          ("open_revoked", "revoked"), ("open_operator", "operator"),
                          ("open_other_drone", "drone_b")]:
            res[case], _ = code(lambda: stub.OpenSession(open_req("drone-a"), metadata=md(tok)))
        res["open_own"], opened = code(
            lambda: stub.OpenSession(open_req("drone-a"), metadata=md("drone_a")))
        sid = opened.session_id
        res["stream_own"], acks = code(
            lambda: list(stub.StreamFrames(iter([frame(sid, 1)]), metadata=md("drone_a"))))
        res["stream_own_status"] = pb.AckStatus.Name(acks[0].status) if acks else None
        res["stream_other_drone"], _ = code(
            lambda: list(stub.StreamFrames(iter([frame(sid, 2)]), metadata=md("drone_b"))))
        res["stream_no_token"], _ = code(
            lambda: list(stub.StreamFrames(iter([frame(sid, 3)]))))
        res["resume_other_drone"], _ = code(lambda: stub.OpenSession(
            pb.OpenSessionRequest(resume_session_id=sid), metadata=md("drone_b")))
        res["close_other_drone"], _ = code(lambda: stub.CloseSession(
            pb.CloseSessionRequest(session_id=sid), metadata=md("drone_b")))
        res["close_own"], _ = code(lambda: stub.CloseSession(
            pb.CloseSessionRequest(session_id=sid), metadata=md("drone_a")))
        res["session_id"] = sid
        print(json.dumps(res))


if __name__ == "__main__":
    main()
