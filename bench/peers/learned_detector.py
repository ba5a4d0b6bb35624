#!/usr/bin/env python3
"""The learned person detector in OpenCV-Python: the peer that `groundstation bench mtdt2d`
times against the Rust detector in the same run, with the same model (models/, fetched by
scripts/models.sh), the same text graph (crates/gs-mtdt/graphs/) and the same pre-processing
(300x300, scale 1/127.5, mean 127.5, RGB) and score floor.

One thread (cv2.setNumThreads(1)). Prints one JSON object (frames, wall and CPU seconds) and,
with --out, writes the detections in MOTChallenge det.txt format (frame, -1, left, top,
width, height, score, -1, -1, -1). Video decoding is outside the clock, as on the Rust side.

Needs Debian's python3-opencv (4.6, the same OpenCV the service links).
"""

import argparse
import json
import sys
import time

import cv2

INPUT_SIZE = 300
SCALE = 1.0 / 127.5
MEAN = 127.5
PERSON_LABEL = 1.0
MIN_HEIGHT = 8.0


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--video", required=True)
    p.add_argument("--model", required=True)
    p.add_argument("--graph", required=True)
    p.add_argument("--min-score", type=float, default=0.3)
    p.add_argument("--frames", type=int, default=0, help="only the first N frames (0: all)")
    p.add_argument("--out")
    a = p.parse_args()

    cv2.setNumThreads(1)
    net = cv2.dnn.readNetFromTensorflow(a.model, a.graph)
    net.setPreferableBackend(cv2.dnn.DNN_BACKEND_OPENCV)
    net.setPreferableTarget(cv2.dnn.DNN_TARGET_CPU)
    cap = cv2.VideoCapture(a.video)
    if not cap.isOpened():
        sys.exit(f"cannot open {a.video}")
    rows, frames, wall, cpu = [], 0, 0.0, 0.0
    while a.frames <= 0 or frames < a.frames:
        ok, frame = cap.read()
        if not ok:
            break
        frames += 1
        t, c = time.perf_counter(), time.thread_time()
        blob = cv2.dnn.blobFromImage(frame, SCALE, (INPUT_SIZE, INPUT_SIZE), (MEAN, MEAN, MEAN),
                                     swapRB=True, crop=False)
        net.setInput(blob)
        out = net.forward("detection_out")
        wall += time.perf_counter() - t
        cpu += time.thread_time() - c
        h, w = frame.shape[:2]
        for d in out.reshape(-1, 7):
            if d[1] != PERSON_LABEL or d[2] < a.min_score:
                continue
            x1, y1 = min(max(d[3], 0), 1) * w, min(max(d[4], 0), 1) * h
            x2, y2 = min(max(d[5], 0), 1) * w, min(max(d[6], 0), 1) * h
            if x2 > x1 and y2 - y1 >= MIN_HEIGHT:
                rows.append(f"{frames},-1,{x1:.2f},{y1:.2f},{x2 - x1:.2f},{y2 - y1:.2f},{d[2]:.4f},-1,-1,-1")
    if a.out:
        with open(a.out, "w") as f:
            f.write("\n".join(rows) + ("\n" if rows else ""))
    print(json.dumps({"frames": frames, "seconds": wall, "cpu_seconds": cpu,
                      "detections": len(rows), "opencv": cv2.__version__}))


if __name__ == "__main__":
    main()
