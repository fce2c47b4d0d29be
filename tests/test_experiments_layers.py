"""experiments/ by layer: imports point one way, nothing imports a layer above it, no cycles.

The layers (MODEL.md §12.4): ``registry`` (what the runs are) ← ``results`` (the files) ←
``metrics`` / ``launch`` (the numbers; how a run trains) ← ``campaign`` / ``figures`` / ``report`` /
``check`` ← the entry points. The imports are read from the source with ``ast`` (also those inside
functions), so a lazy import cannot hide a circle. Run keys ``<figure>/<variant>`` are spelled out in
``registry`` only.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

EXPERIMENTS = Path(__file__).resolve().parents[1] / "experiments"
LAYERS: tuple[frozenset[str], ...] = (
    # no experiments import: statistics, the evaluation protocol, the F6 simulation
    frozenset({"__init__", "stats", "evaluation", "outage", "frame"}),
    frozenset({"registry"}),  # runs, figures, claims, budgets: data
    frozenset({"results"}),  # folder layout, markers, locks, CSV I/O
    frozenset({"metrics", "launch"}),  # per-seed numbers, ratios, claims; a run's train arguments
    frozenset({"campaign", "figures", "report", "check"}),  # runner, plots, Markdown, validation
    frozenset({"__main__", "ablation", "probe", "fleet"}),  # entry points and diagnostics
)
LAYER = {name: i for i, names in enumerate(LAYERS) for name in names}
MODULES = sorted(p.stem for p in EXPERIMENTS.glob("*.py"))
RUN_KEY = re.compile(r"(F\d|T1|D1|L)/[\w.]+(@\w+)?")  # a paper-regime key ends in @paper


def _imports(name: str) -> set[str]:
    """The experiments modules that ``experiments/<name>.py`` imports, anywhere in the file."""
    tree = ast.parse((EXPERIMENTS / f"{name}.py").read_text())
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found |= {a.name.split(".")[1] for a in node.names if a.name.startswith("experiments.")}
        elif isinstance(node, ast.ImportFrom):
            if (node.level, node.module) in ((0, "experiments"), (1, None)):
                found |= {a.name for a in node.names}  # from experiments import stats
            elif node.level == 0 and (node.module or "").startswith("experiments."):
                found.add(node.module.split(".")[1])
            elif node.level == 1:
                found.add(node.module.split(".")[0])
    return found & set(MODULES)


GRAPH = {name: _imports(name) for name in MODULES}


def test_every_module_has_a_layer() -> None:
    assert set(MODULES) == set(LAYER), "give a new module of experiments/ its layer in LAYERS"


@pytest.mark.parametrize("name", MODULES)
def test_imports_point_down_the_layers(name: str) -> None:
    """A module imports only modules of lower layers (so no two modules of a layer import each other)."""
    upward = {other: LAYER[other] for other in GRAPH[name] if LAYER[other] >= LAYER[name]}
    assert not upward, f"experiments.{name} (layer {LAYER[name]}) imports {upward}"


def test_the_figures_and_the_report_do_not_import_the_job_runner() -> None:
    assert "campaign" not in GRAPH["figures"] | GRAPH["report"] | GRAPH["check"]


def test_no_import_cycles() -> None:
    state: dict[str, str] = {}

    def visit(name: str, path: list[str]) -> None:
        state[name] = "open"
        for other in sorted(GRAPH[name]):
            assert state.get(other) != "open", f"import cycle: {' -> '.join([*path, name, other])}"
            if other not in state:
                visit(other, [*path, name])
        state[name] = "done"

    for name in MODULES:
        if name not in state:
            visit(name, [])


def _spelled_keys(name: str) -> list[str]:
    """String literals (and f-string heads) of ``experiments/<name>.py`` that are run keys."""
    tree = ast.parse((EXPERIMENTS / f"{name}.py").read_text())
    keys = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Constant) and isinstance(node.value, str) and RUN_KEY.fullmatch(node.value):
            keys.append(node.value)
        elif isinstance(node, ast.JoinedStr) and node.values and isinstance(node.values[0], ast.Constant):
            head = str(node.values[0].value)
            if re.match(r"(F\d|T1|D1|L)/", head):
                keys.append(head)
    return keys


@pytest.mark.parametrize("name", [m for m in MODULES if m != "registry"])
def test_run_keys_are_spelled_in_the_registry_only(name: str) -> None:
    """Other modules name runs through experiments.registry's constants and helpers."""
    assert _spelled_keys(name) == []


def test_the_registry_spells_the_keys_it_names() -> None:
    from experiments import registry

    assert registry.SDQN == "F1/sdqn" and registry.SDQN in registry.SPECS
    assert registry.in_regime(registry.SDQN, registry.PAPER_REGIME) == "F1/sdqn@paper"
    assert RUN_KEY.fullmatch(registry.in_regime(registry.SDQN_LR_HIGH, registry.PAPER_REGIME))
    assert registry.split_key(registry.GREEDY) == ("F5", "greedy")
    assert all(key in registry.SPECS for keys in registry.FIGURE_RUNS.values() for key in keys)
