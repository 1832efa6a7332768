import pytest

from depthnormal.sfm import StepBatchSampler


def test_step_sampler_is_a_function_of_the_step_and_partitions_ranks():
    full = StepBatchSampler(20, 2, seed=3, start_step=0, end_step=25, world_size=2)
    r0 = list(StepBatchSampler(20, 2, seed=3, start_step=0, end_step=25, rank=0, world_size=2))
    r1 = list(StepBatchSampler(20, 2, seed=3, start_step=0, end_step=25, rank=1, world_size=2))
    for step in range(25):
        assert r0[step] == full.indices(step)
        assert not set(r0[step]) & set(r1[step])
    epoch0 = sorted(i for step in range(5) for i in r0[step] + r1[step])
    assert epoch0 == list(range(20))  # one epoch visits every snippet once
    assert r0[:5] != r0[5:10]  # a new order each epoch
    with pytest.raises(ValueError, match="fewer than one step"):
        StepBatchSampler(3, 2, seed=0, start_step=0, end_step=1, world_size=2)


def test_a_later_start_continues_the_same_order():
    whole = list(StepBatchSampler(9, 2, seed=1, start_step=0, end_step=12))
    tail = StepBatchSampler(9, 2, seed=1, start_step=7, end_step=12)
    assert len(tail) == 5
    assert list(tail) == whole[7:]
    assert list(StepBatchSampler(9, 2, seed=2, start_step=0, end_step=12)) != whole
