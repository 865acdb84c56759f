"""One feedback episode on the simulated arm: the geometric BFC toward the paper's θ_0 from a random start."""

import numpy as np

from olfc.control import GeometricFeedback
from olfc.geometric import GeometricModel
from olfc.protocol import THETA_0_DEG, ProtocolConfig, draw_starts, run_episode
from olfc.sim import SimArmConfig, SimulatedArm

arm = SimulatedArm(SimArmConfig(body_seed=0), seed=0)  # the true body: the design plus manufacturing errors
geo = GeometricModel().with_zero_offset(arm.zero_posture_lengths())  # what the designer knows
controller = GeometricFeedback(geo)  # Δl = h_geo(θ_ref) − h_geo(θ_cur)
theta_ref = np.deg2rad(THETA_0_DEG)  # the paper's target posture [rad]
start = draw_starts(np.random.default_rng(0), 1)[0]  # a random start in the protocol's box [rad]
result = run_episode(arm, controller, theta_ref, start, geo.motor_lengths, ProtocolConfig(n_trial_max=5))
print("error per trial [deg]:", np.round(result.error_deg, 1))
