"""The layers import one way: the engine knows nothing of runs, analysis or figures; the run files
know nothing of analysis or figures; the command line holds no file handling or run logic.  No two
modules import each other, even through others or from inside a function; the integrators see the
model only through their protocol (no forces, no mobility)."""

from __future__ import annotations

import ast
import tokenize
from pathlib import Path

import pytest

import powdercloud

ROOT = Path(powdercloud.__file__).parent

ENGINE = {
    "arrays",
    "facts",
    "progress",
    "state",
    "params",
    "setups",
    "forces",
    "external",
    "friction",
    "neighbors",
    "mobility",
    "method",
    "model",
    "integrators",
    "simulation",
    "config",
    "front",
    "batched",
    "regime",
    "inputs",
}
LAYER = {
    **{m: 0 for m in ENGINE},
    "runs": 1,
    "ensemble": 1.5,
    "analysis": 2,
    "figures": 3,
    "campaign": 3.5,
    "validation": 3.5,
    "cli": 4,
    "cli_values": 4,
    "__main__": 5,
}


def _part(module: str) -> str:
    """The top-level part of powdercloud a dotted module name belongs to."""
    return module.split(".")[1] if module.startswith("powdercloud.") else module


def _imports(path: Path) -> set[str]:
    """The powdercloud parts a source file imports (relative imports resolved)."""
    rel = path.relative_to(ROOT.parent).with_suffix("")
    package = list(rel.parts[:-1]) if rel.name != "__init__" else list(rel.parts[:-1])
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - node.level + 1]
                name = ".".join(base + ([node.module] if node.module else []))
                if name == "powdercloud":  # from . import x
                    found.update(f"powdercloud.{a.name}" for a in node.names)
                else:
                    found.add(name)
            elif node.module and node.module.startswith("powdercloud"):
                found.add(node.module)
        elif isinstance(node, ast.Import):
            found.update(a.name for a in node.names if a.name.startswith("powdercloud"))
    parts = {_part(m) for m in found if m.startswith("powdercloud.")}
    return {p for p in parts if (ROOT / p).is_dir() or (ROOT / f"{p}.py").is_file()}  # modules, not names


SOURCES = sorted(p for p in ROOT.rglob("*.py"))


def _module_name(path: Path) -> str:
    """The dotted name of a source file (a package's ``__init__`` is the package)."""
    parts = list(path.relative_to(ROOT.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {_module_name(p): p for p in SOURCES}


def _module_imports(path: Path) -> set[str]:
    """The powdercloud modules a source file imports, anywhere in it (at the top or inside a function:
    a deferred import is a dependency too); ``from package import name`` counts the submodule
    ``package.name`` where there is one, else the package."""
    own = _module_name(path)
    package = own.split(".") if path.name == "__init__.py" else own.split(".")[:-1]
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            base = ".".join(package[: len(package) - node.level + 1] + ([node.module] if node.module else [])) if node.level else node.module
            for alias in node.names:
                found.add(f"{base}.{alias.name}" if f"{base}.{alias.name}" in MODULES else base)
        elif isinstance(node, ast.Import):
            found.update(a.name for a in node.names)
    return {m for m in found if m in MODULES and m != own}


def _cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One cycle of a directed graph as the list of its nodes (first repeated at the end), or None."""
    state: dict[str, int] = {}  # 1: on the current path, 2: done
    path: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        path.append(node)
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == 1:
                return path[path.index(nxt) :] + [nxt]
            if nxt not in state and (found := visit(nxt)):
                return found
        path.pop()
        state[node] = 2
        return None

    for node in sorted(graph):
        if node not in state and (found := visit(node)):
            return found
    return None


def test_the_cycle_finder_finds_cycles():
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == ["a", "b", "c", "a"]
    assert _cycle({"a": {"b", "c"}, "b": {"c"}, "c": set()}) is None


def test_no_two_modules_import_each_other():
    """The import graph among powdercloud's modules has no cycle (a package imports its own modules;
    a module does not import its package's ``__init__`` back)."""
    cycle = _cycle({name: _module_imports(path) for name, path in MODULES.items()})
    assert cycle is None, "import cycle: " + " -> ".join(cycle)


@pytest.mark.parametrize("path", sorted((ROOT / "integrators").glob("*.py")), ids=lambda p: p.name)
def test_integrators_see_the_model_only_through_their_protocol(path):
    """An integrator imports neither the forces, the mobility nor the model, and reaches into none of
    the model's parts: what it needs is :class:`powdercloud.integrators.dynamics.Dynamics`."""
    for module in _module_imports(path):
        assert _part(module) not in ("forces", "mobility", "model"), f"integrators/{path.name} imports {module}"
    tree = ast.parse(path.read_text())
    parts = {"mobility", "radii", "wall", "gravity"}
    reached = {
        n.attr
        for n in ast.walk(tree)
        if isinstance(n, ast.Attribute) and isinstance(n.value, ast.Attribute) and n.value.attr == "model" and n.attr in parts
    }
    reached |= {
        n.attr
        for n in ast.walk(tree)
        if isinstance(n, ast.Attribute) and isinstance(n.value, ast.Name) and n.value.id in ("model", "m") and n.attr in parts
    }
    assert not reached, f"integrators/{path.name} reaches into the model's {', '.join(sorted(reached))}"


@pytest.mark.parametrize("path", SOURCES, ids=lambda p: str(p.relative_to(ROOT)))
def test_imports_run_one_way(path):
    own = _part("powdercloud." + ".".join(path.relative_to(ROOT).with_suffix("").parts))
    if own == "__init__":
        return
    assert own in LAYER, f"{own} is in no layer: add it to LAYER"
    for other in _imports(path) - {own, "__init__"}:
        assert LAYER[other] <= LAYER[own], f"{path.relative_to(ROOT)} ({own}) imports {other}, a layer above it"


def test_the_command_line_holds_no_file_handling():
    tree = ast.parse((ROOT / "cli.py").read_text())
    modules = {a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
    modules |= {n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and n.module}
    assert not modules & {"os", "shutil", "signal", "threading", "uuid", "json", "gsd", "gsd.hoomd"}
    calls = {n.func.id for n in ast.walk(tree) if isinstance(n, ast.Call) and isinstance(n.func, ast.Name)}
    assert "open" not in calls


def _njit_keywords(tree: ast.AST):
    """The keyword arguments of every ``numba.njit(...)`` / ``njit(...)`` decorator in a module."""
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            for dec in node.decorator_list:
                if isinstance(dec, ast.Call):
                    name = dec.func.attr if isinstance(dec.func, ast.Attribute) else getattr(dec.func, "id", "")
                    if name == "njit":
                        yield node.name, {k.arg: k.value for k in dec.keywords}


@pytest.mark.parametrize("path", SOURCES, ids=lambda p: str(p.relative_to(ROOT)))
def test_no_fastmath_kernel_is_cached_on_disk(path):
    """numba's cached object code of a fastmath loop differs from its in-process JIT code in the last bits,
    so a cached fastmath kernel breaks bit-identical restarts in a new process (ARCHITECTURE.md)."""
    for name, kw in _njit_keywords(ast.parse(path.read_text())):
        fast = isinstance(kw.get("fastmath"), ast.Constant) and kw["fastmath"].value is not False
        cached = isinstance(kw.get("cache"), ast.Constant) and kw["cache"].value is True
        assert not (fast and cached), f"{path.relative_to(ROOT)}:{name} is fastmath and cache=True"


_RECORDS = (".status", ".resolved", ".setup", ".environment")


def _key_read_target(node: ast.AST, loads_only: bool = False) -> ast.expr | None:
    """What ``node`` reads by a string key (``x`` of ``x["k"]`` or ``x.get("k")``), or None."""
    if isinstance(node, ast.Subscript) and isinstance(node.slice, ast.Constant) and isinstance(node.slice.value, str):
        return node.value if not loads_only or isinstance(node.ctx, ast.Load) else None
    if (
        isinstance(node, ast.Call)
        and isinstance(node.func, ast.Attribute)
        and node.func.attr == "get"
        and node.args
        and isinstance(node.args[0], ast.Constant)
        and isinstance(node.args[0].value, str)
    ):
        return node.func.value
    return None


def _manifest_key_reads(tree: ast.AST) -> list[str]:
    """Reads of a manifest by string key: ``m["config"]``, ``run.manifest.get("x")``, ``run.status["state"]``."""
    found = []
    for node in ast.walk(tree):
        target = _key_read_target(node)
        if target is None:
            continue
        text = ast.unparse(target)
        if "manifest" in text.lower() or text.endswith(_RECORDS):
            found.append(f"{ast.unparse(node)} (line {node.lineno})")
    return found


def test_the_key_read_rule_finds_key_reads():
    assert _manifest_key_reads(ast.parse('run.manifest["config"]; m = manifest.get("status"); run.status["wall_s"]')) == [
        "run.manifest['config'] (line 1)",
        "manifest.get('status') (line 1)",
        "run.status['wall_s'] (line 1)",
    ]
    assert not _manifest_key_reads(ast.parse('meta["manifest"]; table["status"]; run.status.wall_s'))


@pytest.mark.parametrize("path", [p for p in SOURCES if p.relative_to(ROOT) != Path("runs/manifest.py")], ids=lambda p: str(p.relative_to(ROOT)))
def test_only_the_manifest_module_reads_a_manifest_by_key(path):
    """Everything else reads the typed records (:mod:`powdercloud.runs.manifest`)."""
    assert not _manifest_key_reads(ast.parse(path.read_text()))


SHARED_KIT_USERS = sorted(p for p in SOURCES if p.parent.name in ("figures", "campaign"))


@pytest.mark.parametrize("path", SHARED_KIT_USERS, ids=lambda p: str(p.relative_to(ROOT)))
def test_figures_share_their_kit_by_public_names(path):
    """The figure modules and the campaign's report share figures.kit's public names, not each other's private ones."""
    tree = ast.parse(path.read_text())
    modules = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and (node.level or (node.module or "").startswith("powdercloud")):
            private = [a.name for a in node.names if a.name.startswith("_") and not (a.name.startswith("__") and a.name.endswith("__"))]
            assert not private, f"{path.relative_to(ROOT)} imports private {private} from {node.module}"
            modules.update(a.asname or a.name for a in node.names)
    private_use = sorted(
        {
            f"{n.value.id}.{n.attr}"
            for n in ast.walk(tree)
            if isinstance(n, ast.Attribute) and isinstance(n.value, ast.Name) and n.value.id in modules and n.attr.startswith("_")
        }
    )
    assert not private_use, f"{path.relative_to(ROOT)} uses {private_use}"


LIMITS = {"cli.py": 345, "runs/session.py": 225}
"""Modules with another bound than every other module's 280 logical lines."""


def _logical_lines(path: Path) -> int:
    """Statements and docstrings (the NEWLINE tokens), which the formatter's wrapping does not change."""
    with path.open("rb") as f:
        return sum(1 for t in tokenize.tokenize(f.readline) if t.type == tokenize.NEWLINE)


@pytest.mark.parametrize("path", SOURCES, ids=lambda p: str(p.relative_to(ROOT)))
def test_no_module_grows_past_its_bound(path):
    """Small modules named by concept: a module past its bound holds more than one (about 520 lines as
    this project writes them)."""
    limit = LIMITS.get(str(path.relative_to(ROOT)), 280)
    assert _logical_lines(path) <= limit


RESULT_READERS = {"analysis/results.py", "campaign/summary.py", "campaign/cache.py"}
"""The modules that read results from files (analysis.json, summaries, the cache): the one place each format is parsed."""
MAX_RESULT_KEY_READS = 40
"""String-key reads of results left elsewhere in analysis/, figures/ and campaign/ (tables keyed by set-up, sweep rows)."""


def _result_key_reads(tree: ast.AST) -> list[str]:
    """Reads by string key (``x["count"]``, ``x.get("w_h")``), outside the records' ``from_dict`` readers
    and the paper's table of reported numbers (``REPORTED["..."]``)."""
    skip: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.FunctionDef) and node.name == "from_dict":
            skip.update(id(n) for n in ast.walk(node))
    found = []
    for node in ast.walk(tree):
        target = None if id(node) in skip else _key_read_target(node, loads_only=True)
        if target is not None and not ast.unparse(target).endswith("REPORTED"):
            found.append(f"{ast.unparse(node)} (line {node.lineno})")
    return found


def test_analysis_results_are_read_as_records():
    """Figures, campaign and analysis read the records' attributes; the few string-key reads left are
    counted (a table by set-up name, a sweep's rows), so that the dicts of before do not come back."""
    assert sorted(_result_key_reads(ast.parse('g["heads"]["w_h"]; g.get("x"); facts.REPORTED["gamma"]; g["k"] = 1'))) == [
        "g.get('x') (line 1)",
        "g['heads'] (line 1)",
        "g['heads']['w_h'] (line 1)",
    ]
    paths = [p for p in SOURCES if p.parent.name in ("analysis", "figures", "campaign") and str(p.relative_to(ROOT)) not in RESULT_READERS]
    found = {str(p.relative_to(ROOT)): _result_key_reads(ast.parse(p.read_text())) for p in paths}
    total = sum(map(len, found.values()))
    assert total <= MAX_RESULT_KEY_READS, {k: v for k, v in found.items() if v}
