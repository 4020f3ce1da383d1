"""The three pose-change networks: shapes, gradients, the paper's layout."""
import pytest
import torch

from sixdof.networks import ARCHITECTURES, build, n_parameters


@pytest.mark.parametrize("arch", ARCHITECTURES)
@pytest.mark.parametrize("px", [32, 64])
def test_output_shape_and_gradients_reach_every_layer(arch, px):
    torch.manual_seed(0)
    net = build({"architecture": arch, "input_px": px, "width": 0.25})
    xa, xb = torch.randn(4, 4, px, px), torch.randn(4, 4, px, px)
    y = net(xa, xb)
    assert y.shape == (4, 6)
    y.square().mean().backward()
    for name, p in net.named_parameters():
        assert p.grad is not None and p.grad.abs().sum() > 0, f"no gradient reaches {name}"
    if arch != "garon2018":
        assert y.abs().max() <= 1.0  # tanh output


def test_paper_network_at_full_size():
    net = build({"architecture": "garon2018", "input_px": 150, "width": 1.0}).eval()
    with torch.no_grad():
        z = net.trunk(torch.cat([net.stream_a(torch.zeros(1, 4, 150, 150)), net.stream_b(torch.zeros(1, 4, 150, 150))], 1))
    # streams: conv3-96 -> pool -> fire-48-96 (+96 skip) -> pool: 192 each, 384 concatenated;
    # fire-96-384 (+384) -> 768, fire-192-768 (+768) -> 1536, fire-384-768 (+1536) -> 2304; 150 / 2^5 -> 4
    assert z.shape == (1, 2304, 4, 4)
    assert net.head[1].in_features == 2304 * 16 and net.head[1].out_features == 500
    assert 2e7 < n_parameters(net) < 2.5e7
    release = build({"architecture": "garon2018_release", "input_px": 150, "width": 1.0})
    assert release.head[1].in_features == 1536 * 16   # the release's 4x4x1536


def test_unknown_architecture():
    with pytest.raises(ValueError, match="architecture"):
        build({"architecture": "resnet", "input_px": 64})
    with pytest.raises(ValueError, match="too small"):
        build({"architecture": "garon2018", "input_px": 16})


@pytest.mark.parametrize("arch", ARCHITECTURES)
def test_batch_norm_folding_keeps_the_outputs(arch):
    """The trackers' folded copy against the network itself, with non-trivial BN statistics
    (a few training-mode passes on shifted, scaled inputs)."""
    from torch import nn

    from sixdof.networks import channels_last, for_inference

    torch.manual_seed(1)
    net = build({"architecture": arch, "input_px": 48, "width": 0.25})
    net.train()
    with torch.no_grad():
        for _ in range(3):
            net(3 * torch.randn(8, 4, 48, 48) + 1, torch.randn(8, 4, 48, 48) - 2)
    net.eval()
    folded = for_inference(net)
    assert not any(isinstance(m, (nn.BatchNorm1d, nn.BatchNorm2d)) for m in folded.modules())
    assert any(isinstance(m, nn.BatchNorm2d) for m in net.modules())  # the original is untouched
    xa, xb = torch.randn(2, 4, 48, 48), torch.randn(2, 4, 48, 48)
    with torch.no_grad():
        ref, out = net(xa, xb), folded(xa, xb)
        out_cl = folded(*channels_last(xa, xb))
    assert ref.abs().max() > 1e-3
    torch.testing.assert_close(out, ref, rtol=1e-4, atol=1e-5)
    torch.testing.assert_close(out_cl, ref, rtol=1e-4, atol=1e-5)  # the trackers' input layout
