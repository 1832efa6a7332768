import numpy as np
import torch

from depthnormal.synthetic.draws import _Draw, _splitmix64, _stream_seed


def test_splitmix64_matches_the_reference_outputs():
    # The first outputs of SplitMix64 seeded with 0 (Vigna's reference implementation).
    state, outputs = 0, []
    for _ in range(3):
        outputs.append(_splitmix64(state))
        state = (state + 0x9E3779B97F4A7C15) & 0xFFFFFFFFFFFFFFFF
    assert outputs == [0xE220A8397B1DCDAF, 0x6E789E6AA1B965F4, 0x06C45D188009454F]


def test_splitmix64_on_uint64_arrays_equals_the_int_version():
    states = [0, 1, 12345, 2**63 + 5, 2**64 - 1]
    array = _splitmix64(np.array(states, dtype=np.uint64))
    assert array.dtype == np.uint64
    assert [int(v) for v in array] == [_splitmix64(s) for s in states]


def test_stream_seeds_are_distinct_and_fit_a_generator():
    seeds = {
        _stream_seed(seed, family, stream) for seed in range(20) for family in (1, 2) for stream in range(5)
    }
    assert len(seeds) == 200
    assert all(0 <= s < 2**63 for s in seeds)
    torch.Generator().manual_seed(max(seeds))


def test_draws_are_reproducible_and_in_range():
    a, b = _Draw(42), _Draw(42)
    values = [a.uniform(2.0, 3.0) for _ in range(50)]
    assert values == [b.uniform(2.0, 3.0) for _ in range(50)]
    assert all(2.0 <= v < 3.0 for v in values)
    assert {a.integer(1, 3) for _ in range(200)} == {1, 2, 3}
    assert a.pick(("x", "y")) in ("x", "y")
    assert all(0.0 <= c <= 1.0 for c in a.color((0.99, 0.0, 0.5), 0.2))
    assert 0 <= a.seed() < 2**31
    assert _Draw(43).uniform(0.0, 1.0) != _Draw(42).uniform(0.0, 1.0)
