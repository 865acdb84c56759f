"""Networks: the scaled MLP, checkpoints and the joint-muscle mapping (JMM)."""

from olfc.networks.checkpoint import CheckpointError, load_network, save_network
from olfc.networks.jmm import JMMConfig, JointMuscleMap
from olfc.networks.mlp import ScaledMLP

__all__ = ["CheckpointError", "JMMConfig", "JointMuscleMap", "ScaledMLP", "load_network", "save_network"]
