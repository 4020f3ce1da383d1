"""Two-stream pose-change regressors: input the render at the previous pose (``x_pred``) and the
observed crop (``x_obs``), each RGB-D (4 channels, normalised), output the pose change (6 values,
:func:`sixdof.synth.encode_labels`).

- ``garon2018``: the paper's figure 3. Per stream conv3-96 then fire-48-96; concatenation;
  fire-96-384, fire-192-768, fire-384-768; dropout 0.5, FC-500, FC-6. Every layer is followed by a
  2 x 2 max-pool and has a DenseNet-like skip (its input concatenated to its output, before the
  pool); every layer but FC-6 has batch norm and ELU.
- ``garon2018_release``: the smaller variant of the authors' release (REFERENCE.md): conv3x3
  stride 2 to 64, fire(32, 64) + skip (128), pool; streams concatenated (256); fire(64, 256),
  fire(128, 512), fire(256, 512), each + skip and pool; dropout, FC-500, FC-6, tanh.
- ``garon2017``: Garon & Lalonde 2017. Per stream conv5x5-24, BN, ELU, pool; concatenation;
  3 x (conv3x3-48, BN, ELU, pool); dropout 0.5; FC-50; FC-6; tanh.

``width`` multiplies every channel count (the paper: 1.0), ``input_px`` is the crop side (the
paper: 150). :func:`build` makes a network from its JSON-able spec, which is what a saved model
stores (:mod:`sixdof.training`).
"""
from __future__ import annotations

import torch
from torch import nn

ARCHITECTURES = ("garon2018", "garon2018_release", "garon2017")


def _c(n: float, width: float) -> int:
    return max(4, int(round(n * width)))


class Fire(nn.Module):
    """SqueezeNet's fire module: 1x1 squeeze to ``s`` channels, then 1x1 and 3x3 expansions of
    ``e / 2`` each, concatenated (``e`` channels); BN and ELU after each convolution."""

    def __init__(self, c_in: int, s: int, e: int):
        super().__init__()
        self.squeeze = nn.Sequential(nn.Conv2d(c_in, s, 1), nn.BatchNorm2d(s), nn.ELU())
        self.e1 = nn.Sequential(nn.Conv2d(s, e // 2, 1), nn.BatchNorm2d(e // 2), nn.ELU())
        self.e3 = nn.Sequential(nn.Conv2d(s, e - e // 2, 3, padding=1), nn.BatchNorm2d(e - e // 2), nn.ELU())
        self.out_channels = e

    def forward(self, x):
        z = self.squeeze(x)
        return torch.cat([self.e1(z), self.e3(z)], 1)


class SkipPool(nn.Module):
    """``maxpool2(cat(layer(x), x))``: the DenseNet-like skip of the paper, then the 2 x 2 pool."""

    def __init__(self, layer: nn.Module, c_in: int, c_layer: int):
        super().__init__()
        self.layer, self.pool = layer, nn.MaxPool2d(2)
        self.out_channels = c_in + c_layer

    def forward(self, x):
        return self.pool(torch.cat([self.layer(x), x], 1))


def _conv_bn_elu(c_in, c_out, k, stride=1):
    return nn.Sequential(nn.Conv2d(c_in, c_out, k, stride=stride, padding=k // 2), nn.BatchNorm2d(c_out), nn.ELU())


class TwoStreamNet(nn.Module):
    """Two streams (same layout, separate weights), concatenated, a trunk, and the regressor."""

    def __init__(self, stream_a: nn.Module, stream_b: nn.Module, trunk: nn.Module, head: nn.Module, tanh: bool):
        super().__init__()
        self.stream_a, self.stream_b, self.trunk, self.head = stream_a, stream_b, trunk, head
        self.tanh = tanh

    def forward(self, x_pred, x_obs):
        z = self.trunk(torch.cat([self.stream_a(x_pred), self.stream_b(x_obs)], 1))
        y = self.head(torch.flatten(z, 1))
        return torch.tanh(y) if self.tanh else y


def _head(n_in: int, fc: int) -> nn.Module:
    return nn.Sequential(nn.Dropout(0.5), nn.Linear(n_in, fc), nn.BatchNorm1d(fc), nn.ELU(), nn.Linear(fc, 6))


def _spatial(input_px: int, n_halvings: int) -> int:
    s = input_px
    for _ in range(n_halvings):
        s //= 2
    if s < 1:
        raise ValueError(f"input of {input_px} px is too small for {n_halvings} halvings")
    return s


def _fire_trunk(c_in: int, layers, width: float):
    """Fire modules ``(squeeze, expand)`` in sequence, each with its skip and pool."""
    blocks = []
    for s, e in layers:
        blocks.append(SkipPool(Fire(c_in, _c(s, width), _c(e, width)), c_in, _c(e, width)))
        c_in = blocks[-1].out_channels
    return nn.Sequential(*blocks), c_in


def _garon2018_like(input_px, width, c0, stem_stride, stream_fire, trunk, tanh):
    """A stem conv (3x3, BN, ELU; pooled when its stride is 1) and one fire per stream, the
    streams concatenated, a fire trunk, and the FC-500 / FC-6 head."""
    def stream():
        stem = _conv_bn_elu(4, _c(c0, width), 3, stride=stem_stride)
        if stem_stride == 1:
            stem = nn.Sequential(stem, nn.MaxPool2d(2))
        fire, c = _fire_trunk(_c(c0, width), [stream_fire], width)
        return nn.Sequential(stem, fire), c

    sa, c = stream()
    sb, _ = stream()
    body, ch = _fire_trunk(2 * c, trunk, width)
    side = _spatial(input_px if stem_stride == 1 else (input_px + 1) // 2, 4 + (stem_stride == 1) * 1)
    return TwoStreamNet(sa, sb, body, _head(ch * side * side, 500), tanh=tanh)


def _garon2018(input_px, width):
    return _garon2018_like(input_px, width, 96, 1, (48, 96), ((96, 384), (192, 768), (384, 768)), tanh=False)


def _garon2018_release(input_px, width):
    return _garon2018_like(input_px, width, 64, 2, (32, 64), ((64, 256), (128, 512), (256, 512)), tanh=True)


def _garon2017(input_px, width):
    def stream():
        return nn.Sequential(_conv_bn_elu(4, _c(24, width), 5), nn.MaxPool2d(2))

    c = 2 * _c(24, width)
    layers = []
    for _ in range(3):
        layers += [_conv_bn_elu(c, _c(48, width), 3), nn.MaxPool2d(2)]
        c = _c(48, width)
    side = _spatial(input_px, 4)
    head = nn.Sequential(nn.Dropout(0.5), nn.Linear(c * side * side, 50), nn.BatchNorm1d(50), nn.ELU(), nn.Linear(50, 6))
    return TwoStreamNet(stream(), stream(), nn.Sequential(*layers), head, tanh=True)


def build(spec: dict) -> TwoStreamNet:
    """A network from ``{"architecture": ..., "input_px": ..., "width": ...}``."""
    arch = spec.get("architecture")
    builders = {"garon2018": _garon2018, "garon2018_release": _garon2018_release, "garon2017": _garon2017}
    if arch not in builders:
        raise ValueError(f"unknown architecture {arch!r}; choose one of {ARCHITECTURES}")
    return builders[arch](int(spec["input_px"]), float(spec.get("width", 1.0)))


def n_parameters(net: nn.Module) -> int:
    return sum(p.numel() for p in net.parameters())


def for_inference(net: TwoStreamNet) -> TwoStreamNet:
    """A copy of ``net`` in eval mode with every batch norm folded into the convolution or linear
    layer before it (BN's running statistics :math:`\\mu, \\sigma^2`, scale :math:`\\gamma`, shift
    :math:`\\beta`):

    .. math:: W' = W \\frac{\\gamma}{\\sqrt{\\sigma^2 + \\epsilon}}, \\qquad
              b' = (b - \\mu) \\frac{\\gamma}{\\sqrt{\\sigma^2 + \\epsilon}} + \\beta

    (per output channel). Same outputs up to float rounding (tested), one layer less per block:
    for the trackers, which run a small network on one crop at a time. The copy's weights are in
    the channels-last memory layout, for which the CPU's convolution kernels are faster: the
    default tracker's network (48 px, width 0.25, 1 thread) took 8.8 against 4.7 ms for a batch
    of 4 crops (7.7 ms traced and frozen), 2.5 against 1.8 ms for one, with NCHW inputs
    (3.9 / 1.5 ms with channels-last inputs, :func:`channels_last`)."""
    import copy

    from torch.nn.utils.fusion import fuse_conv_bn_eval, fuse_linear_bn_eval

    net = copy.deepcopy(net).eval()
    for seq in [m for m in net.modules() if isinstance(m, nn.Sequential)]:
        layers = list(seq.children())
        for i in range(len(layers) - 1):
            a, b = layers[i], layers[i + 1]
            if isinstance(a, nn.Conv2d) and isinstance(b, nn.BatchNorm2d):
                seq[i], seq[i + 1] = fuse_conv_bn_eval(a, b), nn.Identity()
            elif isinstance(a, nn.Linear) and isinstance(b, nn.BatchNorm1d):
                seq[i], seq[i + 1] = fuse_linear_bn_eval(a, b), nn.Identity()
    return net.to(memory_format=torch.channels_last)


def channels_last(*xs):
    """The (N, C, H, W) input tensors in the channels-last memory layout (same values), the layout
    of :func:`for_inference`'s weights."""
    return tuple(x.contiguous(memory_format=torch.channels_last) for x in xs)
