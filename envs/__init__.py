"""UAV-NOMA simulation (MODEL.md §1–9). ``import envs`` registers ``UAVNoma-v0``."""

from gymnasium.envs.registration import register, registry

ENV_ID = "UAVNoma-v0"

if ENV_ID not in registry:
    register(id=ENV_ID, entry_point="envs.uav_noma.env:UAVNomaEnv")

__all__ = ["ENV_ID"]
