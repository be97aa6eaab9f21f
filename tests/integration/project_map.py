"""An evaluation of a `semap map` output written apart from semap's: the map's points (map.ply,
read by meshio) projected into every labelled frame with the frame's pose (keyframes.json),
z-buffered, against the truth (cropped as semap rectifies undistorted frames) and the single-
frame predictions of `semap segment`. Prints JSON: pixels, and pixel accuracy of single, fused,
CRF and the ceiling (each point labelled with the truth at its pixel in its own keyframe).
Usage: project_map.py MAP_DIR LABEL_DIR SEGMENT_DIR"""
import json
import sys

import cv2
import meshio
import numpy as np


def rotation(x, y, z, w):
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def main(map_dir, label_dir, segment_dir):
    cloud = meshio.read(f"{map_dir}/map.ply")
    points = cloud.points.astype(np.float64)
    data = cloud.point_data
    fused, crf = data["label"].astype(int), data["crf_label"].astype(int)
    keyframe, dynamic = data["keyframe"].astype(int), data["dynamic"].astype(bool)
    doc = json.load(open(f"{map_dir}/keyframes.json"))
    cam, raw = doc["camera"], doc["input_camera"]
    width, height = cam["width"], cam["height"]
    x0, y0 = round(raw["cx"] - cam["cx"]), round(raw["cy"] - cam["cy"])
    classes = len(doc["classes"]["classes"])

    def truth_of(frame):
        truth = cv2.imread(f"{label_dir}/{frame['name']}.png", cv2.IMREAD_UNCHANGED)
        return None if truth is None else truth[y0:y0 + height, x0:x0 + width]

    def pixels_in(frame):
        r = rotation(*frame["rotation_xyzw"])
        c = (points - np.array(frame["translation"])) @ r / frame["scale"]
        z = c[:, 2]
        z_safe = np.where(z > 1e-6, z, 1.0)
        u = np.floor(cam["fx"] * c[:, 0] / z_safe + cam["cx"] + 0.5).astype(int)
        v = np.floor(cam["fy"] * c[:, 1] / z_safe + cam["cy"] + 0.5).astype(int)
        return u, v, z, (z > 1e-6) & (u >= 0) & (v >= 0) & (u < width) & (v < height)

    own_truth = np.full(len(points), classes)  # void or unknown: never right
    for frame in doc["frames"]:
        if frame["keyframe"] < 0:
            continue
        truth, mine = truth_of(frame), keyframe == frame["keyframe"]
        u, v, _, inside = pixels_in(frame)
        at = mine & inside
        own_truth[at] = np.where(truth[v[at], u[at]] < classes, truth[v[at], u[at]], classes)
    pixels, correct = 0, np.zeros(4)
    for frame in doc["frames"]:
        truth = truth_of(frame)
        if truth is None:
            continue
        single = cv2.imread(f"{segment_dir}/{frame['name']}.png", cv2.IMREAD_UNCHANGED)
        single = single[y0:y0 + height, x0:x0 + width]
        u, v, z, seen = pixels_in(frame)
        seen &= ~dynamic | (keyframe == frame["keyframe"])
        index = np.where(seen)[0]
        index = index[np.argsort(-z[index], kind="stable")]  # far first: the nearest writes last
        nearest = np.full((height, width), -1)
        nearest[v[index], u[index]] = index
        hit = (nearest >= 0) & (truth < classes)
        point, t = nearest[hit], truth[hit]
        pixels += len(t)
        correct += [(single[hit] == t).sum(), (fused[point] == t).sum(), (crf[point] == t).sum(),
                    (own_truth[point] == t).sum()]
    accuracy = correct / max(pixels, 1)
    print(json.dumps({"pixels": int(pixels), "single_pixel_avg": accuracy[0],
                      "fused_pixel_avg": accuracy[1], "crf_pixel_avg": accuracy[2],
                      "ceiling_pixel_avg": accuracy[3]}))


if __name__ == "__main__":
    main(*sys.argv[1:4])
