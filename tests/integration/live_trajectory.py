#!/usr/bin/env python3
"""The ATE of a live session's trajectory against its synthetic sequence's ground truth.

A live session's trajectory.txt is stamped with capture times; the worker's recording index
(live.avi.txt: index, capture_s, sequence) says which frame of the recording each capture time
is. Which frame of the *sequence* that is comes from the client's sequence numbers when the
client sent the sequence's frames in order from its first (`semap live` with a file), or,
with --by-image, from the picture itself: each recorded frame is matched to the nearest
sequence frame (grey, 80x60, sum of squared differences), as for a browser's fake camera,
which starts and loops where it likes. Then `semap eval traj` (Sim3 alignment) on the pairs.

usage: live_trajectory.py SEMAP SESSION_DIR SEQUENCE_DIR [--by-image]   prints the eval JSON,
with "sequence_in_order": whether the recorded frames are the sequence's in order
"""
import bisect
import json
import os
import subprocess
import sys
import tempfile


def rows(path):
    with open(path) as f:
        return [line.split() for line in f if line.strip() and not line.startswith("#")]


def recording_frames(session_dir, sequence_dir, by_image):
    """(capture_s, sequence frame) for every recorded frame."""
    index = rows(os.path.join(session_dir, "live.avi.txt"))
    if not by_image:
        return [(float(c), int(q)) for _, c, q in index]
    import cv2
    import numpy as np

    def small(image):
        grey = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY) if image.ndim == 3 else image
        return cv2.resize(grey, (80, 60), interpolation=cv2.INTER_AREA).astype(np.float32)

    names = [r[1] for r in rows(os.path.join(sequence_dir, "rgb.txt"))]
    truth = np.stack([small(cv2.imread(os.path.join(sequence_dir, n))) for n in names])
    capture = cv2.VideoCapture(os.path.join(session_dir, "live.avi"))
    out = []
    for _, c, _ in index:
        ok, image = capture.read()
        if not ok:
            break
        d = ((truth - small(image)[None]) ** 2).reshape(len(names), -1).sum(axis=1)
        out.append((float(c), int(d.argmin())))
    return out


def main():
    semap, session_dir, sequence_dir = sys.argv[1:4]
    by_image = "--by-image" in sys.argv[4:]
    frames = sorted(recording_frames(session_dir, sequence_dir, by_image))
    captures = [c for c, _ in frames]
    truth = rows(os.path.join(sequence_dir, "groundtruth.txt"))
    with tempfile.NamedTemporaryFile("w", suffix=".txt", delete=False) as gt:
        for row in rows(os.path.join(session_dir, "map", "trajectory.txt")):
            t = float(row[0])
            k = bisect.bisect_left(captures, t - 1e-4)
            # trajectory.txt prints six decimals: a capture time matches within 1e-4 s.
            if k < len(captures) and abs(captures[k] - t) < 1e-4:
                gt.write(" ".join([row[0]] + truth[frames[k][1]][1:]) + "\n")
    result = subprocess.run(
        [semap, "eval", "traj", "--gt", gt.name, "--est",
         os.path.join(session_dir, "map", "trajectory.txt"), "--align", "sim3", "--json", "-"],
        check=True, capture_output=True, text=True)
    os.unlink(gt.name)
    out = json.loads(result.stdout)
    order = [q for _, q in frames]
    out["sequence_in_order"] = all(a <= b for a, b in zip(order, order[1:]))
    print(json.dumps(out))


if __name__ == "__main__":
    main()
