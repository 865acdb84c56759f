"""Collecting the self-body image: (θ, f, l) measured at rest after random length commands."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from tqdm import tqdm

from olfc.body import MusculoskeletalBody
from olfc.errors import OlfcError, TensionLimitError

__all__ = ["SelfBodyData", "collect_self_body_data"]


@dataclass(frozen=True)
class SelfBodyData:
    """Samples at rest: θ (N, 5) [rad], tension (N, 10) [N], motor lengths (N, 10) [m]."""

    theta: np.ndarray
    tension: np.ndarray
    length: np.ndarray
    rejected: int  # commands stopped by the tension limit


def collect_self_body_data(
    body: MusculoskeletalBody,
    length_model: Callable[[np.ndarray], np.ndarray],
    postures: np.ndarray,
    noise_m: float,
    rng: np.random.Generator,
    progress: bool = False,
) -> SelfBodyData:
    """Command `length_model(θ) + N(0, noise_m)` for each posture (N, n_joints); record the rest state.

    Commands stopped by the tension limit are skipped (counted in `rejected`). Needs joint sensors.
    """
    theta, tension, length = [], [], []
    rejected = 0
    for q in tqdm(postures, desc="self-body data", disable=not progress, leave=False):
        lo, hi = body.length_range.T
        target = np.clip(length_model(q) + rng.normal(0.0, noise_m, len(lo)), lo, hi)
        try:
            s = body.command(target)
        except TensionLimitError:
            rejected += 1
            continue
        if s.theta is None:
            raise OlfcError("self-body data needs joint sensors (theta is None)")
        theta.append(s.theta)
        tension.append(s.tension)
        length.append(s.length)
    return SelfBodyData(np.array(theta), np.array(tension), np.array(length), rejected)
