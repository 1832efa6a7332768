"""Fault injection: checkpoints that are crafted, damaged, edited or of the previous format.

Every bad checkpoint gets one line naming the file and the problem under both
``depthnormal evaluate`` and ``depthnormal train --resume``, loading never runs
code, and a refused resume leaves its run directory untouched.
"""

import json
import pickle
import random

import numpy as np
import pytest
import torch

from depthnormal.sfm import CHECKPOINT_FORMAT, DispNet, load_checkpoint, load_config, save_checkpoint, train
from depthnormal.sfm.cli import main
from depthnormal.sfm.restore import read_run_checkpoint
from depthnormal.sfm.rng import rng_state_tuples


class Payload:
    """Unpickling this runs code: it creates ``marker``."""

    def __init__(self, marker):
        self.marker = str(marker)

    def __reduce__(self):
        return (exec, (f"open({self.marker!r}, 'w').close()",))


@pytest.fixture
def state(stage1_run):
    """A fresh copy of the tiny stage-1 run's checkpoint, as a dict."""
    return load_checkpoint(stage1_run.checkpoint)


def commands(path, tiny_train, tmp_path):
    """The two commands that read a checkpoint, ``evaluate`` and ``train --resume``."""
    return {
        "evaluate": ["evaluate", str(path), "--scenes", "1", "--out", str(tmp_path / "eval")],
        "resume": tiny_train(tmp_path / "resumed", "--resume", str(path)),
    }


@pytest.mark.parametrize("layout", ["zip", "pickle"])
def test_a_crafted_payload_does_not_run_under_evaluate_or_resume(
    state, layout, tiny_train, tmp_path, one_line_error
):
    marker = tmp_path / "payload_ran"
    evil = tmp_path / "evil.pt"
    if layout == "zip":  # torch.save's format, with an object that runs code when unpickled
        torch.save({**state, "extra": Payload(marker)}, evil)
    else:  # a bare pickle (torch.load's legacy path)
        evil.write_bytes(pickle.dumps({"step": 1, "extra": Payload(marker)}, protocol=2))
    try:  # what loading used to do: the payload runs (then the bare pickle fails torch's magic number)
        torch.load(evil, weights_only=False)
    except RuntimeError:
        assert layout == "pickle"
    assert marker.exists()
    marker.unlink()
    for name, argv in commands(evil, tiny_train, tmp_path).items():
        assert main(argv) == 2, name
        line = one_line_error()
        assert str(evil) in line
        assert "Python objects other than tensors and plain values (exec)" in line
        assert not marker.exists(), f"the payload ran under {name}"
    assert not (tmp_path / "resumed").exists()


def test_a_checkpoint_holds_only_tensors_and_plain_values(stage1_run):
    # No allowlist needed: the file loads with torch's own weights_only rules.
    state = torch.load(stage1_run.checkpoint, weights_only=True)
    assert state["format"] == CHECKPOINT_FORMAT == 3

    def plain(value):
        if isinstance(value, dict):
            return all(isinstance(k, (str, int)) and plain(v) for k, v in value.items())
        if isinstance(value, (list, tuple)):
            return all(plain(v) for v in value)
        return value is None or isinstance(value, (torch.Tensor, int, float, str, bool))

    assert plain(state)


def edit(state, what):
    """``state`` with one fault injected (see the parametrization below)."""
    disp = state["disp_net"]
    first = next(iter(disp))
    if what == "config does not match the weights":
        state["config"]["net_width"] = 0.0625
    elif what == "missing RNG state":
        del state["rng"]
    elif what == "malformed RNG state":
        state["rng"]["numpy"] = "MT19937"
    elif what == "negative step":
        state["step"] = -1
    elif what == "step beyond the schedule":
        state["step"] = 1_000_000
    elif what == "non-finite weights":
        disp[first] = disp[first].clone()
        disp[first].view(-1)[:3] = float("nan")
    elif what == "missing weights":
        del state["disp_net"]
    elif what == "invalid configuration":
        state["config"]["height"] = 100
    elif what == "optimizer of other networks":
        state["optimizer"]["param_groups"][0]["params"] = [0, 1]
    return state


BAD = {
    # fault: (what evaluate says, what resume says; None: the command accepts it)
    "config does not match the weights": (
        "the disp_net weights do not fit its configuration (net_width=0.0625): 'encoder.",
        "the disp_net weights do not fit its configuration (net_width=0.0625)",
    ),
    "missing RNG state": (
        None,
        "is missing 'rng' (the random-number-generator states): it cannot be resumed",
    ),
    "malformed RNG state": (None, "the NumPy or Python RNG state is malformed"),
    "negative step": ("its step is negative (-1)", "its step is negative (-1)"),
    "step beyond the schedule": (
        "its step 1000000 is beyond its schedule (6 + 0 = 6 steps)",
        "its step 1000000 is beyond its schedule",
    ),
    "non-finite weights": (
        "non-finite weights: disp_net 'encoder.0.0.0.weight' has 3 NaN or infinite values",
        "non-finite weights: disp_net 'encoder.0.0.0.weight' has 3 NaN or infinite values",
    ),
    "missing weights": ("is missing 'disp_net' (the depth network's weights)", "is missing 'disp_net'"),
    "invalid configuration": (
        "its configuration is not valid: image height must be a positive multiple of 8",
        "its configuration is not valid",
    ),
    "optimizer of other networks": (None, "its optimizer state has 2 parameters"),
}


@pytest.mark.parametrize("fault", sorted(BAD))
def test_every_bad_checkpoint_is_one_line_naming_the_file(
    state, fault, tiny_train, tmp_path, one_line_error, capsys
):
    bad = save_checkpoint(tmp_path / "bad.pt", edit(state, fault))
    for (name, argv), expected in zip(commands(bad, tiny_train, tmp_path).items(), BAD[fault], strict=True):
        status = main(argv)
        if expected is None:
            assert status == 0, (name, capsys.readouterr().err)
            capsys.readouterr()
            continue
        assert status == 2, name
        line = one_line_error()
        assert line.startswith(f"depthnormal {'evaluate' if name == 'evaluate' else 'train'}: error: {bad}")
        assert expected in line, (name, line)
    assert not (tmp_path / "resumed").exists()  # the refused resume wrote nothing


@pytest.mark.parametrize(
    ("make", "expected"),
    [
        (lambda p, s: p.write_bytes(p.read_bytes()[: len(p.read_bytes()) // 2]), "is truncated or damaged"),
        (lambda p, s: p.write_bytes(b"\x00" * 100), "is not a PyTorch checkpoint file"),
        (lambda p, s: p.write_bytes(b""), "is empty: not a checkpoint"),
        (lambda p, s: torch.save(DispNet(width=0.125).state_dict(), p), "is a bare state_dict (64 tensors"),
        (lambda p, s: torch.save([s["step"]], p), "is not a depthnormal checkpoint (it holds a list"),
    ],
    ids=["truncated", "not a checkpoint", "empty", "bare state_dict", "not a dict"],
)
def test_files_that_are_not_checkpoints(state, make, expected, tiny_train, tmp_path, one_line_error):
    path = save_checkpoint(tmp_path / "file.pt", state)
    make(path, state)
    for argv in commands(path, tiny_train, tmp_path).values():
        assert main(argv) == 2
        line = one_line_error()
        assert f"{path} {expected}" in line, line


def test_module_prefixed_weights_of_a_ddp_model_are_accepted(state, stage1_run, tiny, tmp_path, capsys):
    for net in ("disp_net", "pose_net"):
        state[net] = {f"module.{k}": v for k, v in state[net].items()}
    prefixed = save_checkpoint(tmp_path / "ddp.pt", state)
    assert main(["evaluate", str(prefixed), "--scenes", "1", "--no-baseline"]) == 0
    assert "| model |" in capsys.readouterr().out
    # Resuming from it continues exactly as from the unprefixed checkpoint.
    a = train(tiny(tmp_path / "a"), resume=prefixed, progress=False)
    b = train(tiny(tmp_path / "b"), resume=stage1_run.checkpoint, progress=False)
    assert a.losses == b.losses


def format2(state):
    """``state`` as depthnormal wrote it in format 2: the NumPy and Python states as NumPy's and Python's."""
    torch_state, numpy_state, python_state = rng_state_tuples(state["rng"])
    return {**state, "format": 2, "rng": {"torch": torch_state, "numpy": numpy_state, "python": python_state}}


def test_a_format_2_checkpoint_is_read_safely_and_resumes_exactly(state, stage1_run, tiny, tmp_path, capsys):
    old = tmp_path / "format2.pt"
    torch.save(format2(state), old)  # what save_checkpoint wrote in format 2
    assert "numpy" in " ".join(torch.serialization.get_unsafe_globals_in_checkpoint(old))
    loaded = load_checkpoint(old)
    assert loaded["format"] == 2
    assert loaded["rng"]["numpy"]["keys"].dtype == torch.int64  # converted to the current layout
    np.random.seed(1)  # noqa: NPY002
    random.seed(1)
    assert read_run_checkpoint(old, resume=True).step == 6
    a = train(tiny(tmp_path / "a"), resume=old, progress=False)
    b = train(tiny(tmp_path / "b"), resume=stage1_run.checkpoint, progress=False)
    assert a.losses == b.losses
    assert main(["evaluate", str(old), "--scenes", "1", "--no-baseline"]) == 0


def test_a_format_2_run_keeps_its_smoothness_without_mixed_terms(state, tmp_path):
    # Format 2 predates ObjectiveConfig.smoothness_mixed: such runs trained without the mixed terms.
    old_state = format2(state)
    old_state["config"] = {**state["config"], "objective": dict(state["config"]["objective"])}
    del old_state["config"]["objective"]["smoothness_mixed"]
    old = tmp_path / "format2.pt"
    torch.save(old_state, old)
    assert read_run_checkpoint(old, resume=False).config.objective.smoothness_mixed is False
    record = dict(old_state["config"])
    (tmp_path / "config.json").write_text(json.dumps({"format": 2, "depthnormal_version": "0.1.0", **record}))
    assert load_config(tmp_path / "config.json").objective.smoothness_mixed is False


def test_a_run_from_before_the_automask_loads_without_it(state, tmp_path):
    # Runs written before ObjectiveConfig.min_reprojection, .automask and .match_exposure used none.
    added = ("min_reprojection", "automask", "match_exposure")
    old_state = {**state, "config": {**state["config"], "objective": dict(state["config"]["objective"])}}
    for name in added:
        del old_state["config"]["objective"][name]
    old = tmp_path / "before.pt"
    torch.save(old_state, old)
    objective = read_run_checkpoint(old, resume=False).config.objective
    assert all(getattr(objective, name) is False for name in added)
    (tmp_path / "config.json").write_text(json.dumps({"format": CHECKPOINT_FORMAT, **old_state["config"]}))
    objective = load_config(tmp_path / "config.json").objective
    assert all(getattr(objective, name) is False for name in added)


def test_without_torch_safe_globals_a_format_2_checkpoint_is_refused(
    state, tmp_path, monkeypatch, one_line_error
):
    old = tmp_path / "format2.pt"
    torch.save(format2(state), old)
    monkeypatch.delattr(torch.serialization, "safe_globals")  # torch < 2.5
    assert main(["evaluate", str(old)]) == 2
    line = one_line_error()
    assert f"{old} holds NumPy arrays" in line
    assert "retrain, or read it with torch 2.5 or later" in line


def test_a_resume_past_the_end_of_the_schedule_is_refused(stage1_run, tiny_train, tmp_path, one_line_error):
    argv = tiny_train(tmp_path / "run", "--resume", str(stage1_run.checkpoint), "--stage2-steps", "0")
    assert main(argv) == 2
    assert "is at step 6, which this schedule (6 + 0 steps) has already reached" in one_line_error()
    assert not (tmp_path / "run").exists()
