"""A MAVLink autopilot for the tests: pymavlink (PyPI, the reference Python MAVLink) sends
GLOBAL_POSITION_INT and ATTITUDE over UDP at a fixed rate for one system id while the vehicle
flies north at a constant speed (sent as its velocity too), after one datagram of garbage.
MAVLink 2 when MAVLINK20=1 is set in the environment, else MAVLink 1. Prints a JSON line as
soon as the first sample is out ({"started": t0}), and one when it ends: when it started (Unix
seconds), where, and how fast the latitude grew.

With GIMBAL_PITCH_DEG and GIMBAL_YAW_DEG it also sends its gimbal's GIMBAL_DEVICE_ATTITUDE_STATUS
(MAVLink 2 only), the yaw against the vehicle's heading, the quaternion from pymavlink's own
Euler conversion.

usage: mavlink_send.py PORT SYSID LAT0 LON0 ALT_M DLAT_DEG_PER_S SECONDS RATE_HZ
                       [GIMBAL_PITCH_DEG GIMBAL_YAW_DEG]
"""

import json
import math
import socket
import sys
import time

from pymavlink import mavutil
from pymavlink.quaternion import QuaternionBase

# GIMBAL_DEVICE_FLAGS_YAW_IN_VEHICLE_FRAME
YAW_IN_VEHICLE_FRAME = 32


def main() -> None:
    port, sysid = int(sys.argv[1]), int(sys.argv[2])
    lat0, lon0, alt = float(sys.argv[3]), float(sys.argv[4]), float(sys.argv[5])
    dlat, seconds, rate = float(sys.argv[6]), float(sys.argv[7]), float(sys.argv[8])
    gimbal_q = None
    if len(sys.argv) > 10:
        pitch, yaw = math.radians(float(sys.argv[9])), math.radians(float(sys.argv[10]))
        gimbal_q = [float(v) for v in QuaternionBase([0.0, pitch, yaw]).q]
    # Bytes that are no MAVLink: the listener must shrug them off.
    socket.socket(socket.AF_INET, socket.SOCK_DGRAM).sendto(b"\xfe\x00garbage", ("127.0.0.1", port))
    link = mavutil.mavlink_connection(f"udpout:127.0.0.1:{port}", source_system=sysid)
    # North speed, cm/s, on a sphere: within a percent of the ellipsoid's.
    vx = int(round(math.radians(dlat) * 6_371_000.0 * 100.0))
    t0 = time.time()
    sent = 0
    while True:
        t = time.time() - t0
        if t > seconds:
            break
        lat = lat0 + dlat * t
        boot_ms = int(t * 1000)
        link.mav.global_position_int_send(
            boot_ms,
            int(round(lat * 1e7)),
            int(round(lon0 * 1e7)),
            int(round(alt * 1000)),
            int(round(30.0 * 1000)),
            vx, 0, 0, 0,
        )
        link.mav.attitude_send(boot_ms, 0.01, -0.02, math.radians(10.0), 0.0, 0.0, 0.0)
        if gimbal_q is not None:
            nan = float("nan")
            link.mav.gimbal_device_attitude_status_send(
                0, 0, boot_ms, YAW_IN_VEHICLE_FRAME, gimbal_q, nan, nan, nan, 0
            )
        sent += 1
        if sent == 1:
            print(json.dumps({"started": t0}), flush=True)
        time.sleep(1.0 / rate)
    print(json.dumps({"t0": t0, "lat0": lat0, "lon0": lon0, "dlat": dlat, "sent": sent}))


if __name__ == "__main__":
    main()
