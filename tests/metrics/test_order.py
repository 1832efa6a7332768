"""Depth order (Spearman's ρ) against a literal re-statement and its invariances."""

import numpy as np
import pytest
import torch

from depthnormal.metrics import depth_metrics, depth_order
from depthnormal.metrics.order import tied_ranks
from depthnormal.sfm.evaluate import constant_predictor, evaluate_predictor, metrics_table


def spearman_by_definition(p: np.ndarray, g: np.ndarray) -> float:
    """Ranks counted pair by pair (ties: the mean of the places they share), then Pearson."""

    def ranks(x):
        below = (x[None, :] < x[:, None]).sum(1)
        equal = (x[None, :] == x[:, None]).sum(1)
        return below + (equal - 1) / 2

    return float(np.corrcoef(ranks(p), ranks(g))[0, 1])


def test_tied_ranks_are_the_pairwise_counts():
    g = torch.Generator().manual_seed(0)
    values = torch.randint(0, 6, (200,), generator=g).double()  # many ties
    x = values.numpy()
    expected = (x[None, :] < x[:, None]).sum(1) + ((x[None, :] == x[:, None]).sum(1) - 1) / 2
    assert torch.equal(tied_ranks(values), torch.from_numpy(expected))


@pytest.mark.parametrize("quantised", [False, True])
def test_depth_order_matches_the_definition_per_image(quantised):
    g = torch.Generator().manual_seed(1)
    gt = torch.rand(3, 1, 9, 11, generator=g, dtype=torch.float64) * 30 + 1
    gt[0, 0, 0, :4] = 0.0  # no ground truth: ignored
    gt[2, 0, 3, 3] = 95.0  # beyond the cap: ignored
    pred = gt + 8 * torch.randn(gt.shape, generator=g, dtype=torch.float64).abs()
    if quantised:  # ties in the prediction and the ground truth
        pred, gt = pred.round(), gt.round().clamp_min(0.0)
    got = depth_order(pred, gt, per_image=True)
    for i in range(3):
        m = ((gt[i] > 1e-3) & (gt[i] < 80)).numpy()
        expected = spearman_by_definition(pred[i].numpy()[m], gt[i].numpy()[m])
        assert got[i].item() == pytest.approx(expected, abs=1e-12)
    assert depth_order(pred, gt).item() == pytest.approx(got.mean().item(), abs=1e-15)
    assert got.min() > 0.3  # neither trivial end
    assert got.max() < 0.99


def test_increasing_maps_keep_the_order_and_inversion_flips_it():
    g = torch.Generator().manual_seed(2)
    gt = torch.rand(2, 1, 8, 8, generator=g, dtype=torch.float64) * 10 + 1
    pred = gt * (1 + 0.5 * torch.rand(gt.shape, generator=g, dtype=torch.float64))
    rho = depth_order(pred, gt, per_image=True)
    for transformed in (pred * 1e-3, pred.log(), pred**3 + 5):
        assert torch.allclose(depth_order(transformed, gt, per_image=True), rho, atol=1e-14)
    assert torch.allclose(depth_order(1 / pred, gt, per_image=True), -rho, atol=1e-14)
    assert depth_order(gt.sqrt(), gt).item() == pytest.approx(1.0, abs=1e-14)


def test_constant_maps_have_no_order_not_nan():
    gt = torch.rand(2, 1, 6, 6, dtype=torch.float64) + 1
    assert depth_order(torch.full_like(gt, 3.0), gt, per_image=True).tolist() == [0.0, 0.0]
    assert depth_order(gt, torch.full_like(gt, 3.0)).item() == 0.0


def test_only_the_evaluated_pixels_count():
    g = torch.Generator().manual_seed(3)
    gt = torch.rand(1, 1, 40, 60, generator=g, dtype=torch.float64) * 20 + 1
    pred = gt + torch.rand(gt.shape, generator=g, dtype=torch.float64) * 5
    valid = torch.rand(gt.shape, generator=g) > 0.3
    scrambled = torch.where(valid, pred, torch.rand(gt.shape, generator=g, dtype=torch.float64))
    for crop in (None, "garg"):
        a = depth_order(pred, gt, valid=valid, crop=crop)
        assert depth_order(scrambled, gt, valid=valid, crop=crop).item() == a.item()
    assert depth_order(scrambled, gt).item() < depth_order(pred, gt).item()


def test_refusals_name_the_argument():
    gt = torch.rand(1, 1, 4, 4) + 1
    with pytest.raises(ValueError, match="prediction"):
        depth_order(torch.full_like(gt, float("nan")), gt)
    with pytest.raises(ValueError, match="ground_truth"):
        depth_order(gt, gt[..., :3])
    with pytest.raises(ValueError, match="no valid pixel"):
        depth_order(gt, torch.zeros_like(gt))
    # The same pixels and checks as depth_metrics.
    with pytest.raises(ValueError, match="min_depth"):
        depth_metrics(gt, gt, min_depth=5.0, max_depth=1.0)
    with pytest.raises(ValueError, match="min_depth"):
        depth_order(gt, gt, min_depth=5.0, max_depth=1.0)


def test_evaluation_reports_the_order_beside_the_kitti_metrics():
    g = torch.Generator().manual_seed(4)
    items = [
        {"image": torch.rand(3, 8, 10, generator=g), "depth": torch.rand(1, 8, 10, generator=g) + 1}
        for _ in range(5)
    ]
    exact = evaluate_predictor(lambda images, batch: batch["depth"], items, batch_size=2)
    inverted = evaluate_predictor(lambda images, batch: 1 / batch["depth"], items, batch_size=2)
    constant = evaluate_predictor(constant_predictor(2.0), items, batch_size=2)
    assert exact["depth_order"] == pytest.approx(1.0, abs=1e-12)
    assert inverted["depth_order"] == pytest.approx(-1.0, abs=1e-12)
    assert constant["depth_order"] == 0.0
    assert "depth order ρ" in metrics_table({"exact": exact}).splitlines()[0]
