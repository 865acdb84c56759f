"""The online learner (paper Sec. III-C): learns each executed command while the robot works.

`observe(θ, θ', Δl, f)` stores the transition (kept if ‖Δl‖₂ < C_length, optionally with noise
U[0, noise_m) per muscle added to Δl). Once more than N_thre samples are stored, each observation
triggers one update: a batch of N_data stored samples + N_limit samples (θ_rand, θ_rand, 0)
("no change, no motion") + N_const samples the current network produces on random inputs (so it
stays unchanged away from the data), trained for N_epoch epochs (Adam steps on the whole batch).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from olfc.learning.store import StoreError, TransitionStore
from olfc.networks.transition import TransitionBatch, TransitionNetwork
from olfc.validation import check_int, check_number

__all__ = ["OnlineConfig", "OnlineLearner"]


@dataclass(frozen=True)
class OnlineConfig:
    """Online-learning constants (paper values; C_length and noise in m).

    Attributes:
        c_length_m: keep samples with ‖Δl‖₂ below this [m] (100 mm).
        n_thre: start training once more than this many samples are stored.
        n_data, n_limit, n_const: batch composition; n_epoch: epochs per update.
        noise_m: upper bound of the uniform noise added to stored Δl [m] (paper experiment: 5 mm).
        epochs_scale: multiply n_epoch (1 = the paper; a variant trains more per update).
    """

    c_length_m: float = 0.1
    n_thre: int = 10
    n_data: int = 10
    n_limit: int = 5
    n_const: int = 5
    n_epoch: int = 3
    noise_m: float = 0.0
    epochs_scale: int = 1

    def __post_init__(self) -> None:
        check_number("OnlineConfig", "c_length_m", self.c_length_m, 0.0, 1.0, open_lo=True)
        check_number("OnlineConfig", "noise_m", self.noise_m, 0.0, 0.1)
        check_int("OnlineConfig", "n_thre", self.n_thre, 0)
        check_int("OnlineConfig", "n_data", self.n_data, 1)
        for name in ("n_limit", "n_const"):
            check_int("OnlineConfig", name, getattr(self, name), 0)
        for name in ("n_epoch", "epochs_scale"):
            check_int("OnlineConfig", name, getattr(self, name), 1, 10000)


class OnlineLearner:
    """Online learner for one transition network.

    Args:
        network: Type A or Type B network, trained in place.
        pool: random inputs for the N_const samples (e.g. geometric transitions); θ_rand of the
            N_limit samples is drawn from its postures.
        config: constants; rng: randomness; store_path: persist the store there (resume).
    """

    def __init__(
        self,
        network: TransitionNetwork,
        pool: TransitionBatch,
        config: OnlineConfig = OnlineConfig(),
        rng: np.random.Generator | int | None = None,
        store_path: Path | None = None,
    ) -> None:
        self.network = network
        self.pool = pool
        self.config = config
        self.rng = np.random.default_rng(rng)
        self.store = TransitionStore(config.c_length_m, store_path, network.design)
        self.updates = 0
        self.frozen = False
        self.last_batch: TransitionBatch | None = None

    def __repr__(self) -> str:
        return f"OnlineLearner({self.network.kind}, {self.store!r}, updates={self.updates})"

    def observe(self, theta, theta_next, delta_length, tension) -> bool:
        """Store an executed command and, past N_thre samples, run one update. Returns True if trained."""
        if self.frozen:
            return False
        try:
            dl = np.asarray(delta_length, dtype=float)
        except (TypeError, ValueError) as exc:
            raise StoreError(f"delta_length must be numeric [m], got {delta_length!r}") from exc
        if self.config.noise_m > 0:
            dl = dl + self.rng.uniform(0.0, self.config.noise_m, dl.shape)
        self.store.add(theta, theta_next, dl, tension)
        if len(self.store) <= self.config.n_thre:
            return False
        self.update()
        return True

    def build_batch(self) -> TransitionBatch:
        """N_data stored + N_limit (θ, θ, 0) + N_const network-generated samples."""
        c = self.config
        n = len(self.store)
        data = self.store.take(self.rng.choice(n, size=min(c.n_data, n), replace=False))  # O(N_data)
        pick = self.rng.integers(0, len(self.pool), size=c.n_limit + c.n_const)
        lim = self.pool.take(pick[: c.n_limit])
        limit = TransitionBatch(lim.theta, lim.theta.copy(), np.zeros_like(lim.delta_length), lim.tension)
        const_in = self.pool.take(pick[c.n_limit :])
        const = self.network.target_from_output(const_in, self.network.predict_batch(const_in))
        return TransitionBatch.concat([data, limit, const])

    def update(self) -> float:
        batch = self.build_batch()
        self.last_batch = batch
        self.updates += 1
        return self.network.train_steps(batch, self.config.n_epoch * self.config.epochs_scale)
