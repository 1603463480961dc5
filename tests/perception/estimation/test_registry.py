import pytest

from perception.estimation.baseline import GeometricBaseline
from perception.estimation.estimator import PoseEstimator
from perception.estimation.registry import ESTIMATORS, UnknownEstimator, load_estimator


def test_an_unknown_estimator_name_is_named():
    with pytest.raises(UnknownEstimator, match="unknown estimator 'posenet'"):
        load_estimator("posenet", None)


def test_every_name_loads_its_estimator():
    loaded = {name: load_estimator(name) for name in ESTIMATORS}
    assert isinstance(loaded["geometric"], GeometricBaseline)
    assert isinstance(loaded["inkl-pose"], PoseEstimator) and loaded["inkl-pose"].table.enabled
    assert not loaded["inkl-pose-network"].table.enabled
