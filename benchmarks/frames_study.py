"""What the frames loader's options do to depth learned from a slow hand-held video.

Renders a phone-like video of a ``room`` scene (4:3 frames, a 65 degree field of view)
whose camera moves at ``--speed`` times the room family's hand-held pace (the room
camera moves about 1.7 cm a frame; real hand-held footage is slower still) after
``--static`` frames at rest, with sensor noise, and exports it as a frames folder
(:func:`depthnormal.synthetic.export.write_frames`). A second video of another room
is the held-out test video (both made by :mod:`benchmarks.hand_held`). For each variant of
:class:`~depthnormal.sfm.data.frames.FrameFolder` -- every frame at stride 1, static
frames dropped, strides (1, 2, 4), frame stride 5, the dropped frames at strides
(1, 2, 4), stride 1 at twice the resolution, strides (4, 8, 16) and (8, 16, 32) -- the
quick recipe trains the same number of steps from the same seed
(``depthnormal.sfm.train`` with the datasets given). The "from the street network"
variants start instead from a network trained on the synthetic street scenes
(``init_from``; the quick recipe's main job, trained first unless ``--pretrained``
names its checkpoint), at the quick recipe's learning rate or at 1e-4, and one row
scores that network as it is. The "+ N street sequences" variants train on the video's
snippets and those of N synthetic street sequences together
(:func:`~depthnormal.sfm.data.with_synthetic_prior`, ``prior_sequences``); "+ N walked
rooms" those of N synthetic rooms walked through (``prior_scenes="rooms"``,
:func:`~depthnormal.sfm.data.walked_rooms`), and "+ N street sequences + N walked rooms"
both; ", matched exposure" trains with ``match_exposure`` (for ``--exposure``, videos whose
exposure drifts), ", L1" with the paper's L1 photometric term instead of the quick recipe's
SSIM + L1; ", undistorted" reads the frames through ``--distortion`` (videos recorded through a
lens with that distortion; ``FrameFolder(distortion=...)``, scored on the undistorted frames and
depth maps as ``depthnormal evaluate --distortion`` scores them) where the others read them as
pinhole frames; ", mirrored + colour jitter" with monodepth2's augmentation (``flip_augment``,
``color_augment=0.2``) and "+ zoom" SfMLearner's scale-crop beside it (``zoom_augment=0.15``). The script
prints Markdown tables of Abs Rel,
delta < 1.25, the median normal error (from the predicted depth) and the depth order
(:func:`~depthnormal.metrics.depth_order`, Spearman's rank correlation of predicted and
true depth: +1 right, 0 flat, -1 near and far swapped) on the held-out video and on
the training video itself (what a user training on their own video gets), beside the
constant-depth baseline; all under median scaling at the videos' resolution, as
``depthnormal evaluate`` computes them.

Usage::

    python -m benchmarks.frames_study --out runs/frames_study        # the study
    python -m benchmarks.frames_study --variants "strides 4, 8, 16;strides 8, 16, 32"   # some rows
    python -m benchmarks.frames_study --train-seed 1 --variants "strides 4, 8, 16"  # another training seed
    python -m benchmarks.frames_study --steps 4 --frames 30                 # smoke test, under a minute
    python -m benchmarks.frames_study --exposure 0.02 --variants "strides 4, 8, 16"   # drifting exposure
    python -m benchmarks.frames_study --focal-error 0.15 --variants "strides 4, 8, 16"  # a rough calibration
    python -m benchmarks.frames_study --distortion=-0.25,0.08,0,0 --variants "$R;$R, undistorted"  # a lens
    python -m benchmarks.frames_study --field-of-view 68.17 --variants "$R"  # its undistorted view
    python -m benchmarks.frames_study --scene motorcycle --variants "$R"   # a real scene, re-filmed
    python -m benchmarks.frames_study --measure-static                # the static-frame threshold
    python -m benchmarks.frames_study --scene motorcycle --out m0 --export-only   # the videos alone

``--scene motorcycle`` films, in place of the rooms, the one real photograph with
measured depth that scikit-image ships (the Middlebury 2014 motorcycle), re-filmed along
slow hand-held paths by :mod:`benchmarks.real_scene`; the held-out video is another path
of the same scene, so it tells how the depth holds up between views, not on another
scene.

``--measure-static`` prints the frame-to-frame change that static-frame dropping
measures (:func:`~depthnormal.sfm.data.frames.frame_changes`) for frames at rest with
sensor noise (PNG and JPEG) and for moving cameras of several speeds: the measurement
behind :data:`~depthnormal.sfm.data.frames.STATIC_THRESHOLD`.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import tempfile
import time
from pathlib import Path
from typing import Any, cast

import torch
from torch.utils.data import Dataset

from benchmarks.frames_variants import VARIANTS
from benchmarks.hand_held import (
    FIELD_OF_VIEW,
    TRAIN_SIZE,
    VIDEO_SIZE,
    hand_held_video,
    measure_static,
    median_flow,
)
from benchmarks.harness import machine, markdown_table
from benchmarks.real_scene import refilmed_video
from depthnormal.sfm import (
    QUICK,
    build_models,
    constant_predictor,
    evaluate_dataset,
    evaluate_predictor,
    train,
)
from depthnormal.sfm.data import with_synthetic_prior
from depthnormal.sfm.data.frames import FrameFolder
from depthnormal.sfm.data.frames_eval import FrameFolderEvaluation
from depthnormal.sfm.lens import parse_distortion
from depthnormal.sfm.preflight import initial_weights
from depthnormal.synthetic import SyntheticSequence
from depthnormal.synthetic.export import FramesExport, write_frames


def _row(name: str, snippets: str, metrics: dict[str, float]) -> list[str]:
    return [
        name,
        snippets,
        f"{metrics['abs_rel']:.4f}",
        f"{metrics['a1']:.4f}",
        f"{metrics['normal_median']:.2f}",
        f"{metrics['depth_order']:+.2f}",
    ]


def rough_intrinsics(K: torch.Tensor, focal_error: float) -> str | None:
    """``"fx,fy,cx,cy"`` with the focal lengths off by ``focal_error`` (a user's rough calibration).

    Training reads the video through these; evaluation uses the true camera. None for 0: the
    frames folder's own calibration.txt.
    """
    if focal_error == 0:
        return None
    K = K.double()
    scale = 1.0 + focal_error
    return f"{float(K[0, 0]) * scale!r},{float(K[1, 1]) * scale!r},{float(K[0, 2])!r},{float(K[1, 2])!r}"


def _as_dataset(items: list[dict[str, Any]]) -> Dataset:
    """Evaluation items read once, as the dataset the evaluation functions index (a list is one)."""
    return cast(Dataset, items)


def street_network(args: argparse.Namespace, out: Path) -> Path:
    """The checkpoint that the "from the street network" variants start from (trained here without one)."""
    if args.pretrained is not None:
        return Path(args.pretrained)
    config = dataclasses.replace(
        QUICK, seed=args.seed, out_dir=str(out / "runs" / "street_network"), val_every=0, preview_every=0
    )
    checkpoint = train(config, progress=False, overwrite=True).checkpoint
    assert checkpoint is not None  # one process: it is rank 0
    return checkpoint


def export_videos(
    args: argparse.Namespace, out: Path
) -> tuple[SyntheticSequence, FramesExport, FramesExport]:
    """The study's training video, and the frames folders of it and the held-out video under ``out``."""
    lens = None if args.distortion is None else tuple(parse_distortion(args.distortion).tolist())
    if args.scene == "motorcycle":
        train_video = refilmed_video(args.seed, args.frames, args.static, forward=args.forward)
        test_video = refilmed_video(args.seed + 1000, args.test_frames, 0, forward=args.forward)
    else:
        train_video = hand_held_video(
            args.seed, args.frames, args.speed, args.static, exposure=args.exposure, distortion=lens,
            field_of_view=args.field_of_view,
        )  # fmt: skip
        test_video = hand_held_video(
            args.seed + 1000, args.test_frames, args.speed, 0, exposure=args.exposure, distortion=lens,
            field_of_view=args.field_of_view,
        )  # fmt: skip
    train_dir = write_frames(out / "train_video", train_video, depth_png=False)
    test_dir = write_frames(out / "test_video", test_video, depth_png=False)
    return train_video, train_dir, test_dir


def run_study(args: argparse.Namespace, out: Path) -> None:
    started = time.perf_counter()
    train_seed = args.seed if args.train_seed is None else args.train_seed
    train_video, train_dir, test_dir = export_videos(args, out)
    rendered = time.perf_counter() - started
    trained_intrinsics = rough_intrinsics(train_video.intrinsics, args.focal_error)
    # Read once (the ground-truth normals of every item included), shared by every variant;
    # read as pinhole frames, and undistorted when a variant undistorts.
    names = list(VARIANTS) if args.variants is None else args.variants
    readings = [False] + ([True] if any(VARIANTS[n].get("undistort") for n in names) else [])
    sets: dict[tuple[str, bool], list[dict[str, Any]]] = {}
    for undistort in readings:
        distortion = args.distortion if undistort else None
        for evaluated, folder in (("held-out video", test_dir), ("training video", train_dir)):
            assert folder.depth is not None  # write_frames wrote the .npy maps
            evaluation = FrameFolderEvaluation(folder.frames, folder.depth, distortion=distortion)
            sets[evaluated, undistort] = [evaluation[i] for i in range(len(evaluation))]
    steps1 = round(args.steps * 0.75)
    base = dataclasses.replace(
        QUICK, stage1_steps=steps1, stage2_steps=args.steps - steps1, seed=train_seed, val_every=0,
        preview_every=0, checkpoint_every=0, log_every=max(1, args.steps),
    )  # fmt: skip
    tables: dict[str, list[list[str]]] = {"held-out video": [], "training video": []}
    for (evaluated, undistort), items in sets.items():
        constant = evaluate_predictor(constant_predictor(), _as_dataset(items))
        name = "constant depth" + (", undistorted frames" if undistort else "")
        tables[evaluated].append(_row(name, "", constant))
    pretrained = street_network(args, out) if any(VARIANTS[n].get("pretrained") for n in names) else None
    timings = []
    for name in names:
        options = dict(VARIANTS[name])
        size = options.pop("size", TRAIN_SIZE)
        init_from = str(pretrained) if options.pop("pretrained", False) else None
        learning_rate = options.pop("learning_rate", base.learning_rate)
        trains = options.pop("train", True)
        prior = options.pop("prior", 0)
        prior_scenes = options.pop("prior_scenes", "street")
        head = options.pop("disparity_head", base.disparity_head)
        objective = dataclasses.replace(base.objective, **options.pop("objective", {}))
        augment = options.pop("augment", {})
        trainer = options.pop("config", {})
        undistort = options.pop("undistort", False)
        distortion = args.distortion if undistort else None
        t0 = time.perf_counter()
        try:
            snippets = FrameFolder(
                train_dir.frames, size=size, intrinsics=trained_intrinsics, distortion=distortion, **options
            )
        except ValueError as err:  # too few frames kept for the strides: say so in the tables
            for rows in tables.values():
                rows.append([name, f"n/a: {err}", "", "", "", ""])
            continue
        config = dataclasses.replace(
            base,
            height=size[0],
            width=size[1],
            learning_rate=learning_rate,
            disparity_head=head,
            objective=objective,
            init_from=init_from,
            **augment,
            **trainer,
            out_dir=str(out / "runs" / name.replace(" ", "_").replace(",", "")),
        )
        if trains:
            label = f"{len(snippets)} ({sum(len(k) for k in snippets.kept)} of {args.frames} frames)"
            data: Dataset = snippets
            if prior:
                prior_data = with_synthetic_prior(snippets, prior, size, seed=train_seed, scenes=prior_scenes)
                added = len(prior_data) - len(snippets)  # type: ignore[arg-type]  # a ConcatDataset: sized
                label += f" + {added} {prior_scenes}"
                data = prior_data
            result = train(config, progress=False, datasets=(data, None), overwrite=True)
            disp_net = result.disp_net
            timings.append(
                f"{name}: {time.perf_counter() - t0:.0f} s ({result.seconds / result.steps:.3f} s/step)"
            )
        else:
            disp_net, _ = build_models(config)
            disp_net.load_state_dict(initial_weights(config, torch.device("cpu")).disp_net)  # type: ignore[union-attr]
            label = "none"
        disp_net.eval()
        for evaluated in tables:
            metrics = evaluate_dataset(disp_net, _as_dataset(sets[evaluated, undistort]), input_size=size)
            tables[evaluated].append(_row(name, label, metrics))
    flow = median_flow(train_video, start=args.static) if args.static < args.frames - 1 else 0.0
    print(f"{machine()}")
    if args.scene == "motorcycle":
        video = (
            f"the Middlebury motorcycle re-filmed along path seed {args.seed} (test: path seed "
            f"{args.seed + 1000} of the same scene), {args.frames} frames ({args.static} at rest; "
            + ("" if args.forward is None else f"forward sway {args.forward:g} x the sideways one; ")
            + f"then a median flow of {flow:.2f} px/frame at 128 wide); "
            f"focal lengths off by {args.focal_error:+.0%} in training; "
            f"{math.degrees(2 * math.atan(VIDEO_SIZE[1] / 2 / float(train_video.intrinsics[0, 0]))):.1f} "
            "degree field of view; "
        )
    else:
        video = (
            f"room seed {args.seed} (test: seed {args.seed + 1000}), {args.frames} frames "
            f"({args.static} at rest) at {args.speed} x the room camera's pace (then a median flow of "
            f"{flow:.2f} px/frame at 128 wide); exposure step {args.exposure}; "
            f"focal lengths off by {args.focal_error:+.0%} in training; lens distortion {args.distortion}; "
            f"{args.field_of_view:g} degree field of view; "
        )
    print(
        video + f"{VIDEO_SIZE[0]}x{VIDEO_SIZE[1]} video, trained at "
        f"{TRAIN_SIZE[0]}x{TRAIN_SIZE[1]} unless named; quick recipe, {steps1} + "
        f"{args.steps - steps1} steps, seed {train_seed}; median scaling, cap 80 m"
    )
    if pretrained is not None:
        print(f"the street network: {pretrained}")
    print()
    header = ["variant", "snippets", "Abs Rel", "δ<1.25", "normal median°", "depth order ρ"]
    for evaluated, rows in tables.items():
        print(f"**{evaluated}**\n\n{markdown_table(header, rows)}\n")
    print(f"rendering {rendered:.0f} s; " + "; ".join(timings))
    print(f"total {time.perf_counter() - started:.0f} s")


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--steps", type=int, default=1200, help="training steps per variant (3/4 in stage 1)")
    parser.add_argument("--frames", type=int, default=120, help="frames of the training video")
    parser.add_argument(
        "--test-frames", type=int, default=None, help="frames of the test video (default: --frames / 4)"
    )
    parser.add_argument(
        "--scene",
        choices=("room", "motorcycle"),
        default="room",
        help="what the videos film: a synthetic room (default), or the real Middlebury motorcycle "
        "re-filmed by benchmarks.real_scene (both videos: other camera paths of that one scene)",
    )
    parser.add_argument(
        "--forward",
        type=float,
        default=None,
        metavar="SHARE",
        help="motorcycle only: the camera sways forward and back this share of its sideways sway "
        "(benchmarks.real_scene.hand_held_path; default: drawn, 0.2 to 0.5 of it)",
    )
    parser.add_argument(
        "--speed", type=float, default=None, help="camera pace, times the room family's (default 0.25)"
    )
    parser.add_argument(
        "--exposure",
        type=float,
        default=0.0,
        help="step of the videos' drifting exposure (benchmarks.hand_held.exposure_gains; 0: none)",
    )
    parser.add_argument(
        "--focal-error",
        type=float,
        default=0.0,
        help="train with fx, fy off by this fraction (0.1: 10 %% too long); evaluation uses the true ones",
    )
    parser.add_argument(
        "--distortion",
        default=None,
        metavar="K1,K2,P1,P2",
        help="record both videos through a lens with this distortion (OpenCV's order; e.g. "
        "-0.25,0.08,0,0, benchmarks.distorted.LENS); the ', undistorted' variants undistort them",
    )
    parser.add_argument(
        "--field-of-view",
        type=float,
        default=FIELD_OF_VIEW,
        metavar="DEGREES",
        help="horizontal field of view of the videos' camera (default: %(default)s, a phone's main camera)",
    )
    parser.add_argument("--static", type=int, default=None, help="frames at rest first (default: a third)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the videos and, by default, of training")
    parser.add_argument(
        "--train-seed",
        type=int,
        default=None,
        help="seed of the networks, the batch order and the street prior (default: --seed): "
        "other training runs on the same videos",
    )
    parser.add_argument(
        "--out", type=Path, default=None, help="where the videos and runs go (default: a temporary folder)"
    )
    parser.add_argument(
        "--measure-static", action="store_true", help="print the static-frame measurement only"
    )
    parser.add_argument(
        "--export-only",
        action="store_true",
        help="write the training and held-out videos as frames folders under --out (train_video/, "
        "test_video/: frames, calibration.txt, depth) and stop: for depthnormal's own commands",
    )
    parser.add_argument(
        "--variants",
        type=lambda text: [name.strip() for name in text.split(";") if name.strip()],
        default=None,
        help="semicolon-separated subset of the variants (default: all): " + "; ".join(VARIANTS),
    )
    parser.add_argument(
        "--pretrained",
        type=Path,
        default=None,
        help="the street network's checkpoint for the 'from the street network' variants (e.g. the "
        "main job's runs/main/checkpoint.pt); default: train one first with the quick recipe",
    )
    args = parser.parse_args(argv)
    unknown = [name for name in args.variants or [] if name not in VARIANTS]
    if unknown:
        parser.error(f"unknown variants {unknown}; known: {list(VARIANTS)}")
    if args.variants is None:  # all, those that undistort only with a lens
        lens = args.distortion is not None
        args.variants = [n for n in VARIANTS if lens or not VARIANTS[n].get("undistort")]
    if args.distortion is None and any(VARIANTS[n].get("undistort") for n in args.variants):
        parser.error("the ', undistorted' variants need --distortion (a lens to undistort)")
    if args.scene == "motorcycle":
        rendered_only = {
            "--speed": args.speed is not None,
            "--exposure": args.exposure != 0,
            "--distortion": args.distortion is not None,
            "--field-of-view": args.field_of_view != FIELD_OF_VIEW,
        }
        if any(rendered_only.values()):
            given = ", ".join(name for name, used in rendered_only.items() if used)
            verb = "applies" if "," not in given else "apply"
            parser.error(f"{given} {verb} only to --scene room (the motorcycle video is a real photograph's)")
    elif args.forward is not None:
        parser.error("--forward applies only to --scene motorcycle (a room's camera walks its own path)")
    if args.forward is not None and args.forward < 0:
        parser.error(f"--forward must be >= 0, got {args.forward}")
    if args.speed is None:
        args.speed = 0.25
    if args.static is None:
        args.static = args.frames // 3
    if args.test_frames is None:
        args.test_frames = max(2, args.frames // 4)
    if args.measure_static:
        measure_static([0, 1, 2, 3], max(args.frames // 4, 8))
        return
    if args.export_only:
        if args.out is None:
            parser.error("--export-only needs --out (where the frames folders go)")
        _, train_dir, test_dir = export_videos(args, args.out)
        print(f"wrote {train_dir.frames} and {test_dir.frames}, with their depth maps")
        return
    if args.out is None:
        with tempfile.TemporaryDirectory() as folder:
            run_study(args, Path(folder))
    else:
        run_study(args, args.out)


if __name__ == "__main__":
    main()
