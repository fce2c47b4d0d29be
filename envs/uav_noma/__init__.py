"""The UAV-NOMA system model of Rizvi & Boyle, one module per paper section (docs/MODEL.md)."""

from typing import Any

from envs.uav_noma.config import ScenarioConfig


def aec_env(**config: Any) -> Any:
    """PettingZoo AEC env of UAVNoma-v0, one UAV per step (``envs.uav_noma.multiagent``; needs pettingzoo)."""
    from envs.uav_noma.multiagent import aec_env as make

    return make(**config)


def parallel_env(**config: Any) -> Any:
    """PettingZoo Parallel env of UAVNoma-v0, one time step per step (``envs.uav_noma.multiagent``)."""
    from envs.uav_noma.multiagent import parallel_env as make

    return make(**config)


__all__ = ["ScenarioConfig", "aec_env", "parallel_env"]
