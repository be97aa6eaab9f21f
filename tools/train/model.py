"""A compact DeepLab-style network for semap's default outdoor model.

DeepLab-v2's ingredients on a backbone small enough to train and run on two CPU cores:
a residual backbone that stops downsampling at output stride 8 and keeps its receptive
field growing with atrous (dilated) convolutions, an atrous spatial pyramid pooling (ASPP)
head, and — as in DeepLab-v3+ — a light decoder that adds the stride-4 features back so
that thin classes (poles, signs) survive the upsampling.

Only operators that OpenCV 4.6's ONNX importer reads are used: Conv, BatchNormalization,
Relu, Add, Concat, and Resize with constant scales (bilinear, half-pixel).
"""

import torch
from torch import nn
import torch.nn.functional as F


def conv_bn_relu(cin, cout, stride=1, dilation=1, kernel=3):
    padding = dilation * (kernel // 2)
    return nn.Sequential(
        nn.Conv2d(cin, cout, kernel, stride, padding, dilation=dilation, bias=False),
        nn.BatchNorm2d(cout),
        nn.ReLU(inplace=True),
    )


class ResidualBlock(nn.Module):
    """Two 3x3 convolutions with an identity (or 1x1) shortcut; dilation for atrous stages."""

    def __init__(self, cin, cout, dilation=1):
        super().__init__()
        self.conv1 = conv_bn_relu(cin, cout, dilation=dilation)
        self.conv2 = nn.Sequential(
            nn.Conv2d(cout, cout, 3, 1, dilation, dilation=dilation, bias=False),
            nn.BatchNorm2d(cout),
        )
        self.shortcut = (
            nn.Identity()
            if cin == cout
            else nn.Sequential(nn.Conv2d(cin, cout, 1, bias=False), nn.BatchNorm2d(cout))
        )

    def forward(self, x):
        return F.relu(self.conv2(self.conv1(x)) + self.shortcut(x))


class Aspp(nn.Module):
    """Parallel atrous branches (DeepLab-v2/v3) fused by a 1x1 projection."""

    def __init__(self, cin, cout, rates):
        super().__init__()
        self.branches = nn.ModuleList(
            [conv_bn_relu(cin, cout, kernel=1)] + [conv_bn_relu(cin, cout, dilation=r) for r in rates]
        )
        self.project = conv_bn_relu(cout * len(self.branches), cout, kernel=1)
        self.dropout = nn.Dropout2d(0.1)

    def forward(self, x):
        return self.dropout(self.project(torch.cat([b(x) for b in self.branches], dim=1)))


class SemapDeepLab(nn.Module):
    """Input N x 3 x H x W (H, W multiples of 8), output N x classes x H x W logits."""

    def __init__(self, classes, width=(16, 32, 64, 96), aspp_width=64, aspp_rates=(3, 6, 9),
                 decoder_width=48):
        super().__init__()
        w1, w2, w3, w4 = width
        self.stem = conv_bn_relu(3, w1, stride=2)                       # stride 2
        self.stage4 = nn.Sequential(conv_bn_relu(w1, w2, stride=2),     # stride 4
                                    ResidualBlock(w2, w2))
        self.stage8 = nn.Sequential(conv_bn_relu(w2, w3, stride=2),     # stride 8
                                    ResidualBlock(w3, w3), ResidualBlock(w3, w3))
        self.atrous = nn.Sequential(ResidualBlock(w3, w4, dilation=2),  # stride 8, dilated
                                    ResidualBlock(w4, w4, dilation=4))
        self.aspp = Aspp(w4, aspp_width, aspp_rates)
        self.skip = conv_bn_relu(w2, 24, kernel=1)
        self.decoder = conv_bn_relu(aspp_width + 24, decoder_width)
        self.classifier = nn.Conv2d(decoder_width, classes, 1)

    def forward(self, x):
        s4 = self.stage4(self.stem(x))
        deep = self.aspp(self.atrous(self.stage8(s4)))
        deep = F.interpolate(deep, scale_factor=2.0, mode="bilinear", align_corners=False)
        fused = self.decoder(torch.cat([deep, self.skip(s4)], dim=1))
        logits = self.classifier(fused)
        return F.interpolate(logits, scale_factor=4.0, mode="bilinear", align_corners=False)
