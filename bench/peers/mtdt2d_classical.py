#!/usr/bin/env python3
"""The thesis's classical 2D MTDT pipeline (Ch. 4) in OpenCV-Python: the peer that
`groundstation bench mtdt2d` times against the Rust motion path in the same run.

MOG2 (3 Gaussians, 40 training frames, background ratio 0.7, variance threshold 16, no
shadows) -> open 3x3, close 15x15 (elliptic), fill holes -> connected components, min area
400 px -> constant-velocity Kalman per track (cv2.KalmanFilter; initial error 200/50, motion
noise 100/25, measurement noise 100) -> Hungarian (scipy linear_sum_assignment) on MATLAB's
Kalman distance with a cost of non-assignment of 20 -> delete when invisible for 20 frames or
age < 8 with visibility < 0.6; report tracks seen in more than 8 frames.

One thread (cv2.setNumThreads(1)). Prints one JSON object (frames, wall and CPU seconds, fps, ms per frame,
mean blobs and reported tracks per frame) and, with --out, writes the reported tracks in
MOTChallenge format (frame = 1-based frame index). The timed part is the pipeline only, as on
the Rust side: video decoding happens before the clock starts.

Needs Debian's python3-opencv and python3-scipy (apt-get install python3-opencv python3-scipy)
or, in a venv, opencv-python-headless and scipy from PyPI.
"""

import argparse
import json
import math
import sys
import time

import cv2
import numpy as np
from scipy.optimize import linear_sum_assignment

# Thesis parameters (../shared/DESIGN.md, Ch. 4).
N_GAUSSIANS = 3
HISTORY = 40
BACKGROUND_RATIO = 0.7
VAR_THRESHOLD = 16.0  # OpenCV's default; the thesis does not set it
OPEN_KERNEL = 3
CLOSE_KERNEL = 15
MIN_AREA = 400
INITIAL_ERROR = (200.0, 50.0)
MOTION_NOISE = (100.0, 25.0)
MEASUREMENT_NOISE = 100.0
COST_OF_NON_ASSIGNMENT = 20.0
INVISIBLE_FOR_TOO_LONG = 20
AGE_THRESHOLD = 8
MIN_VISIBILITY = 0.6
MIN_VISIBLE_COUNT = 8
# Cost of a forbidden pair in the padded assignment problem (far above any real cost).
FORBIDDEN = 1e12


class MotionDetector:
    """MOG2 + morphology + hole filling + connected components."""

    def __init__(self):
        self.mog = cv2.createBackgroundSubtractorMOG2(HISTORY, VAR_THRESHOLD, False)
        self.mog.setNMixtures(N_GAUSSIANS)
        self.mog.setBackgroundRatio(BACKGROUND_RATIO)
        self.open_k = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (OPEN_KERNEL, OPEN_KERNEL))
        self.close_k = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (CLOSE_KERNEL, CLOSE_KERNEL))

    def detect(self, bgr):
        """Blobs of one frame as (centroid (x, y), box (x, y, w, h))."""
        fg = self.mog.apply(bgr)
        fg = cv2.morphologyEx(fg, cv2.MORPH_OPEN, self.open_k)
        fg = cv2.morphologyEx(fg, cv2.MORPH_CLOSE, self.close_k)
        contours, _ = cv2.findContours(fg, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
        cv2.drawContours(fg, contours, -1, 255, cv2.FILLED)
        n, _, stats, centroids = cv2.connectedComponentsWithStats(fg, connectivity=8)
        blobs = []
        for i in range(1, n):
            x, y, w, h, area = stats[i]
            if area >= MIN_AREA:
                blobs.append(((centroids[i][0], centroids[i][1]), (x, y, w, h)))
        return blobs


def new_kalman(cx, cy):
    """A constant-velocity filter on the centroid, state (x, vx, y, vy)."""
    kf = cv2.KalmanFilter(4, 2)
    kf.transitionMatrix = np.array(
        [[1, 1, 0, 0], [0, 1, 0, 0], [0, 0, 1, 1], [0, 0, 0, 1]], np.float32)
    kf.measurementMatrix = np.array([[1, 0, 0, 0], [0, 0, 1, 0]], np.float32)
    kf.processNoiseCov = np.diag(
        [MOTION_NOISE[0], MOTION_NOISE[1], MOTION_NOISE[0], MOTION_NOISE[1]]).astype(np.float32)
    kf.measurementNoiseCov = (np.eye(2) * MEASUREMENT_NOISE).astype(np.float32)
    kf.errorCovPost = np.diag(
        [INITIAL_ERROR[0], INITIAL_ERROR[1], INITIAL_ERROR[0], INITIAL_ERROR[1]]).astype(np.float32)
    kf.statePost = np.array([[cx], [0], [cy], [0]], np.float32)
    return kf


class Track:
    """One track with the thesis's bookkeeping."""

    def __init__(self, tid, centroid, box):
        self.id = tid
        self.kf = new_kalman(*centroid)
        self.size = (box[2], box[3])
        self.age = 1
        self.total_visible = 1
        self.invisible = 0

    def centre(self):
        s = self.kf.statePost
        return float(s[0, 0]), float(s[2, 0])

    def distance(self, z):
        """MATLAB's Kalman `distance`: Mahalanobis squared plus log det of the innovation."""
        p = self.kf.errorCovPre
        d = 0.0
        for pi, zi in ((0, z[0]), (2, z[1])):
            s = float(p[pi, pi]) + MEASUREMENT_NOISE
            e = zi - float(self.kf.statePre[pi, 0])
            d += e * e / s + math.log(s)
        return d


def assign(cost):
    """Hungarian assignment with a cost of non-assignment (MATLAB's assignDetectionsToTracks)."""
    n_t, n_d = cost.shape
    if n_t == 0 or n_d == 0:
        return [], list(range(n_t)), list(range(n_d))
    half = COST_OF_NON_ASSIGNMENT / 2.0
    n = n_t + n_d
    m = np.full((n, n), FORBIDDEN)
    allowed = cost <= COST_OF_NON_ASSIGNMENT
    m[:n_t, :n_d] = np.where(allowed, cost, FORBIDDEN)
    m[np.arange(n_t), n_d + np.arange(n_t)] = half
    m[n_t + np.arange(n_d), np.arange(n_d)] = half
    m[n_t:, n_d:] = 0.0
    rows, cols = linear_sum_assignment(m)
    matches, free_t, taken = [], [], set()
    for r, c in zip(rows, cols):
        if r >= n_t:
            continue
        if c < n_d and allowed[r, c]:
            matches.append((r, c))
            taken.add(c)
        else:
            free_t.append(r)
    return matches, free_t, [d for d in range(n_d) if d not in taken]


class Tracker:
    """Predict, assign, update, delete, create; reports confirmed tracks."""

    def __init__(self):
        self.tracks = []
        self.next_id = 1

    def update(self, blobs):
        for t in self.tracks:
            t.kf.predict()
        cost = np.array([[t.distance(b[0]) for b in blobs] for t in self.tracks]).reshape(
            len(self.tracks), len(blobs))
        matches, free_t, free_d = assign(cost)
        for ti, di in matches:
            t, (c, box) = self.tracks[ti], blobs[di]
            t.kf.correct(np.array([[c[0]], [c[1]]], np.float32))
            t.size = (box[2], box[3])
            t.age += 1
            t.total_visible += 1
            t.invisible = 0
        for ti in free_t:
            t = self.tracks[ti]
            # No correction: the posterior is the prediction.
            t.kf.statePost = t.kf.statePre.copy()
            t.kf.errorCovPost = t.kf.errorCovPre.copy()
            t.age += 1
            t.invisible += 1
        self.tracks = [
            t for t in self.tracks
            if not ((t.age < AGE_THRESHOLD and t.total_visible / t.age < MIN_VISIBILITY)
                    or t.invisible >= INVISIBLE_FOR_TOO_LONG)
        ]
        for di in free_d:
            c, box = blobs[di]
            self.tracks.append(Track(self.next_id, c, box))
            self.next_id += 1
        return [t for t in self.tracks if t.total_visible > MIN_VISIBLE_COUNT]


def read_frames(path, limit):
    cap = cv2.VideoCapture(path)
    if not cap.isOpened():
        sys.exit(f"cannot open {path}")
    frames = []
    while limit <= 0 or len(frames) < limit:
        ok, f = cap.read()
        if not ok:
            break
        frames.append(f)
    cap.release()
    return frames


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--video", required=True)
    ap.add_argument("--frames", type=int, default=0, help="first N frames (0 = all)")
    ap.add_argument("--out", help="MOTChallenge tracks file to write")
    a = ap.parse_args()
    cv2.setNumThreads(1)
    frames = read_frames(a.video, a.frames)
    det, tracker, rows = MotionDetector(), Tracker(), []
    n_blobs = n_tracks = 0
    t0, c0 = time.perf_counter(), time.thread_time()
    for i, f in enumerate(frames, start=1):
        blobs = det.detect(f)
        reported = tracker.update(blobs)
        n_blobs += len(blobs)
        n_tracks += len(reported)
        for t in reported:
            cx, cy = t.centre()
            w, h = t.size
            rows.append(f"{i},{t.id},{cx - w / 2:.2f},{cy - h / 2:.2f},{w:.2f},{h:.2f},1,-1,-1,-1")
    secs, cpu = time.perf_counter() - t0, time.thread_time() - c0
    n = max(len(frames), 1)
    if a.out:
        with open(a.out, "w") as fh:
            fh.write("\n".join(rows) + ("\n" if rows else ""))
    print(json.dumps({
        "peer": "opencv-python classical",
        "opencv": cv2.__version__,
        "frames": len(frames),
        "seconds": secs,
        "fps": len(frames) / secs if secs > 0 else 0.0,
        "ms_per_frame": 1000.0 * secs / n,
        "cpu_seconds": cpu,
        "cpu_fps": len(frames) / cpu if cpu > 0 else 0.0,
        "blobs_per_frame": n_blobs / n,
        "tracks_per_frame": n_tracks / n,
    }))


if __name__ == "__main__":
    main()
