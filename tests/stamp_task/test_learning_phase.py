"""Learning phase of the stamp task: where its goals lie, and bad configurations."""

from __future__ import annotations

import numpy as np
import pytest

from olfc.errors import OlfcError
from stamp_task.learning_phase import LearningConfig, learning_goal


def test_default_goals_cover_the_descent_from_5_to_45_mm_above_the_paper():
    x_ref = np.array([0.26, 0.0, -0.25])  # 50 mm above the paper at z = -0.30 m
    rng = np.random.default_rng(0)
    goals = np.array([learning_goal(x_ref, rng, LearningConfig()) for _ in range(2000)])
    height_above_paper = goals[:, 2] - (x_ref[2] - 0.05)
    assert height_above_paper.min() >= 0.005 - 1e-12 and height_above_paper.max() <= 0.045 + 1e-12
    assert height_above_paper.min() < 0.007 and height_above_paper.max() > 0.043  # the whole range is drawn
    d = goals[:, :2] - x_ref[:2]
    assert np.all(np.abs(d) <= 0.03 + 1e-12) and np.all(np.abs(d).max(axis=0) > 0.028)


def test_goal_box_follows_the_offset():
    x_ref = np.array([0.26, 0.0, -0.31])
    cfg = LearningConfig(target_offset=(0.0, 0.0, 0.0))  # the box of earlier versions, centred on x_ref
    rng = np.random.default_rng(2)
    d = np.array([learning_goal(x_ref, rng, cfg) for _ in range(500)]) - x_ref
    assert np.all(np.abs(d) <= np.array([0.03, 0.03, 0.02]) + 1e-12) and np.abs(d[:, 2]).max() > 0.019
    point = LearningConfig(target_offset=(0.01, 0.0, 0.0), target_box=(0.0, 0.0, 0.0))
    assert np.allclose(learning_goal(np.zeros(3), np.random.default_rng(1), point), [0.01, 0.0, 0.0])


@pytest.mark.parametrize(
    "kwargs",
    [{"target_offset": (0.0, float("nan"), 0.0)}, {"target_offset": (0.0, 0.0)}, {"target_box": (0.01, -0.01, 0.01)}],
)
def test_bad_learning_config_is_a_clear_error(kwargs):
    with pytest.raises(OlfcError):
        LearningConfig(**kwargs)
