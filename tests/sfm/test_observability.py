from depthnormal.sfm import photometric_contrast
from depthnormal.synthetic import SyntheticSnippets


def test_the_true_depth_explains_the_street_frames_best():
    data = SyntheticSnippets(2, 6, 3, 32, 104, families=("street",), base_seed=3)
    result = photometric_contrast(data, items=4)
    # With the true poses, the true depth warps the sources onto the target; a constant
    # depth or the right shape at twice the scale cannot.
    assert result["truth"] < 0.8 * result["constant"]
    assert result["truth"] < 0.8 * result["doubled"]
    assert result["contrast"] == 1 - result["truth"] / result["constant"]
