"""CamVid in memory: the SegNet 11-class split in ../shared/data/camvid, with augmentation.

Frames are 480x360 JPEGs with lossless PNG labels (0..10, 11 = void). All of it fits in a
few hundred MiB, so it is decoded once and augmented on the fly with torch operations.
"""

import pathlib

import cv2
import numpy as np
import torch
import torch.nn.functional as F

CLASSES = ["sky", "building", "pole", "road", "pavement", "tree", "sign", "fence", "car",
           "pedestrian", "bicyclist"]
VOID = 11


def load_split(root, split):
    """Returns (names, images N x 3 x H x W uint8 RGB, labels N x H x W uint8)."""
    image_dir = pathlib.Path(root) / split
    label_dir = pathlib.Path(root) / (split + "annot")
    names = sorted(p.stem for p in image_dir.glob("*.png")) or sorted(
        p.stem for p in image_dir.glob("*.jpg"))
    if not names:
        raise SystemExit(f"no CamVid frames in {image_dir}: is ../shared/data/camvid there?")
    images, labels = [], []
    for name in names:
        image_file = next(image_dir.glob(name + ".*"))
        bgr = cv2.imread(str(image_file), cv2.IMREAD_COLOR)
        label = cv2.imread(str(label_dir / (name + ".png")), cv2.IMREAD_UNCHANGED)
        if bgr is None or label is None or label.shape != bgr.shape[:2]:
            raise SystemExit(f"cannot read {image_file} with its label")
        images.append(torch.from_numpy(np.ascontiguousarray(bgr[:, :, ::-1].transpose(2, 0, 1))))
        labels.append(torch.from_numpy(label))
    return names, torch.stack(images), torch.stack(labels)


def channel_statistics(images):
    """Per-channel mean and standard deviation of RGB values in [0, 1]."""
    x = images.float().div_(255).transpose(0, 1).reshape(3, -1)
    return x.mean(dim=1).tolist(), x.std(dim=1).tolist()


def class_weights(labels, classes):
    """Square root of median-frequency balancing (SegNet's weights, softened).

    A class's frequency is its pixel count over the pixels of the images it appears in;
    SegNet weights each class by median/frequency. Its full strength (poles weigh ~40 times
    roads) costs pixel accuracy, so the square root is used: the rare thin classes still
    count several times more than road and sky.
    """
    counts = torch.zeros(classes, dtype=torch.float64)
    present_pixels = torch.zeros(classes, dtype=torch.float64)
    for label in labels:
        hist = torch.bincount(label.flatten().long(), minlength=VOID + 1)[:classes].double()
        counts += hist
        present_pixels += (hist > 0).double() * label.numel()
    frequency = counts / present_pixels.clamp(min=1)
    weights = (frequency.median() / frequency.clamp(min=1e-12)).sqrt()
    return weights.float()


class Augmenter:
    """Random scale, crop, horizontal flip and colour jitter, drawn from one torch Generator."""

    def __init__(self, crop_size, scale_range, jitter, generator):
        self.crop_w, self.crop_h = crop_size
        self.scale_range = scale_range
        self.jitter = jitter
        self.gen = generator

    def uniform(self, low, high):
        return low + (high - low) * torch.rand((), generator=self.gen).item()

    def __call__(self, image, label):
        """image 3 x H x W uint8, label H x W uint8 -> float image in [0, 1], long label."""
        _, h, w = image.shape
        scale = self.uniform(*self.scale_range)
        sh, sw = max(int(round(h * scale)), 1), max(int(round(w * scale)), 1)
        x = F.interpolate(image[None].float(), size=(sh, sw), mode="bilinear",
                          align_corners=False)[0] / 255
        y = F.interpolate(label[None, None].float(), size=(sh, sw), mode="nearest")[0, 0].long()
        # Pad to the crop with black pixels whose labels are void (ignored by the loss).
        pad_h, pad_w = max(self.crop_h - sh, 0), max(self.crop_w - sw, 0)
        if pad_h or pad_w:
            x = F.pad(x, (0, pad_w, 0, pad_h))
            y = F.pad(y, (0, pad_w, 0, pad_h), value=VOID)
        top = int(torch.randint(0, y.shape[0] - self.crop_h + 1, (), generator=self.gen))
        left = int(torch.randint(0, y.shape[1] - self.crop_w + 1, (), generator=self.gen))
        x = x[:, top:top + self.crop_h, left:left + self.crop_w]
        y = y[top:top + self.crop_h, left:left + self.crop_w]
        if torch.rand((), generator=self.gen) < 0.5:
            x, y = x.flip(-1), y.flip(-1)
        return self.colour_jitter(x), y

    def colour_jitter(self, x):
        """Brightness, contrast and saturation each scaled by a factor in [1-j, 1+j]."""
        j = self.jitter
        x = x * self.uniform(1 - j, 1 + j)
        mean = x.mean()
        x = (x - mean) * self.uniform(1 - j, 1 + j) + mean
        grey = (0.299 * x[0] + 0.587 * x[1] + 0.114 * x[2])[None]
        x = (x - grey) * self.uniform(1 - j, 1 + j) + grey
        return x.clamp_(0, 1)


def confusion(pred, truth, classes):
    """classes x classes counts (row = truth), void pixels left out."""
    keep = truth < classes
    index = truth[keep].long() * classes + pred[keep].long()
    return torch.bincount(index, minlength=classes * classes).reshape(classes, classes)


def scores(matrix):
    """pixel accuracy, class-average accuracy and mean IoU from a confusion matrix."""
    m = matrix.double()
    tp = m.diag()
    per_class = tp / m.sum(dim=1).clamp(min=1)
    iou = tp / (m.sum(dim=1) + m.sum(dim=0) - tp).clamp(min=1)
    present = m.sum(dim=1) > 0
    return {
        "pixel_acc": float(tp.sum() / m.sum().clamp(min=1)),
        "class_avg": float(per_class[present].mean()),
        "miou": float(iou[present].mean()),
        "per_class": [float(v) for v in per_class],
    }
