"""The RL-Baselines3-Zoo YAMLs, one per ALGO (``<algo>.yml``), shipped as package data.

A package only so that the wheel carries the files and they are found where it is installed:
:func:`sb3_sdqn.zoo.config_path` is the one place that locates them. In the repository the same
files are ``zoo_configs/<algo>.yml`` (what the Makefile, the tests and the campaign's commands name).
"""
