import os
import subprocess
import sys

WORKER = """
import hashlib, os, sys
from depthnormal.sfm import TrainConfig, train

config = TrainConfig(height=32, width=104, train_sequences=2, frames_per_sequence=6, val_sequences=1,
                     net_width=0.125, stage1_steps=3, stage2_steps=2, out_dir=sys.argv[1], val_every=0,
                     preview_every=0, checkpoint_every=0, batch_size=2)
result = train(config, progress=False)
rank = int(os.environ["RANK"])
models = (result.disp_net, result.pose_net)
weights = b"".join(p.detach().numpy().tobytes() for m in models for p in m.parameters())
with open(os.path.join(sys.argv[1], f"rank{rank}.txt"), "w") as f:
    f.write(hashlib.sha256(weights).hexdigest() + " " + repr(result.losses))
"""


def test_torchrun_two_processes_train_and_agree_on_the_weights(tmp_path):
    script = tmp_path / "worker.py"
    script.write_text(WORKER)
    run = tmp_path / "run"
    cmd = [
        sys.executable,
        "-m",
        "torch.distributed.run",
        "--nproc_per_node",
        "2",
        "--master_port",
        "29561",
        str(script),
        str(run),
    ]
    done = subprocess.run(
        cmd, capture_output=True, text=True, env=dict(os.environ, OMP_NUM_THREADS="1"), timeout=600
    )
    assert done.returncode == 0, done.stderr[-3000:]
    (h0, losses0), (h1, losses1) = ((run / f"rank{r}.txt").read_text().split(" ", 1) for r in (0, 1))
    assert h0 == h1  # DistributedDataParallel keeps the replicas identical
    assert losses0 != losses1  # each process trained on its own share of the batches
    assert (run / "checkpoint.pt").is_file()
