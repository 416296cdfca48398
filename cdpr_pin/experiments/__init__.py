"""Experiments: simulated free-motion runs (configs P0, A-D), sensor models, measurement
logs and ground truth."""

from cdpr_pin.experiments.runner import (
    SHIPPED,
    ExperimentConfig,
    check_seed,
    config_from_dict,
    load_config,
    run_experiment,
    summarize,
    swing_centre,
    workspace_config,
)

__all__ = [
    "SHIPPED",
    "ExperimentConfig",
    "check_seed",
    "config_from_dict",
    "load_config",
    "run_experiment",
    "summarize",
    "swing_centre",
    "workspace_config",
]
