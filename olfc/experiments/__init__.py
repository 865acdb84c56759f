"""The paper's experiments: each module has a frozen config dataclass and `run(config, out_dir)`."""
