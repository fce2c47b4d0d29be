"""The UAV-NOMA system model of Rizvi & Boyle, one module per paper section (docs/MODEL.md)."""

from envs.uav_noma.config import ScenarioConfig

__all__ = ["ScenarioConfig"]
