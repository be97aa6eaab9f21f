#!/usr/bin/python3
"""Trains semap's default outdoor model (SemapDeepLab) on the CamVid train split.

  tools/train/train.py --out tools/train/runs/camvid [--epochs 150] [--seed 1]

Every epoch ends with a checkpoint (checkpoint.pt, replaced atomically) and a line in
log.jsonl: training loss, learning rate, seconds, and accuracy on the held-out frames.
Rerunning the same command resumes from the last checkpoint, so an interruption costs at
most one epoch; each epoch's randomness is seeded from (seed, epoch), so a resumed run
gives the same weights as an uninterrupted one.
"""

import argparse
import json
import os
import pathlib
import random
import time

import numpy as np
import torch
import torch.nn.functional as F

import camvid
from model import SemapDeepLab

HERE = pathlib.Path(__file__).resolve().parent
DEFAULT_DATA = HERE.parent.parent.parent / "shared" / "data" / "camvid"


def parse_args():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    p.add_argument("--data", default=os.environ.get("SEMAP_CAMVID", str(DEFAULT_DATA)),
                   help="CamVid root with train/ trainannot/ (default ../shared/data/camvid)")
    p.add_argument("--out", required=True, help="run directory (checkpoint, log, weights)")
    p.add_argument("--epochs", type=int, default=150)
    p.add_argument("--batch", type=int, default=8)
    p.add_argument("--lr", type=float, default=2e-3, help="AdamW base learning rate")
    p.add_argument("--weight-decay", type=float, default=1e-4)
    p.add_argument("--poly-power", type=float, default=0.9,
                   help="lr = base * (1 - step/steps)^power, DeepLab's schedule")
    p.add_argument("--crop", type=int, nargs=2, default=[320, 240], metavar=("W", "H"))
    p.add_argument("--scale", type=float, nargs=2, default=[0.75, 1.5], metavar=("MIN", "MAX"),
                   help="random rescaling of the 480x360 frames before cropping")
    p.add_argument("--jitter", type=float, default=0.25, help="colour jitter strength")
    p.add_argument("--val-every", type=int, default=10,
                   help="every N-th training frame (sorted by name) is held out for validation")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--threads", type=int, default=2)
    return p.parse_args()


def seed_everything(seed):
    random.seed(seed)
    np.random.seed(seed % 2**32)
    torch.manual_seed(seed)


def split_holdout(names, images, labels, every):
    held = [i for i in range(len(names)) if i % every == every - 1]
    kept = [i for i in range(len(names)) if i % every != every - 1]
    return (images[kept], labels[kept]), (images[held], labels[held])


@torch.no_grad()
def evaluate(model, images, labels, mean, std):
    model.eval()
    matrix = torch.zeros(len(camvid.CLASSES), len(camvid.CLASSES), dtype=torch.long)
    for image, label in zip(images, labels):
        x = normalise(image[None].float() / 255, mean, std)
        pred = model(x).argmax(dim=1)[0]
        matrix += camvid.confusion(pred, label, len(camvid.CLASSES))
    model.train()
    return camvid.scores(matrix)


def normalise(x, mean, std):
    return (x - torch.tensor(mean).view(1, 3, 1, 1)) / torch.tensor(std).view(1, 3, 1, 1)


def save_atomically(obj, path):
    tmp = path.with_suffix(path.suffix + ".partial")
    torch.save(obj, tmp)
    os.replace(tmp, path)


def main():
    args = parse_args()
    torch.set_num_threads(args.threads)
    torch.use_deterministic_algorithms(True)
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)

    names, images, labels = camvid.load_split(args.data, "train")
    (train_x, train_y), (val_x, val_y) = split_holdout(names, images, labels, args.val_every)
    mean, std = camvid.channel_statistics(train_x)
    weights = camvid.class_weights(train_y, len(camvid.CLASSES))
    print(f"{len(train_x)} training frames, {len(val_x)} held out; mean {mean} std {std}")
    print("class weights", [round(w, 2) for w in weights.tolist()])

    seed_everything(args.seed)
    model = SemapDeepLab(len(camvid.CLASSES))
    optimiser = torch.optim.AdamW(model.parameters(), lr=args.lr, weight_decay=args.weight_decay)
    steps_per_epoch = len(train_x) // args.batch
    total_steps = steps_per_epoch * args.epochs
    first_epoch = 0

    checkpoint_file = out / "checkpoint.pt"
    if checkpoint_file.exists():
        state = torch.load(checkpoint_file)
        if state["args"]["epochs"] != args.epochs or state["args"]["seed"] != args.seed:
            raise SystemExit(f"{checkpoint_file} is from a run with other --epochs/--seed")
        model.load_state_dict(state["model"])
        optimiser.load_state_dict(state["optimiser"])
        first_epoch = state["epoch"] + 1
        print(f"resuming after epoch {state['epoch'] + 1} from {checkpoint_file}")

    model.train()
    for epoch in range(first_epoch, args.epochs):
        started = time.time()
        seed_everything(args.seed * 100003 + epoch)  # dropout draws
        gen = torch.Generator().manual_seed(args.seed * 7919 + epoch)
        augment = camvid.Augmenter(args.crop, args.scale, args.jitter, gen)
        order = torch.randperm(len(train_x), generator=gen)
        loss_sum = 0.0
        for step in range(steps_per_epoch):
            global_step = epoch * steps_per_epoch + step
            lr = args.lr * (1 - global_step / total_steps) ** args.poly_power
            for group in optimiser.param_groups:
                group["lr"] = lr
            batch = [augment(train_x[i], train_y[i])
                     for i in order[step * args.batch:(step + 1) * args.batch].tolist()]
            x = normalise(torch.stack([b[0] for b in batch]), mean, std)
            y = torch.stack([b[1] for b in batch])
            loss = F.cross_entropy(model(x), y, weight=weights, ignore_index=camvid.VOID)
            optimiser.zero_grad(set_to_none=True)
            loss.backward()
            optimiser.step()
            loss_sum += loss.item()

        val = evaluate(model, val_x, val_y, mean, std)
        record = {"epoch": epoch + 1, "loss": loss_sum / steps_per_epoch, "lr": lr,
                  "seconds": round(time.time() - started, 1),
                  "val_pixel_acc": val["pixel_acc"], "val_class_avg": val["class_avg"],
                  "val_miou": val["miou"]}
        print(json.dumps(record), flush=True)
        with open(out / "log.jsonl", "a") as log:
            log.write(json.dumps(record) + "\n")
        save_atomically({"model": model.state_dict(), "optimiser": optimiser.state_dict(),
                         "epoch": epoch, "args": vars(args), "mean": mean, "std": std},
                        checkpoint_file)

    save_atomically({"model": model.state_dict(), "mean": mean, "std": std,
                     "args": vars(args), "classes": camvid.CLASSES}, out / "final.pt")
    print(f"done: {out / 'final.pt'}")


if __name__ == "__main__":
    main()
