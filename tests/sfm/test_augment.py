"""Training augmentation: mirroring and zooming keep the geometry exact, colour jitter the loss's frames."""

import math

import pytest
import torch

from depthnormal.geometry import inverse_warp
from depthnormal.losses import DepthNormalLoss
from depthnormal.sfm import TrainConfig, build_models, load_config, train, training_step
from depthnormal.sfm.augment import (
    augment_batch,
    augmentation_generator,
    flip_snippets,
    jitter_colors,
    zoom_snippets,
)
from depthnormal.sfm.cli import main
from depthnormal.sfm.config import QUICK_OBJECTIVE

H, W = 24, 32


def _intrinsics(b: int, skew: float = 0.0) -> torch.Tensor:
    K = torch.tensor([[28.0, skew, 14.2], [0.0, 27.0, 12.7], [0.0, 0.0, 1.0]], dtype=torch.float64)
    return K.expand(b, 3, 3).clone()


def _pose(b: int, seed: int) -> torch.Tensor:
    g = torch.Generator().manual_seed(seed)
    angles = 0.05 * torch.randn(b, 3, generator=g, dtype=torch.float64)
    T = torch.eye(4, dtype=torch.float64).repeat(b, 1, 1)
    for i in range(b):
        a, c, e = angles[i]
        rx = torch.tensor([[1, 0, 0], [0, math.cos(a), -math.sin(a)], [0, math.sin(a), math.cos(a)]])
        ry = torch.tensor([[math.cos(c), 0, math.sin(c)], [0, 1, 0], [-math.sin(c), 0, math.cos(c)]])
        rz = torch.tensor([[math.cos(e), -math.sin(e), 0], [math.sin(e), math.cos(e), 0], [0, 0, 1]])
        T[i, :3, :3] = (rz @ ry @ rx).double()
    T[:, :3, 3] = 0.1 * torch.randn(b, 3, generator=g, dtype=torch.float64)
    return T


def _batch(b: int = 3, s: int = 2, seed: int = 0, skew: float = 0.0) -> dict[str, torch.Tensor]:
    g = torch.Generator().manual_seed(seed)
    return {
        "target": torch.rand(b, 3, H, W, generator=g, dtype=torch.float64),
        "sources": torch.rand(b, s, 3, H, W, generator=g, dtype=torch.float64),
        "intrinsics": _intrinsics(b, skew),
        "depth": 2 + torch.rand(b, 1, H, W, generator=g, dtype=torch.float64),
        "normals": torch.nn.functional.normalize(
            torch.randn(b, 3, H, W, generator=g, dtype=torch.float64), dim=1
        ),
        "poses": torch.stack([_pose(b, seed + k) for k in range(s)], dim=1),
    }


def _warped(batch: dict[str, torch.Tensor], k: int) -> tuple[torch.Tensor, torch.Tensor]:
    out = inverse_warp(batch["sources"][:, k], batch["depth"], batch["poses"][:, k], batch["intrinsics"])
    return out.warped, out.valid


def test_a_mirrored_snippet_warps_to_the_mirrored_warp():
    # Mirroring images, depth, intrinsics and poses together is a mirrored world: the warp of the
    # mirrored source is the mirror of the original warp, pixel for pixel.
    batch = _batch()
    flip = torch.tensor([True, False, True])
    mirrored = flip_snippets(batch, flip)
    for k in range(2):
        warped, valid = _warped(batch, k)
        m_warped, m_valid = _warped(mirrored, k)
        expected = torch.where(flip.view(-1, 1, 1, 1), warped.flip(-1), warped)
        expected_valid = torch.where(flip.view(-1, 1, 1, 1), valid.flip(-1), valid)
        assert torch.equal(m_valid, expected_valid)
        torch.testing.assert_close(m_warped, expected, rtol=0, atol=1e-9)
    assert torch.equal(mirrored["target"][1], batch["target"][1])
    # The normals of a mirrored world: x negated, the map mirrored; still unit vectors.
    torch.testing.assert_close(mirrored["normals"][0, 0], -batch["normals"][0, 0].flip(-1))
    torch.testing.assert_close(mirrored["normals"][0, 1:], batch["normals"][0, 1:].flip(-1))


def test_mirroring_twice_is_the_identity():
    batch = _batch(skew=0.3)
    flip = torch.tensor([True, True, False])
    twice = flip_snippets(flip_snippets(batch, flip), flip)
    for key, value in batch.items():
        torch.testing.assert_close(twice[key], value, rtol=0, atol=1e-12)


def test_a_mirrored_camera_projects_a_mirrored_point_to_the_mirrored_pixel():
    K = _intrinsics(1, skew=0.4)
    mirrored = flip_snippets({**_batch(b=1), "intrinsics": K}, torch.tensor([True]))["intrinsics"]
    point = torch.tensor([0.3, -0.2, 2.5], dtype=torch.float64)
    u = (K[0] @ point)[:2] / point[2]
    u_m = (mirrored[0] @ (point * torch.tensor([-1.0, 1.0, 1.0], dtype=torch.float64)))[:2] / point[2]
    torch.testing.assert_close(u_m, torch.stack([(W - 1) - u[0], u[1]]))


def test_a_zoomed_image_is_the_window_its_intrinsics_describe():
    # Bilinear sampling reproduces a linear ramp exactly, so the zoomed ramp at the pixel where
    # the new intrinsics project a point equals the original ramp where the old ones do.
    b = 3
    v, u = torch.meshgrid(
        torch.arange(H, dtype=torch.float64), torch.arange(W, dtype=torch.float64), indexing="ij"
    )
    ramp = torch.stack([0.01 * u + 0.02 * v, 0.03 * u - 0.01 * v, 0.005 * u]).expand(b, 3, H, W)
    batch = {
        "target": ramp.clone(),
        "sources": ramp[:, None].repeat(1, 2, 1, 1, 1),
        "intrinsics": _intrinsics(b),
    }
    zoom = torch.tensor([1.0, 1.15, 1.4], dtype=torch.float64)
    offset = torch.tensor(
        [[0.0, 0.0], [4.65, 0.0], [0.3 * 0.4 * (W - 1), 0.4 * (H - 1)]], dtype=torch.float64
    )
    out = zoom_snippets(batch, zoom, offset)
    g = torch.Generator().manual_seed(3)
    for i in range(b):
        for _ in range(20):
            u_new = torch.tensor(
                [
                    torch.randint(0, W, (1,), generator=g).item(),
                    torch.randint(0, H, (1,), generator=g).item(),
                ],
                dtype=torch.float64,
            )
            ray = torch.linalg.solve(
                out["intrinsics"][i], torch.cat([u_new, torch.ones(1, dtype=torch.float64)])
            )
            old = (batch["intrinsics"][i] @ ray)[:2] / ray[2]
            expected = torch.stack(
                [0.01 * old[0] + 0.02 * old[1], 0.03 * old[0] - 0.01 * old[1], 0.005 * old[0]]
            )
            ui, vi = int(u_new[0]), int(u_new[1])
            torch.testing.assert_close(out["target"][i, :, vi, ui], expected, rtol=0, atol=1e-10)
            torch.testing.assert_close(out["sources"][i, 1, :, vi, ui], expected, rtol=0, atol=1e-10)
    torch.testing.assert_close(out["target"][0], ramp[0])  # zoom 1, offset 0: unchanged


@pytest.fixture(scope="module")
def explained():
    """Snippets whose targets are their sources warped at a known depth and pose (smooth textures)."""
    b, h, w = 3, 48, 64
    g = torch.Generator().manual_seed(4)
    coarse = torch.rand(b * 2, 3, 7, 9, generator=g, dtype=torch.float64)
    sources = torch.nn.functional.interpolate(coarse, size=(h, w), mode="bicubic", align_corners=True)
    sources = sources.clamp(0, 1).view(b, 2, 3, h, w)
    v = torch.arange(h, dtype=torch.float64).view(1, 1, h, 1)
    u = torch.arange(w, dtype=torch.float64).view(1, 1, 1, w)
    depth = (3.0 + 0.02 * u + 0.01 * v * torch.arange(1, b + 1, dtype=torch.float64).view(b, 1, 1, 1)).expand(
        b, 1, h, w
    )
    K = torch.tensor([[40.0, 0.0, 28.0], [0.0, 40.0, 21.0], [0.0, 0.0, 1.0]], dtype=torch.float64).expand(
        b, 3, 3
    )
    poses = torch.stack([_pose(b, 10), _pose(b, 11)], dim=1)
    target = inverse_warp(sources[:, 0], depth, poses[:, 0], K, padding_mode="border").warped
    sources[:, 1] = sources[:, 0]
    poses[:, 1] = poses[:, 0]
    return {
        "target": target,
        "sources": sources,
        "intrinsics": K.clone(),
        "depth": depth.clone(),
        "poses": poses,
    }


def _residual(batch: dict[str, torch.Tensor]) -> float:
    errors = []
    for k in range(batch["sources"].shape[1]):
        warped, valid = _warped(batch, k)
        errors.append((warped - batch["target"]).abs().mean(1, keepdim=True)[valid])
    return float(torch.cat(errors).mean())


def test_augmented_snippets_still_warp_onto_their_targets_at_the_true_depth_and_pose(explained):
    # The targets are their sources warped at the true depth and pose. Mirrored, they still are,
    # exactly; zoomed, up to the resampling of smooth textures. With the intrinsics left as they
    # were, or the window's offset left out of them, the warp misses (the test's power).
    assert _residual(explained) < 1e-12
    b = explained["target"].shape[0]
    mirrored = flip_snippets(explained, torch.ones(b, dtype=torch.bool))
    assert _residual(mirrored) < 1e-12
    assert _residual({**mirrored, "intrinsics": explained["intrinsics"]}) > 0.01
    offset = torch.tensor([[0.0, 0.0], [5.0, 3.0], [18.9, 14.1]], dtype=torch.float64)
    zoomed = zoom_snippets(explained, torch.full((b,), 1.3, dtype=torch.float64), offset)
    stale = _residual({**zoomed, "intrinsics": explained["intrinsics"]})
    no_offset = zoomed["intrinsics"].clone()
    no_offset[:, :2, 2] += offset
    assert _residual(zoomed) < 0.2 * min(stale, _residual({**zoomed, "intrinsics": no_offset}))
    augmented = augment_batch(explained, augmentation_generator(0, 1), flip=True, zoom=0.3)
    assert _residual(augmented) < 0.1 * _residual({**augmented, "intrinsics": explained["intrinsics"]})


def _colors(seed: int = 0) -> torch.Tensor:
    return torch.rand(2, 3, 8, 9, generator=torch.Generator().manual_seed(seed), dtype=torch.float64)


def test_colour_jitter_is_the_identity_at_unit_factors_and_a_whole_turn():
    x = _colors()
    ones = torch.ones(2, dtype=torch.float64)
    torch.testing.assert_close(jitter_colors(x, ones, ones, ones, torch.zeros(2)), x, rtol=0, atol=1e-12)
    torch.testing.assert_close(jitter_colors(x, ones, ones, ones, ones), x, rtol=0, atol=1e-12)


def test_brightness_contrast_and_saturation_match_their_closed_forms():
    x = 0.8 * _colors(1)
    ones = torch.ones(2, dtype=torch.float64)
    zero = torch.zeros(2, dtype=torch.float64)
    luma = 0.299 * x[:, 0] + 0.587 * x[:, 1] + 0.114 * x[:, 2]
    f = torch.tensor([1.2, 0.7], dtype=torch.float64)
    torch.testing.assert_close(jitter_colors(x, f, ones, ones, zero), (x * f.view(2, 1, 1, 1)).clamp(0, 1))
    mean = luma.mean(dim=(-2, -1)).view(2, 1, 1, 1)
    torch.testing.assert_close(
        jitter_colors(x, ones, f, ones, zero),
        (f.view(2, 1, 1, 1) * x + (1 - f.view(2, 1, 1, 1)) * mean).clamp(0, 1),
    )
    # Saturation 0: every channel the pixel's luma; a literal per-pixel loop as the reference.
    grey = jitter_colors(x, ones, ones, zero, zero)
    for i in range(2):
        for r in range(0, 8, 3):
            for c in range(0, 9, 4):
                y = sum(w * float(x[i, ch, r, c]) for ch, w in enumerate((0.299, 0.587, 0.114)))
                assert grey[i, :, r, c].tolist() == pytest.approx([y, y, y], abs=1e-12)


def test_a_hue_shift_keeps_luma_and_chroma_and_leaves_grey_frames_alone():
    x = 0.5 + 0.2 * (_colors(2) - 0.5)  # no clipping
    ones = torch.ones(2, dtype=torch.float64)
    shifted = jitter_colors(x, ones, ones, ones, torch.tensor([0.1, -0.3], dtype=torch.float64))
    yiq = torch.tensor(
        [[0.299, 0.587, 0.114], [0.595716, -0.274453, -0.321263], [0.211456, -0.522591, 0.311135]],
        dtype=torch.float64,
    )
    a, b = (torch.einsum("ij,njhw->nihw", yiq, t) for t in (x, shifted))
    torch.testing.assert_close(a[:, 0], b[:, 0])
    torch.testing.assert_close(a[:, 1:].norm(dim=1), b[:, 1:].norm(dim=1))
    angle = torch.atan2(b[:, 2], b[:, 1]) - torch.atan2(a[:, 2], a[:, 1])
    wrapped = torch.remainder(angle + math.pi, 2 * math.pi) - math.pi
    torch.testing.assert_close(wrapped[0], torch.full_like(wrapped[0], 0.2 * math.pi))
    assert not torch.allclose(shifted, x, atol=1e-3)
    grey = x[:, :1].expand(2, 3, 8, 9)
    f = torch.tensor([0.8, 1.2], dtype=torch.float64)
    torch.testing.assert_close(jitter_colors(grey, ones, ones, f, f), grey)


def test_the_draws_are_a_function_of_seed_step_and_rank_and_each_transform_its_own():
    batch = _batch(b=8)
    a = augment_batch(batch, augmentation_generator(5, 3), flip=True, zoom=0.2, color=0.2)
    b = augment_batch(batch, augmentation_generator(5, 3), flip=True, zoom=0.2, color=0.2)
    for key in a:
        assert torch.equal(a[key], b[key])
    other = augment_batch(batch, augmentation_generator(5, 3, rank=1), flip=True, zoom=0.2, color=0.2)
    assert not torch.equal(a["target"], other["target"])
    # Turning the colour jitter off leaves the mirroring and zooming draws as they were.
    geometric = augment_batch(batch, augmentation_generator(5, 3), flip=True, zoom=0.2)
    for key in ("target", "sources", "intrinsics", "depth", "poses"):
        assert torch.equal(geometric[key], a[key])
    assert augment_batch(batch, augmentation_generator(5, 3)) is batch


def test_about_half_the_snippets_are_mirrored_and_half_jittered():
    batch = _batch(b=400, s=1)
    out = augment_batch(batch, augmentation_generator(0, 0), flip=True, color=0.2)
    mirrored = out["intrinsics"][:, 0, 2] != batch["intrinsics"][:, 0, 2]
    jittered = (out["network_target"] != out["target"]).flatten(1).any(1)
    assert 160 < int(mirrored.sum()) < 240
    assert 160 < int(jittered.sum()) < 240
    # The objective's frames are never jittered; the networks' inputs are those frames elsewhere.
    flipped_back = flip_snippets(out, mirrored)
    torch.testing.assert_close(flipped_back["target"], batch["target"])
    assert torch.equal(out["network_target"][~jittered], out["target"][~jittered])
    zooms = augment_batch(batch, augmentation_generator(0, 0), zoom=0.15)["intrinsics"][:, 0, 0] / 28.0
    assert float(zooms.min()) >= 1.0
    assert float(zooms.max()) <= 1.15
    assert float(zooms.std()) > 0.03


def test_the_networks_see_the_jittered_frames_and_the_objective_the_recorded_ones():
    disp_net, pose_net = build_models(TrainConfig(net_width=0.125))
    batch = {k: v.float() for k, v in _batch(b=2).items() if k in ("target", "sources", "intrinsics")}
    seen = []
    disp_net.register_forward_hook(lambda module, args, out: seen.append(args[0]))
    jittered = {**batch, "network_target": 1 - batch["target"], "network_sources": 1 - batch["sources"]}
    total, _, _ = training_step(disp_net, pose_net, DepthNormalLoss(QUICK_OBJECTIVE), jittered)
    assert torch.equal(seen[-1], jittered["network_target"])
    plain, _, _ = training_step(disp_net, pose_net, DepthNormalLoss(QUICK_OBJECTIVE), batch)
    assert torch.equal(seen[-1], batch["target"])
    assert float(total.detach()) != float(plain.detach())


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"zoom": 1.5}, "zoom must lie in"),
        ({"zoom": -0.1}, "zoom must lie in"),
        ({"color": 1.0}, "color must lie in"),
    ],
)
def test_out_of_range_strengths_are_named(kwargs, message):
    with pytest.raises(ValueError, match=message):
        augment_batch(_batch(), augmentation_generator(0, 0), **kwargs)


def test_bad_batches_and_parameters_are_named():
    batch = _batch()
    with pytest.raises(ValueError, match=r"batch\['sources'\] must have shape"):
        flip_snippets({**batch, "sources": batch["sources"][:, :, :, :-1]}, torch.ones(3, dtype=torch.bool))
    with pytest.raises(ValueError, match="flip must have one entry per snippet"):
        flip_snippets(batch, torch.ones(2, dtype=torch.bool))
    with pytest.raises(ValueError, match="zoom must be finite and >= 1"):
        zoom_snippets(batch, torch.tensor([1.0, 0.9, 1.0]), torch.zeros(3, 2))
    with pytest.raises(ValueError, match="offset must lie in"):
        zoom_snippets(
            batch, torch.tensor([1.0, 1.1, 1.0]), torch.tensor([[0.0, 0.0], [4.0, 0.0], [0.0, 0.0]])
        )
    with pytest.raises(ValueError, match="images must have shape"):
        jitter_colors(torch.rand(2, 1, 4, 4), *torch.ones(3, 2), torch.zeros(2))


@pytest.mark.parametrize(
    ("field", "value"), [("zoom_augment", 1.2), ("color_augment", 1.0), ("color_augment", float("nan"))]
)
def test_the_config_names_an_out_of_range_strength(field, value):
    with pytest.raises(ValueError, match=field):
        TrainConfig(**{field: value})


def test_an_augmented_run_trains_and_resumes_exactly(tiny, tmp_path):
    options = {"flip_augment": True, "zoom_augment": 0.15, "color_augment": 0.2}
    straight = train(tiny(tmp_path / "straight", **options), progress=False)
    first = train(tiny(tmp_path / "resumed", stage1_steps=5, stage2_steps=0, **options), progress=False)
    resumed = train(tiny(tmp_path / "resumed", **options), resume=first.checkpoint, progress=False)
    assert first.losses + resumed.losses == straight.losses
    assert all(math.isfinite(x) for x in straight.losses)
    plain = train(tiny(tmp_path / "plain"), progress=False)
    assert plain.losses != straight.losses  # the augmentation reached the batches


def test_the_command_line_sets_the_augmentation(tiny_flags, tmp_path):
    out = tmp_path / "run"
    code = main(
        [
            "train",
            *tiny_flags,
            "--out-dir",
            str(out),
            "--flip-augment",
            "--zoom-augment",
            "0.15",
            "--color-augment",
            "0.2",
        ]
    )
    assert code == 0
    config = load_config(out / "config.json")
    assert (config.flip_augment, config.zoom_augment, config.color_augment) == (True, 0.15, 0.2)
