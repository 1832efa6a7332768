from depthnormal.losses import TERMS
from depthnormal.sfm.runlog import RunLogger


def test_a_resumed_log_appends_below_one_header(tmp_path):
    terms = [0.25] * len(TERMS)
    first = RunLogger(tmp_path, enabled=True, resume=False)
    first.log_step(1, 1, 1.25, terms, 0.5)
    first.log_validation(1, {"abs_rel": 0.5, "a1": 0.25})
    first.close()
    again = RunLogger(tmp_path, enabled=True, resume=True)
    again.log_step(2, 2, 1.0, terms, 1.0)
    again.log_validation(2, {"abs_rel": 0.4, "a1": 0.3})
    again.close()
    rows = (tmp_path / "train.csv").read_text().splitlines()
    assert rows == [
        "step,stage,total," + ",".join(TERMS) + ",seconds",
        "1,1,1.25,0.25,0.25,0.25,0.25,0.25,0.500",
        "2,2,1,0.25,0.25,0.25,0.25,0.25,1.000",
    ]
    assert (tmp_path / "val.csv").read_text().splitlines() == ["step,abs_rel,a1", "1,0.5,0.25", "2,0.4,0.3"]


def test_resuming_a_log_of_other_metrics_keeps_its_columns(tmp_path):
    (tmp_path / "val.csv").write_text("step,abs_rel,a1,normal_mean\n1,0.5,0.25,40\n")
    again = RunLogger(tmp_path, enabled=True, resume=True)
    again.log_validation(2, {"abs_rel": 0.4, "a1": 0.3, "depth_order": 0.9})
    again.close()
    rows = (tmp_path / "val.csv").read_text().splitlines()
    assert rows == ["step,abs_rel,a1,normal_mean", "1,0.5,0.25,40", "2,0.4,0.3,"]


def test_other_ranks_write_nothing(tmp_path):
    logger = RunLogger(tmp_path, enabled=False, resume=False)
    logger.log_step(1, 1, 1.0, [0.0] * len(TERMS), 0.0)
    logger.log_validation(1, {"abs_rel": 0.5})
    logger.close()
    assert list(tmp_path.iterdir()) == []
