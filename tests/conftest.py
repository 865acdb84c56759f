"""Shared fixtures: simulated arms are built once per module (building takes ~50 ms, settling more)."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")  # off-screen rendering; must precede the first mujoco import

import numpy as np
import pytest
import torch

from olfc.geometric import GeometricModel
from olfc.sim import SimArmConfig, SimulatedArm

torch.set_num_threads(1)  # small networks: one thread is faster on 2 cores


@pytest.fixture(scope="module")
def arm() -> SimulatedArm:
    return SimulatedArm(SimArmConfig(body_seed=0), seed=0)


@pytest.fixture(scope="module")
def geo(arm: SimulatedArm) -> GeometricModel:
    return GeometricModel().with_zero_offset(arm.zero_posture_lengths())


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(0)
