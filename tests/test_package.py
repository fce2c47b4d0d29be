"""The package on its own: installed zoo YAMLs as the default ``--conf-file``, version, entry points.

The wheel itself is built, installed into a fresh venv and run outside the checkout by
``make wheel-test`` (``.ci/wheel-test``), which CI runs after ``make test``.
"""

from __future__ import annotations

import importlib
import tomllib
from pathlib import Path

import pytest

import sb3_sdqn
from sb3_sdqn import zoo
from sb3_sdqn.train import default_conf_file, parse_cli

ROOT = Path(__file__).resolve().parents[1]
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())


def test_config_path_is_the_checkouts_zoo_configs():
    """In a checkout, the installed-package lookup lands on the top-level zoo_configs/ folder."""
    assert zoo.config_path("sdqn") == (ROOT / "zoo_configs" / "sdqn.yml").resolve()
    assert zoo.config_algos() == sorted(p.stem for p in (ROOT / "zoo_configs").glob("*.yml"))
    assert {"sdqn", "dqn", "maskppo"} <= set(zoo.config_algos())


@pytest.mark.parametrize(
    ("argv", "conf_file"),
    [
        (["--algo", "sdqn", "--env", "UAVNoma-v0"], str(zoo.config_path("sdqn"))),
        (["--algo", "mutual"], str(zoo.config_path("mutual"))),
        (["--algo", "maskppo"], str(zoo.config_path("maskppo"))),
        (["--algo", "sdqn", "--conf-file", "mine.yml"], "mine.yml"),  # an explicit file wins
        (["--algo", "sdqn", "-conf", "mine.yml"], "mine.yml"),
        (["--algo", "sb3dqn"], None),  # no YAML of ours: rl-zoo3's default
        (["--algo", "ppo"], None),
    ],
)
def test_default_conf_file(argv: list[str], conf_file: str | None):
    """The --conf-file rl-zoo3 is given: the explicit one, else ours for the ALGO, else none (its own)."""
    config = parse_cli(argv)
    given = config.conf_file or default_conf_file(config.algo)
    assert given == conf_file
    zoo_argv = config.zoo_argv(given)
    assert (zoo_argv[zoo_argv.index("--conf-file") + 1] if "--conf-file" in zoo_argv else None) == conf_file


def test_version_has_one_source():
    """pyproject's version is sb3_sdqn.__version__ (dynamic), a release number."""
    assert PYPROJECT["project"]["dynamic"] == ["version"]
    assert PYPROJECT["tool"]["setuptools"]["dynamic"]["version"] == {"attr": "sb3_sdqn.__version__"}
    assert [int(part) for part in sb3_sdqn.__version__.split(".")] >= [0, 1, 0]


def test_entry_points_are_the_clis():
    """Every console script names a module's ``main``; the package ships its typing markers and YAMLs."""
    scripts = PYPROJECT["project"]["scripts"]
    assert set(scripts) == {"sb3-sdqn-train", "sb3-sdqn-enjoy", "sb3-sdqn-tune", "sb3-sdqn-plot"}
    for target in scripts.values():
        module, _, function = target.partition(":")
        assert callable(getattr(importlib.import_module(module), function)), target
    patterns = PYPROJECT["tool"]["setuptools"]["package-data"]["zoo_configs"]
    shipped = {p for pattern in patterns for p in (ROOT / "zoo_configs").glob(pattern)}
    assert shipped == set((ROOT / "zoo_configs").rglob("*.yml")) != set()  # every YAML, the fleet's too
    assert (ROOT / "sb3_sdqn" / "py.typed").is_file() and (ROOT / "envs" / "py.typed").is_file()
    assert (ROOT / "LICENSE").read_text().startswith("MIT License\n\nCopyright (c) 2026 sb3-sdqn developers")
