"""The package's structure: no import cycle, plotting only in viz and the CLI."""
import ast
import subprocess
import sys
from pathlib import Path

import networkx as nx
import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "swarmmap"


def _module_name(path: Path) -> str:
    rel = path.relative_to(SRC.parent).with_suffix("")
    parts = rel.parts[:-1] if rel.name == "__init__" else rel.parts
    return ".".join(parts)


def _import_graph() -> nx.DiGraph:
    """Every import of every module (at the top or inside a function), resolved to modules of the package."""
    modules = {_module_name(p): p for p in SRC.rglob("*.py")}
    g = nx.DiGraph()
    g.add_nodes_from(modules)
    for name, path in modules.items():
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        for node in ast.walk(ast.parse(path.read_text())):
            targets = []
            if isinstance(node, ast.ImportFrom):
                base = package
                for _ in range(node.level - 1):
                    base = base.rpartition(".")[0]
                mod = node.module if node.level == 0 else ".".join(p for p in (base, node.module) if p)
                targets = [f"{mod}.{a.name}" if f"{mod}.{a.name}" in modules else mod for a in node.names]
            elif isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            for t in targets:
                if t in modules and t != name:
                    g.add_edge(name, t)
    return g


def test_no_import_cycle():
    cycles = [sorted(c) for c in nx.strongly_connected_components(_import_graph()) if len(c) > 1]
    assert cycles == []


def test_the_graph_sees_imports():
    g = _import_graph()
    assert g.has_edge("swarmmap.pipeline", "swarmmap.maps.stage") and g.has_edge("swarmmap.sim.swarm", "swarmmap.sim.kernels")


@pytest.mark.parametrize("module", ["swarmmap.pipeline", "swarmmap.maps.stage", "swarmmap.scenario", "swarmmap.io.rundir",
                                    "swarmmap.pde.experiment", "swarmmap.field.experiment", "swarmmap.sim"])
def test_only_viz_and_the_cli_import_matplotlib(module):
    code = f"import sys, {module}; print('matplotlib' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "False"


def test_plotting_imports_live_in_viz_and_cli():
    for path in SRC.rglob("*.py"):
        rel = path.relative_to(SRC).as_posix()
        if rel.startswith(("viz/", "cli/")):
            continue
        tree = ast.parse(path.read_text())
        names = [a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names]
        names += [n.module or "" for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)]
        assert not [m for m in names if m.startswith(("matplotlib", "bokeh", "plotly"))], rel


def test_readme_python_example_runs():
    """The README's Python example, as a newcomer would paste it."""
    import re

    readme = (SRC.parents[1] / "README.md").read_text()
    code = re.search(r"```python\n(.*?)```", readme, re.S).group(1)
    scope: dict = {}
    exec(compile(code, "README.md", "exec"), scope)
    assert scope["maps"].persistence.betti(1) == 2 and scope["d"].topology().betti1 == 2


def test_readme_is_a_landing_page():
    words = len((SRC.parents[1] / "README.md").read_text().split())
    assert words < 1500, words


def _private_imports(root: Path = SRC) -> list[str]:
    """``from swarmmap.x import _name`` (and ``module._name``) outside ``cli/``: one module reaching into another."""
    found = []
    for path in root.rglob("*.py"):
        rel = path.relative_to(root).as_posix()
        if rel.startswith("cli/"):
            continue
        tree = ast.parse(path.read_text())
        aliases = set()
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and (node.level > 0 or (node.module or "").startswith("swarmmap")):
                for a in node.names:
                    if a.name.startswith("_") and not a.name.startswith("__"):
                        found.append(f"{rel}: from {'.' * node.level}{node.module or ''} import {a.name}")
                    else:
                        aliases.add(a.asname or a.name)
            elif isinstance(node, ast.Import):
                aliases.update(a.asname or a.name for a in node.names if a.name.startswith("swarmmap"))
        for node in ast.walk(tree):
            if (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) and node.value.id in aliases
                    and node.attr.startswith("_") and not node.attr.startswith("__")):
                found.append(f"{rel}: {node.value.id}.{node.attr}")
    return sorted(found)


def test_no_module_outside_the_cli_imports_a_private_name():
    assert _private_imports() == []


def test_the_private_name_check_sees_one(tmp_path):
    (tmp_path / "a.py").write_text("from .scenario import _kind, kind_of\nimport swarmmap.grid as g\ng._square(1)\n")
    (tmp_path / "cli").mkdir()
    (tmp_path / "cli" / "b.py").write_text("from ..scenario import _kind\n")
    assert _private_imports(tmp_path) == ["a.py: from .scenario import _kind", "a.py: g._square"]


#: modules of numba kernels, long because a kernel must be one loop (numba for the loops that must be loops)
KERNEL_MODULES = {"sim/kernels.py", "pde/_sweeps.py"}


def test_no_source_file_over_400_lines():
    long = {p.relative_to(SRC).as_posix(): n for p in SRC.rglob("*.py")
            if (n := len(p.read_text().splitlines())) > 400}
    assert {k: v for k, v in long.items() if k not in KERNEL_MODULES} == {}
