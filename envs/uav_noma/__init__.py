"""The UAV-NOMA system model of Rizvi & Boyle, one module per paper section (DESIGN.md)."""

from envs.uav_noma.config import ScenarioConfig

__all__ = ["ScenarioConfig"]
