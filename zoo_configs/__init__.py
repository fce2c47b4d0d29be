"""The RL-Baselines3-Zoo YAMLs, one per ALGO (``<algo>.yml``), shipped as package data.

A package only so that the wheel carries the files and they are found where it is installed:
:func:`sb3_sdqn.zoo.config_path` is the one place that locates them. In the repository the same
files are ``zoo_configs/<algo>.yml`` (what the Makefile, the tests and the campaign's commands name).
The DQN-family files other than ``sdqn.yml`` hold ``base: sdqn.yml`` and their own ``env_kwargs``
(:func:`sb3_sdqn.zoo.read_config` resolves them), so the paper's hyperparameters are written once.
"""
