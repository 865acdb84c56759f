"""The import graph of the project's packages: no cycle, and the one-way rules between the packages.

Imports are read with `ast` (module level and inside functions alike: a lazy import is still a
dependency), so nothing is imported to check them.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("olfc", "stamp_task", "calibration")


def _module_name(path: Path, root: Path) -> str:
    parts = list(path.relative_to(root).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def project_modules(root: Path = ROOT) -> dict[str, Path]:
    """Dotted name → file of every module of the project's packages."""
    return {_module_name(p, root): p for pkg in PACKAGES for p in sorted((root / pkg).rglob("*.py"))}


def _resolve(name: str, modules: dict[str, Path]) -> str | None:
    """The project module `name` refers to (itself or its longest importable prefix), or None."""
    while name:
        if name in modules:
            return name
        name = name.rpartition(".")[0]
    return None


def import_graph(modules: dict[str, Path]) -> dict[str, set[str]]:
    """Module → the project modules it imports (`from pkg import sub` counts as importing `pkg.sub`)."""
    graph: dict[str, set[str]] = {}
    for name, path in modules.items():
        is_pkg = path.name == "__init__.py"
        deps: set[str] = set()
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    anchor = name.split(".") if is_pkg else name.split(".")[:-1]
                    anchor = anchor[: len(anchor) - (node.level - 1)]
                    base = ".".join([*anchor, base] if base else anchor)
                targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in modules else base for a in node.names]
            else:
                continue
            for target in targets:
                resolved = _resolve(target, modules)
                if resolved is not None and resolved != name:
                    deps.add(resolved)
        graph[name] = deps
    return graph


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import cycle as a path [a, b, ..., a], or None (depth-first search with colours)."""
    colour = dict.fromkeys(graph, 0)  # 0 new, 1 on the stack, 2 done
    stack: list[str] = []

    def visit(node: str) -> list[str] | None:
        colour[node] = 1
        stack.append(node)
        for dep in sorted(graph.get(node, ())):
            if colour.get(dep, 2) == 1:
                return [*stack[stack.index(dep) :], dep]
            if colour.get(dep) == 0 and (cycle := visit(dep)):
                return cycle
        stack.pop()
        colour[node] = 2
        return None

    for node in sorted(graph):
        if colour[node] == 0 and (cycle := visit(node)):
            return cycle
    return None


def _imports_from(graph: dict[str, set[str]], source: str, forbidden: str) -> list[str]:
    return sorted(
        f"{m} -> {d}"
        for m, deps in graph.items()
        if m == source or m.startswith(source + ".")
        for d in deps
        if d == forbidden or d.startswith(forbidden + ".")
    )


GRAPH = import_graph(project_modules())


def test_the_project_has_no_import_cycle():
    """No chain of imports between the modules of olfc, stamp_task and calibration comes back to its start."""
    assert find_cycle(GRAPH) is None, " -> ".join(find_cycle(GRAPH) or [])


def test_the_graph_sees_the_packages():
    """The graph is not empty by accident: it holds the known modules and their known edges."""
    assert {"olfc.geometric", "olfc.design", "stamp_task.sim_calibration", "calibration.files"} <= set(GRAPH)
    assert "olfc.design" in GRAPH["olfc.geometric"]
    assert "olfc.design" in GRAPH["olfc.sim.arm"]
    assert "calibration.files" in GRAPH["stamp_task.sim_calibration"]


def test_calibration_imports_nothing_from_stamp_task():
    """Calibration procedures know no scene: no calibration module imports stamp_task."""
    assert _imports_from(GRAPH, "calibration", "stamp_task") == []


def test_olfc_imports_neither_application():
    """olfc is used by stamp_task and calibration, never the other way round."""
    assert _imports_from(GRAPH, "olfc", "stamp_task") == []
    assert _imports_from(GRAPH, "olfc", "calibration") == []


def test_the_geometric_model_imports_nothing_from_the_simulator():
    """The designer's model reads the design, not the true body: olfc.geometric imports nothing from olfc.sim."""
    assert _imports_from(GRAPH, "olfc.geometric", "olfc.sim") == []


def test_the_stamp_routine_reaches_the_body_only_through_its_interface():
    """The routine's modules import no simulator (mujoco, olfc.sim, the scene's ground truth, the imprint recorders)
    and read no `.model` / `.data` of the body; every module stays small (one concept each)."""
    routine = [name for name in GRAPH if name.startswith("stamp_task.routine.")]
    assert {"stamp_task.routine.sequencer", "stamp_task.routine.touchdown", "stamp_task.routine.lift"} <= set(routine)
    forbidden = ("olfc.sim", "stamp_task.truth", "stamp_task.sim_side", "stamp_task.imprint")
    for name in routine:
        assert not [d for d in GRAPH[name] if d.startswith(forbidden)], name
        path = ROOT / (name.replace(".", "/") + ".py")
        text = path.read_text()
        assert "import mujoco" not in text and ".model." not in text and ".data." not in text, name
        assert len(text.splitlines()) <= 300, (name, len(text.splitlines()))


def test_the_cycle_finder_finds_a_cycle(tmp_path):
    """The check can fail: two modules importing each other (lazily, as the old CLIs did) form a cycle."""
    pkg = tmp_path / "olfc"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "a.py").write_text("def f():\n    from olfc.b import g\n")
    (pkg / "b.py").write_text("from . import a\n")
    graph = import_graph({_module_name(p, tmp_path): p for p in pkg.rglob("*.py")})
    assert graph["olfc.b"] == {"olfc.a"}
    assert find_cycle(graph) in (["olfc.a", "olfc.b", "olfc.a"], ["olfc.b", "olfc.a", "olfc.b"])
    assert find_cycle({"x": {"y"}, "y": set()}) is None


def test_every_data_file_of_the_packages_is_package_data():
    """Each non-Python file shipped inside a package (the design MJCF) matches a package-data glob of pyproject."""
    tomllib = pytest.importorskip("tomllib")
    package_data = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["package-data"]
    missing = []
    for pkg in PACKAGES:
        for path in (ROOT / pkg).rglob("*"):
            if path.is_dir() or path.suffix in (".py", ".pyc") or "__pycache__" in path.parts:
                continue
            owner = ".".join(path.parent.relative_to(ROOT).parts)
            rel = path.relative_to(path.parent)
            globs = [(owner, g) for g in package_data.get(owner, [])]
            # a glob of a parent package may reach into sub-folders ("assets/*.xml")
            parts = path.parent.relative_to(ROOT).parts
            for k in range(1, len(parts)):
                globs += [(".".join(parts[:k]), g) for g in package_data.get(".".join(parts[:k]), [])]
            if not any(path.relative_to(ROOT / Path(*o.split("."))).match(g) for o, g in globs):
                missing.append(str(rel if not globs else path.relative_to(ROOT)))
    assert missing == [], f"not in [tool.setuptools.package-data]: {missing}"
    assert (ROOT / "olfc" / "design" / "left_arm.xml").exists()


def test_the_variant_registry_lives_in_olfc():
    """One registry of named learned controllers, `olfc.variants`: the stamp task and the experiments read it there,
    and the experiments' shared module does not define a second one."""
    import olfc.experiments.olfc_common as common
    import olfc.variants as variants

    assert "stamp_task.task_config" in {m for m, deps in GRAPH.items() if "olfc.variants" in deps}
    assert "olfc.experiments.benchmark" in {m for m, deps in GRAPH.items() if "olfc.variants" in deps}
    assert not hasattr(common, "VARIANTS") and not hasattr(common, "make_learned")
    assert variants.DEFAULT_LEARNED == "band_edge" and variants.DEFAULT_LEARNED in variants.VARIANTS
    assert set(variants.VARIANT_DESCRIPTIONS) == set(variants.VARIANTS)
    assert set(variants.TYPE_B_VARIANTS) == set(variants.VARIANTS) - {"A", "band_edge"}


def test_the_applications_use_the_experiments_only_through_the_harness():
    """stamp_task and calibration reach `olfc.experiments` only through its harness (run record, metrics writer,
    shared options, the fan-out of runs) and the generated-tables machinery of the docs, never through an
    experiment or its shared modules."""
    allowed = {"olfc.experiments.harness", "olfc.experiments.fanout", "olfc.experiments.docs_tables"}
    for app in ("stamp_task", "calibration"):
        used = {e.split(" -> ")[1] for e in _imports_from(GRAPH, app, "olfc.experiments")}
        assert used <= allowed, sorted(used - allowed)
    assert "olfc.experiments.harness" in GRAPH["stamp_task.sim_calibration"]


#: Where a design's sizes may be written down: the design layer and the simulator that builds it.
_DESIGN_LAYER = ("olfc.design", "olfc.sim")
#: Module constants of one design that no other module may use (sizes and names come from a `Design`).
_ONE_ARM_NAMES = {"JOINT_NAMES", "MUSCLE_NAMES", "JOINT_LIMITS_DEG", "N_JOINTS", "N_MUSCLES"}
#: The default design's sizes: 5 joints, 10 muscles, and the Type B / JMM widths 15 and 25 they make.
_ONE_ARM_SIZES = {5, 10, 15, 25}
#: Calls whose integer arguments are array sizes (shape constructors, ranges over joints or muscles).
_SHAPE_CALLS = {
    "zeros",
    "ones",
    "full",
    "empty",
    "eye",
    "identity",
    "arange",
    "range",
    "broadcast_to",
    "reshape",
    "ScaledMLP",
}


def _sizes_in(node: ast.AST) -> list[int]:
    """Integer constants of the default design's sizes in `node` itself or in a tuple literal."""
    items = node.elts if isinstance(node, ast.Tuple) else [node]
    return [
        n.value for n in items if isinstance(n, ast.Constant) and type(n.value) is int and n.value in _ONE_ARM_SIZES
    ]


def hard_coded_arm(path: Path) -> list[str]:
    """Lines of `path` that name one design's constants or write its sizes into a shape: `np.zeros(10)`,
    `size=(n, 5)`, `range(5)`, `.shape != (10,)`, `ScaledMLP(15, 10)`."""
    found = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.ImportFrom) and {a.name for a in node.names} & _ONE_ARM_NAMES:
            found.append(f"{path.name}:{node.lineno} imports {sorted({a.name for a in node.names} & _ONE_ARM_NAMES)}")
        elif isinstance(node, ast.Name) and node.id in _ONE_ARM_NAMES:
            found.append(f"{path.name}:{node.lineno} uses {node.id}")
        elif isinstance(node, ast.Call):
            name = node.func.attr if isinstance(node.func, ast.Attribute) else getattr(node.func, "id", "")
            args = [*node.args] if name in _SHAPE_CALLS else []
            args += [k.value for k in node.keywords if k.arg in ("size", "shape")]
            if any(_sizes_in(a) for a in args):
                found.append(f"{path.name}:{node.lineno} {name}(...) with a size of the default design")
        elif isinstance(node, ast.Compare) and any(
            isinstance(c, ast.Tuple) and _sizes_in(c) for c in [node.left, *node.comparators]
        ):
            found.append(f"{path.name}:{node.lineno} compares a shape with a size of the default design")
    return found


def test_no_module_outside_the_design_layer_hard_codes_one_arm():
    """Sizes and names come from the design: outside olfc.design and olfc.sim, no module of olfc or stamp_task
    imports or uses JOINT_NAMES / MUSCLE_NAMES / JOINT_LIMITS_DEG, or writes 5 joints or 10 muscles
    into a shape (the checker itself is tested on a sample below)."""
    modules = {
        n: p for n, p in project_modules().items() if not n.startswith((*_DESIGN_LAYER, "calibration"))
    }  # calibration knows cameras only (its 5 is OpenCV's distortion vector)
    assert "olfc.protocol" in modules and "olfc.networks.transition" in modules
    found = [hit for p in modules.values() for hit in hard_coded_arm(p)]
    assert found == [], "\n".join(found)


def test_the_hard_coding_check_finds_what_it_looks_for(tmp_path):
    """The checker flags each pattern it is meant to flag, and passes sizes read from a design."""
    bad = tmp_path / "bad.py"
    bad.write_text(
        "from olfc.body import JOINT_NAMES\n"
        "a = np.zeros(10)\n"
        "b = rng.uniform(0, 1, size=(n, 5))\n"
        "c = theta.shape != (5,)\n"
        "d = ScaledMLP(15, 10, h)\n"
        "for j in range(5): pass\n"
    )
    assert len(hard_coded_arm(bad)) == 6
    good = tmp_path / "good.py"
    good.write_text("a = np.zeros(design.n_muscles)\nb = rng.uniform(0, 1, size=(n, len(box)))\nc = round(x, 5)\n")
    assert hard_coded_arm(good) == []
