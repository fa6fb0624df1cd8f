"""The package layout: no import cycles, the run driver apart from the analysis package,
no module reaching into another's private names. Read from the import statements (module
level and inside functions alike) and attribute accesses of cosmo_spmhd/ and ics/."""
from __future__ import annotations

import ast
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ("cosmo_spmhd", "ics")
# What runs a simulation; the analysis package reads its outputs and must stay above it
# (the CLI's end-of-run growth report imports the analysis, the engine does not).
RUN_DRIVER = ("cosmo_spmhd.engine", "cosmo_spmhd.evolved", "cosmo_spmhd.cosmology", "ics")


def _modules() -> dict[str, Path]:
    out = {}
    for pkg in PACKAGES:
        for path in sorted((ROOT / pkg).rglob("*.py")):
            parts = path.relative_to(ROOT).with_suffix("").parts
            name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
            out[name] = path
    return out


MODULES = _modules()
TREES = {name: ast.parse(path.read_text(), str(path)) for name, path in MODULES.items()}


def _owner(name: str) -> str | None:
    """The module of this tree that ``name`` (a dotted path) lives in, if any."""
    while name and name not in MODULES:
        name = name.rpartition(".")[0]
    return name or None


def _imports(module: str):
    """(imported module of this tree, names taken from it, line) of every import."""
    is_package = MODULES[module].name == "__init__.py"
    for node in ast.walk(TREES[module]):
        if isinstance(node, ast.Import):
            for alias in node.names:
                target = _owner(alias.name)
                if target:
                    yield target, (), node.lineno
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = module.split(".")
                parts = parts if is_package else parts[:-1]
                parts = parts[:len(parts) - node.level + 1]
                base = ".".join(parts + ([base] if base else []))
            for alias in node.names:
                sub = f"{base}.{alias.name}"
                if sub in MODULES:  # a module imported from its package
                    yield sub, (), node.lineno
                elif _owner(base):
                    yield _owner(base), (alias.name,), node.lineno


def _graph() -> dict[str, set[str]]:
    graph = {m: set() for m in MODULES}
    for m in MODULES:
        for target, _, _ in _imports(m):
            if target != m and not m.startswith(target + "."):  # a package's own __init__
                graph[m].add(target)
    return graph


def _cycles(graph) -> list[list[str]]:
    """Strongly connected components of more than one module (Tarjan)."""
    index, low, stack, on, out, counter = {}, {}, [], set(), [], [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_no_import_cycles():
    assert _cycles(_graph()) == []


def test_the_run_driver_never_imports_the_analysis_package():
    graph = _graph()
    for start in (m for m in MODULES if m.startswith(RUN_DRIVER)):
        seen, todo, via = set(), [start], {}
        while todo:
            m = todo.pop()
            if m in seen:
                continue
            seen.add(m)
            for t in graph[m]:
                via.setdefault(t, m)
                todo.append(t)
        reached = sorted(m for m in seen if m.startswith("cosmo_spmhd.analysis"))
        assert not reached, f"{start} reaches {reached[0]} (imported by {via[reached[0]]})"


def test_no_module_takes_another_modules_private_names():
    found = [f"{m}:{line} takes {name} from {target}"
             for m in MODULES for target, names, line in _imports(m) if target != m
             for name in names if name.startswith("_") and not name.startswith("__")]
    assert found == []


def test_no_module_reaches_into_another_objects_private_attributes():
    """``obj._name`` only on self, cls and super() (a subclass of a foreign class, as the
    yt frontend, calls its base class's hooks)."""
    found = []
    for m, tree in TREES.items():
        for node in ast.walk(tree):
            if not (isinstance(node, ast.Attribute) and node.attr.startswith("_")
                    and not node.attr.startswith("__")):
                continue
            base = node.value
            if isinstance(base, ast.Name) and base.id in ("self", "cls"):
                continue
            if isinstance(base, ast.Call) and getattr(base.func, "id", "") == "super":
                continue
            found.append(f"{m}:{node.lineno} .{node.attr}")
    assert found == []


def modules_imported_by_a_run(overrides: list[str], prefix: str, run: bool = True) -> list[str]:
    """The ``prefix`` modules a fresh interpreter has imported after setting up (and with
    ``run`` running) the Roberts scene with ``overrides`` at 6^3."""
    code = ("import sys, tempfile; from cosmo_spmhd.config import load_scene; "
            "from cosmo_spmhd.engine import Simulation; "
            f"s = load_scene('runs/roberts_flow/roberts_beltrami.toml', {overrides!r}); "
            "sim = Simulation(s, tempfile.mkdtemp(), log=lambda *a: None); "
            + ("sim.run(); " if run else "")
            + f"print(sorted(m for m in sys.modules if m.startswith({prefix!r})))")
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]))
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True,
                         text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    return eval(out.stdout.strip().splitlines()[-1])


def test_an_eigenmode_seeded_run_imports_no_analysis_module():
    """The eigenmode seeds come from the reference solver through ics.magnetic, not from
    the analysis package."""
    assert modules_imported_by_a_run(
        ["InitialConditions:n_side=6", 'InitialConditions:particle_load="lattice"',
         'InitialConditions:magnetic_field="roberts_eigenmode"', "TimeIntegration:max_steps=2"],
        "cosmo_spmhd.analysis") == []
