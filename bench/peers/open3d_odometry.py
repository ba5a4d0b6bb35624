#!/usr/bin/env python3
"""Open3D RGB-D odometry (hybrid term, frame to frame) on the frames `groundstation eval slam`
reads: the cabinet keyframe layout or a TUM-layout folder. Prints one JSON object: ATE RMSE
(after Umeyama alignment, no scale), failed pairs and ms per frame, for docs/BENCHMARKS.md.

Usage: python3 open3d_odometry.py DIR [--max-frames N] [--default-option]
Needs: pip install open3d-cpu numpy (in a venv, e.g. /tmp/o3d-venv).
"""
import argparse
import json
import os
import time

import numpy as np
import open3d as o3d

FR3 = (535.4, 539.2, 320.1, 247.6)


def quat_to_rot(qx, qy, qz, qw):
    x, y, z, w = qx, qy, qz, qw
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def pose(v):
    t = np.eye(4)
    t[:3, :3] = quat_to_rot(*v[3:7])
    t[:3, 3] = v[:3]
    return t


def read_frames(d):
    """(rgb path, depth path, depth scale, T_world_cam or None) per frame."""
    if os.path.isfile(os.path.join(d, "truth_cam_poses.txt")):
        gt = [list(map(float, l.split())) for l in open(os.path.join(d, "truth_cam_poses.txt")) if l.strip()]
        return [(os.path.join(d, "raw_imgs", f"{i:04d}_rgb_raw.jpg"),
                 os.path.join(d, "depth_imgs", f"{i:04d}_depth_raw.png"), 5000.0,
                 pose(g[1:8])) for i, g in enumerate(gt)], FR3

    def lst(name):
        return [l.split() for l in open(os.path.join(d, name)) if l.strip() and not l.startswith("#")]
    rgb, dep = lst("rgb.txt"), lst("depth.txt")
    gt = {}
    if os.path.isfile(os.path.join(d, "groundtruth.txt")):
        for l in lst("groundtruth.txt"):
            gt[round(float(l[0]), 4)] = pose(list(map(float, l[1:8])))
    k = FR3
    if os.path.isfile(os.path.join(d, "intrinsics.txt")):
        v = [l.split() for l in open(os.path.join(d, "intrinsics.txt")) if l.strip() and not l.startswith("#")][0]
        k = tuple(map(float, v[:4]))
    return [(os.path.join(d, r[1]), os.path.join(d, dd[1]), 5000.0, gt.get(round(float(r[0]), 4)))
            for r, dd in zip(rgb, dep)], k


def ate(gt, est):
    g = np.array([p[:3, 3] for p in gt])
    e = np.array([p[:3, 3] for p in est])
    mg, me = g.mean(0), e.mean(0)
    u, _, vt = np.linalg.svd((g - mg).T @ (e - me))
    s = np.eye(3)
    if np.linalg.det(u @ vt) < 0:
        s[2, 2] = -1
    r = u @ s @ vt
    aligned = (r @ (e - me).T).T + mg
    return float(np.sqrt(((aligned - g) ** 2).sum(1).mean()))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("dir")
    ap.add_argument("--max-frames", type=int, default=None)
    ap.add_argument("--default-option", action="store_true", help="Open3D's default OdometryOption")
    a = ap.parse_args()
    frames, (fx, fy, cx, cy) = read_frames(a.dir)
    frames = frames[: a.max_frames]
    imgs = []
    for rgb, dep, scale, _ in frames:
        c = o3d.io.read_image(rgb)
        d = o3d.io.read_image(dep)
        imgs.append(o3d.geometry.RGBDImage.create_from_color_and_depth(
            c, d, depth_scale=scale, depth_trunc=4.0, convert_rgb_to_intensity=True))
    w, h = np.asarray(imgs[0].color).shape[1], np.asarray(imgs[0].color).shape[0]
    k = o3d.camera.PinholeCameraIntrinsic(w, h, fx, fy, cx, cy)
    opt = o3d.pipelines.odometry.OdometryOption()
    if not a.default_option:
        opt.depth_diff_max = 0.07
    est = [np.eye(4)]
    failed = 0
    t0, c0 = time.perf_counter(), time.process_time()
    for i in range(1, len(imgs)):
        ok, t, _ = o3d.pipelines.odometry.compute_rgbd_odometry(
            imgs[i], imgs[i - 1], k, np.eye(4),
            o3d.pipelines.odometry.RGBDOdometryJacobianFromHybridTerm(), opt)
        if not ok:
            failed += 1
            t = np.eye(4)
        est.append(est[-1] @ t)
    ms = (time.perf_counter() - t0) * 1e3 / max(1, len(imgs) - 1)
    # Process CPU time: with OMP_NUM_THREADS=1 it is this one thread's time.
    cpu_ms = (time.process_time() - c0) * 1e3 / max(1, len(imgs) - 1)
    gt = [f[3] for f in frames]
    out = {"peer": "open3d-hybrid-odometry", "open3d": o3d.__version__, "frames": len(imgs),
           "failed_pairs": failed, "ms_per_frame": ms, "cpu_ms_per_frame": cpu_ms}
    if all(g is not None for g in gt):
        out["ate_rmse"] = ate(gt, est)
    print(json.dumps(out))


if __name__ == "__main__":
    main()
