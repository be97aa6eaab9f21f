#!/usr/bin/python3
"""Exports a trained SemapDeepLab to ONNX for OpenCV's dnn module, with semap's manifest.

  tools/train/export.py RUN_DIR/final.pt --out models/semap-deeplab-camvid

Writes model.onnx (opset 11: Conv, Relu, Add, Concat, Resize — all read by OpenCV 4.6) and
manifest.json, then loads the file with cv2.dnn and checks that it gives torch's logits on
inputs of two sizes, so a model that semap could not run is never written.
"""

import argparse
import json
import pathlib

import cv2
import numpy as np
import torch

import camvid
from model import SemapDeepLab

# Largest |OpenCV - torch| logit difference accepted: float32 reorderings only.
TOLERANCE = 1e-3
MAX_MODEL_BYTES = 10 * 1024 * 1024  # the repository's limit for committed weights


def parse_args():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    p.add_argument("weights", help="final.pt (or checkpoint.pt) written by train.py")
    p.add_argument("--out", required=True, help="model directory to write")
    p.add_argument("--name", default="semap-deeplab-camvid")
    p.add_argument("--width", type=int, default=480, help="network input width, pixels")
    return p.parse_args()


def manifest(name, mean, std, width, args):
    return {
        "name": name,
        "description": (
            "semap's own DeepLab-style network (residual backbone at output stride 8, atrous "
            "stages, ASPP, stride-4 decoder), trained from scratch on the CamVid train split by "
            "tools/train/train.py; see README.md beside this file for the recipe and scores."),
        "format": "onnx",
        "files": {"model": "model.onnx"},
        "input": {
            "width": width,
            "height": width * 3 // 4,
            "keep_aspect": True,
            "size_multiple": 8,  # the network downsamples three times
            "scale": 1 / 255,
            "mean": mean,
            "std": std,
            "channel_order": "RGB",
        },
        "class_set": "camvid11",
        "output_channels": camvid.CLASSES,
        "training": {k: args[k] for k in ("epochs", "batch", "lr", "crop", "scale", "seed")},
    }


def check_with_opencv(model, onnx_file):
    net = cv2.dnn.readNetFromONNX(str(onnx_file))
    rng = np.random.default_rng(0)
    for h, w in [(360, 480), (272, 480)]:
        x = rng.standard_normal((1, 3, h, w)).astype(np.float32)
        net.setInput(x)
        got = net.forward()
        with torch.no_grad():
            want = model(torch.from_numpy(x)).numpy()
        diff = float(np.abs(got - want).max())
        if got.shape != want.shape or diff > TOLERANCE:
            raise SystemExit(f"OpenCV disagrees with torch at {w}x{h}: shape {got.shape}, "
                             f"max difference {diff}")
        print(f"OpenCV matches torch at {w}x{h} (max difference {diff:.2e})")


def main():
    args = parse_args()
    state = torch.load(args.weights)
    model = SemapDeepLab(len(camvid.CLASSES))
    model.load_state_dict(state["model"])
    model.eval()

    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    onnx_file = out / "model.onnx"
    partial = out / "model.onnx.partial"
    dummy = torch.zeros(1, 3, args.width * 3 // 4, args.width)
    torch.onnx.export(model, dummy, str(partial), opset_version=11, input_names=["image"],
                      output_names=["logits"], do_constant_folding=True)
    check_with_opencv(model, partial)
    size = partial.stat().st_size
    if size > MAX_MODEL_BYTES:
        raise SystemExit(f"model.onnx is {size} bytes, over the {MAX_MODEL_BYTES}-byte limit")
    partial.replace(onnx_file)
    text = json.dumps(manifest(args.name, state["mean"], state["std"], args.width,
                               state["args"]), indent=2)
    (out / "manifest.json").write_text(text + "\n")
    print(f"wrote {onnx_file} ({size} bytes) and {out / 'manifest.json'}")


if __name__ == "__main__":
    main()
