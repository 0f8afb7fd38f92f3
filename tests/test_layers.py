"""Imports run one way, in the order the data flows: every module's imports (also
those inside functions, parsed by hetmill.common.provenance.project_imports, which
the code versions of the cache keys use too) are read, and an import of a higher
layer, or a cycle between modules, fails with the offending file and line."""
from __future__ import annotations

from pathlib import Path

import pytest

from hetmill.common.provenance import PACKAGES, module_name, project_imports

REPO = Path(__file__).resolve().parents[1]

# Lowest first. A module belongs to the layer of the longest folder (package) that holds it:
# the folders are the layers, and README.md's layout table names the same folders.
LAYERS = [
    ("contracts and utilities", ("hetmill.common",)),
    ("DEM", ("liggghts_inputs",)),
    ("fields", ("coarse_grain",)),
    ("kinematics", ("hetmill.kinematics",)),
    ("model", ("hetmill.model",)),
    ("scenes", ("hetmill.scenes",)),
    ("interfaces", ("hetmill.api",)),
]
# Besides the API folder, the interfaces are modules: each package's command line, and hetmill's
# top-level package with the public Python API it exports (hetmill.api).
INTERFACES = ("hetmill", "hetmill.cli", "hetmill.__main__", "liggghts_inputs.__main__",
              "coarse_grain.__main__", "coarse_grain.cli", "hetmill.kinematics.__main__")


def layer_of(module: str) -> int:
    if module in INTERFACES:
        return len(LAYERS) - 1
    best, rank = -1, None
    for index, (_, prefixes) in enumerate(LAYERS):
        for prefix in prefixes:
            if (module == prefix or module.startswith(prefix + ".")) and len(prefix) > best:
                best, rank = len(prefix), index
    if rank is None:
        raise AssertionError(f"module {module} is in no layer: add it to LAYERS in {__file__}")
    return rank


def all_modules() -> dict[str, Path]:
    return {module_name(p): p for package in PACKAGES for p in sorted((REPO / package).rglob("*.py"))}


def test_every_module_has_a_layer():
    for module in all_modules():
        layer_of(module)


def test_no_module_imports_a_higher_layer():
    upward = []
    for module, path in all_modules().items():
        for imported, line in project_imports(path):
            if layer_of(imported) > layer_of(module):
                upward.append(f"{path.relative_to(REPO)}:{line} ({LAYERS[layer_of(module)][0]}) imports "
                              f"{imported} ({LAYERS[layer_of(imported)][0]})")
    assert not upward, "upward imports:\n" + "\n".join(upward)


def test_no_import_cycles():
    modules = all_modules()
    graph = {m: {i for i, _ in project_imports(p) if i != m and i in modules} for m, p in modules.items()}
    # a package's __init__ importing its own submodules is how Python packages work, not a cycle
    graph = {m: {i for i in deps if not i.startswith(m + ".")} for m, deps in graph.items()}
    state, stack, cycles = {}, [], []

    def visit(m):
        state[m] = "open"
        stack.append(m)
        for n in sorted(graph[m]):
            if state.get(n) == "open":
                cycles.append(" -> ".join(stack[stack.index(n):] + [n]))
            elif n not in state:
                visit(n)
        stack.pop()
        state[m] = "done"

    for m in sorted(graph):
        if m not in state:
            visit(m)
    assert not cycles, "import cycles:\n" + "\n".join(cycles)


@pytest.mark.parametrize("source, expected", [
    ("from hetmill.model.config import MillConfig\n", "hetmill.model.config"),
    ("from ..model.mechanisms import mixing\n", "hetmill.model.mechanisms.mixing"),
    ("def f():\n    import hetmill.scenes.lab_drum.run\n", "hetmill.scenes.lab_drum.run"),
])
def test_the_check_sees_an_upward_import(source, expected):
    """The parser finds absolute, relative and function-local imports (of a kinematics module here)."""
    path = REPO / "hetmill" / "kinematics" / "probe.py"
    imports = project_imports(path, source)
    assert [name for name, _ in imports] == [expected]
    assert layer_of(expected) > layer_of(module_name(path))


def test_the_readme_layout_table_names_exactly_the_layer_folders():
    """Each folder of LAYERS is a row of README.md's layout table, and every package folder of
    hetmill/ on disk is both: the table, the layers and the tree say the same."""
    readme = (REPO / "README.md").read_text()
    section = readme[readme.index("## Layout"):]
    rows = [line for line in section.splitlines()[1:] if line.startswith("| `")]
    named = {name.strip("`") for row in rows for name in row.split("|")[1].split(",") for name in [name.strip()]
             if name.startswith("`")}
    layer_folders = {prefix.replace(".", "/") + "/" for _, prefixes in LAYERS for prefix in prefixes}
    packages_on_disk = {f"hetmill/{d.name}/" for d in (REPO / "hetmill").iterdir() if (d / "__init__.py").is_file()}
    assert layer_folders <= named, f"layer folders missing from the README table: {sorted(layer_folders - named)}"
    assert packages_on_disk == layer_folders - {"liggghts_inputs/", "coarse_grain/"}, (
        f"hetmill packages {sorted(packages_on_disk)} against layer folders {sorted(layer_folders)}")
    listed_code = {n for n in named if n.startswith(("hetmill/", "liggghts_inputs/", "coarse_grain/")) and n.endswith("/")}
    assert listed_code == layer_folders, f"README table folders {sorted(listed_code)} against layers {sorted(layer_folders)}"
