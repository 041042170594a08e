"""The package's structure, read from the source with ``ast``; and docs that cite only what exists.

- No module reads another module's underscore names: ``from .x import _y``, ``x._y`` on an
  imported name, or ``obj._y`` where ``_y`` is not defined in the module itself (an
  attribute of another module's class). A private *module* (``_chain_kernel``) may be
  imported; names of the namedtuple and enum APIs that start with ``_`` are public.
- No source module is over :data:`MAX_LINES` lines (the compiled kernel aside).
- Every public module declares ``__all__``, and every name in it exists.
- The README, docs/ and the source cite only files (and sections) that exist, and every
  ``coilpath.x.y`` written in the README and docs/ can be imported.
"""

import ast
import importlib
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src" / "coilpath"
MODULES = sorted(p for p in SRC.rglob("*.py") if "__pycache__" not in p.parts)

#: Largest source module (lines).
MAX_LINES = 800
#: Modules allowed to be longer, and why.
LONG_MODULES = {
    # The numba kernel keeps its loops in one compiled unit (inlining across modules is not possible).
    "_chain_kernel.py": "compiled kernel",
}
#: Underscore names that are public APIs of the standard library (namedtuple, enum).
PUBLIC_UNDERSCORE = {"_asdict", "_replace", "_fields", "_field_defaults", "_make", "_missing_", "_value_", "_name_"}
#: Calls whose second argument names an attribute of the first.
ATTR_CALLS = {"getattr", "setattr", "hasattr", "delattr", "__setattr__", "__getattribute__", "__delattr__"}


def _rel(path: Path) -> str:
    return path.relative_to(SRC).as_posix()


def _module_name(path: Path) -> str:
    parts = ["coilpath", *path.relative_to(SRC).with_suffix("").parts]
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _private(name: str) -> bool:
    return (
        name.startswith("_") and not (name.startswith("__") and name.endswith("__")) and name not in PUBLIC_UNDERSCORE
    )


def _call_name(node: ast.Call) -> str | None:
    f = node.func
    return f.id if isinstance(f, ast.Name) else f.attr if isinstance(f, ast.Attribute) else None


def _own_names(tree: ast.Module) -> set[str]:
    """Names the module defines: functions, classes, assigned names and attributes.

    An identifier written as a string counts too: ``object.__setattr__(self, "_runs", …)``
    in a frozen dataclass, ``__slots__``, ``for name in ("_a", "_b"): setattr(…)``.
    """
    own: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
            own.add(node.name)
        elif isinstance(node, ast.Name) and isinstance(node.ctx, ast.Store):
            own.add(node.id)
        elif isinstance(node, ast.Attribute) and isinstance(node.ctx, ast.Store):
            own.add(node.attr)
        elif isinstance(node, ast.Constant) and isinstance(node.value, str) and node.value.isidentifier():
            own.add(node.value)
    return own


def _imported(tree: ast.Module) -> set[str]:
    """Names bound by import statements anywhere in the module."""
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names |= {(a.asname or a.name).split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            names |= {a.asname or a.name for a in node.names}
    return names


def _is_module(path: Path, node: ast.ImportFrom, name: str) -> bool:
    """Whether ``from <node.module> import name`` in ``path`` imports a module (a private module is fine)."""
    if node.level:
        base = path.parent
        for _ in range(node.level - 1):
            base = base.parent
    elif (node.module or "").split(".")[0] == "coilpath":
        base = SRC.parent
    else:
        return False
    base = base.joinpath(*(node.module or "").split(".")) if node.module else base
    return (base / f"{name}.py").is_file() or (base / name / "__init__.py").is_file()


def private_reaches(path: Path) -> list[str]:
    """Every place where the module at ``path`` uses another module's underscore name."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    own, imported = _own_names(tree), _imported(tree)
    hits = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            internal = node.level > 0 or (node.module or "").split(".")[0] == "coilpath"
            for a in node.names:
                if internal and _private(a.name) and not _is_module(path, node, a.name):
                    hits.append((node.lineno, f"from {'.' * node.level}{node.module or ''} import {a.name}"))
        elif isinstance(node, ast.Attribute) and _private(node.attr):
            owner = node.value.id if isinstance(node.value, ast.Name) else None
            if owner in ("self", "cls"):
                continue
            if owner in imported or node.attr not in own:
                hits.append((node.lineno, ast.unparse(node)))
        elif isinstance(node, ast.Call) and _call_name(node) in ATTR_CALLS and len(node.args) > 1:
            obj, name = node.args[0], node.args[1]
            if isinstance(obj, ast.Name) and obj.id in imported and isinstance(name, ast.Constant):
                if isinstance(name.value, str) and _private(name.value):
                    hits.append((node.lineno, ast.unparse(node)))
    return [f"{_rel(path)}:{line}: {what}" for line, what in sorted(hits)]


def test_no_module_reads_another_modules_private_names():
    hits = [h for path in MODULES for h in private_reaches(path)]
    assert hits == [], "make the name public or move the code:\n" + "\n".join(hits)


def test_the_private_reach_check_finds_each_kind(tmp_path, monkeypatch):
    # The check above passes only if it can fail: one module with each kind of reach-in.
    pkg = tmp_path / "coilpath"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "_kernel.py").write_text("def place(): ...\n")
    (pkg / "sub" / "__init__.py").write_text("")
    (pkg / "other.py").write_text("def _helper(): ...\nclass Box:\n    def __init__(self):\n        self._size = 1\n")
    (pkg / "sub" / "user.py").write_text(
        "import collections\n"
        "from .. import _kernel\n"  # a private module: fine
        "from .._kernel import place\n"  # a public name of a private module: fine
        "from ..other import _helper\n"  # 1
        "from coilpath.other import _helper as h\n"  # 2
        "from .. import other\n"
        "other._helper()\n"  # 3
        "getattr(other, '_helper')\n"  # 4
        "def size(box):\n"
        "    return box._size\n"  # 5: Box._size is defined in other.py
        "class Own:\n"
        "    def __init__(self):\n"
        "        object.__setattr__(self, '_n', 1)\n"
        "    def same(self, o):\n"
        "        return o._n == self._n and self._size\n"  # own name; self: fine
        "collections.namedtuple('P', 'x')(1)._asdict()\n"  # a public API
    )
    monkeypatch.setattr(__import__(__name__), "SRC", pkg)
    hits = private_reaches(pkg / "sub" / "user.py")
    assert [h.split(": ", 1)[1] for h in hits] == [
        "from ..other import _helper",
        "from coilpath.other import _helper",
        "other._helper",
        "getattr(other, '_helper')",
        "box._size",
    ], hits


def test_no_source_module_is_over_800_lines():
    sizes = {_rel(p): len(p.read_text(encoding="utf-8").splitlines()) for p in MODULES}
    long = {name: n for name, n in sizes.items() if n > MAX_LINES and name not in LONG_MODULES}
    assert long == {}, f"split these modules (at most {MAX_LINES} lines): {long}"


def _public(path: Path) -> bool:
    parts = path.relative_to(SRC).with_suffix("").parts
    return parts[-1] != "__main__" and not any(p.startswith("_") and p != "__init__" for p in parts)


def _bound_names(tree: ast.Module) -> set[str] | None:
    """Top-level names of a module; ``None`` when a module ``__getattr__`` or a ``*`` import provides more."""
    names: set[str] = set()
    for node in tree.body:
        if isinstance(node, ast.FunctionDef) and node.name == "__getattr__":
            return None
        if isinstance(node, ast.ImportFrom) and any(a.name == "*" for a in node.names):
            return None
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
            names.add(node.name)
        elif isinstance(node, ast.Import | ast.ImportFrom):
            names |= {(a.asname or a.name).split(".")[0] for a in node.names}
        else:
            names |= {n.id for n in ast.walk(node) if isinstance(n, ast.Name) and isinstance(n.ctx, ast.Store)}
    return names


def test_every_public_module_declares_all_and_defines_its_names():
    missing, unknown = [], {}
    for path in filter(_public, MODULES):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        decl = next(
            (
                n.value
                for n in tree.body
                if isinstance(n, ast.Assign) and any(getattr(t, "id", "") == "__all__" for t in n.targets)
            ),
            None,
        )
        if decl is None:
            missing.append(_rel(path))
            continue
        bound = _bound_names(tree)
        if bound is None:  # lazy or re-exported names: ask the module itself (its __all__ may be computed)
            module = importlib.import_module(_module_name(path))
            absent = [n for n in module.__all__ if not hasattr(module, n)]
        else:
            absent = [n for n in ast.literal_eval(decl) if n not in bound]
        if absent:
            unknown[_rel(path)] = absent
    assert missing == [], f"public modules without __all__: {missing}"
    assert unknown == {}, f"names in __all__ that the module does not define: {unknown}"


def test_import_coilpath_loads_no_numerical_library():
    # The entry points of the top level load on first use: `coilpath --help` and
    # `import coilpath` do not pay for numpy, scipy, pydantic, matplotlib or numba.
    code = (
        "import sys, coilpath\n"
        "heavy = ('numpy', 'scipy', 'pydantic', 'matplotlib', 'numba', 'pymoo', 'dask')\n"
        "print(sorted({m.split('.')[0] for m in sys.modules} & set(heavy)))\n"
    )
    env = {**os.environ, "PYTHONPATH": str(SRC.parent)}
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True)
    assert done.stdout.strip() == "[]"


def test_the_top_level_names_load_on_first_use():
    import coilpath

    assert {"load_scenario", "Formation", "bench_dragon", "simulate", "place_chain", "clearance"} <= set(
        coilpath.__all__
    )
    assert {"trajectory", "first_contact", "min_pitch", "max_lead_speed", "s_curve"} <= set(coilpath.__all__)
    for name in coilpath.__all__:
        obj = getattr(coilpath, name)
        if callable(obj):  # the very object of the module that defines it
            assert getattr(importlib.import_module(obj.__module__), obj.__name__) is obj, name
    assert set(coilpath.__all__) <= set(dir(coilpath))
    assert coilpath.studies is importlib.import_module("coilpath.studies")  # submodules too
    with pytest.raises(AttributeError, match="has no attribute 'nope'"):
        _ = coilpath.nope


# ---------------------------------------------------------------------------------------------
# The layers: every import is one docs/architecture.md allows.

ARCHITECTURE = ROOT / "docs" / "architecture.md"


def _unit(module: str) -> str:
    """The unit of the architecture a dotted module belongs to: ``coilpath.turn.design.ga`` → ``turn``."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "coilpath"


def _imports(path: Path) -> set[str]:
    """The coilpath modules a module imports (anywhere in it, lazily or not)."""
    name = _module_name(path)
    package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names if a.name.split(".")[0] == "coilpath"}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                source = ".".join([*base, *([node.module] if node.module else [])])
            elif (node.module or "").split(".")[0] == "coilpath":
                source = node.module
            else:
                continue
            folder = SRC.parent.joinpath(*source.split("."))
            for a in node.names:  # `from . import io` imports a module; `from . import __version__` a name
                is_module = (folder / f"{a.name}.py").is_file() or (folder / a.name / "__init__.py").is_file()
                found.add(f"{source}.{a.name}" if is_module else source)
    return found


def _allowed_imports() -> dict[str, set[str] | None]:
    """The table of docs/architecture.md: unit → the units it may import (``None``: anything)."""
    text = ARCHITECTURE.read_text(encoding="utf-8").split("\n## Modules\n", 1)[1].split("\n## ", 1)[0]
    table = {}
    for line in text.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) != 3 or not cells[0].startswith("`"):
            continue
        unit = re.match(r"`([\w.]+)`", cells[0]).group(1)
        table[unit] = None if cells[2].startswith("anything") else set(re.findall(r"`([\w.]+)`", cells[2]))
    return table


def test_every_import_is_one_the_architecture_allows():
    allowed = _allowed_imports()
    units = {_unit(_module_name(p)) for p in MODULES}
    assert units - set(allowed) == set(), "modules docs/architecture.md does not describe"
    assert set(allowed) - units == set(), "docs/architecture.md describes modules that do not exist"
    wrong = {}
    for path in MODULES:
        unit = _unit(_module_name(path))
        deps = {_unit(m) for m in _imports(path)} - {unit}
        if allowed[unit] is not None and deps - allowed[unit]:
            wrong[_rel(path)] = sorted(deps - allowed[unit])
    assert wrong == {}, f"imports docs/architecture.md does not allow (move the code or update the table): {wrong}"


def test_the_import_check_reads_relative_and_lazy_imports(tmp_path, monkeypatch):
    pkg = tmp_path / "coilpath"
    (pkg / "turn").mkdir(parents=True)
    for f in ("__init__.py", "io.py", "kinematics.py", "turn/__init__.py", "turn/geometry.py"):
        (pkg / f).write_text("")
    (pkg / "turn" / "traversal.py").write_text(
        "from .. import __version__, io\n"
        "from ..kinematics import place_chain\n"
        "from .geometry import s_curve\n"
        "def f():\n    import coilpath.plot.base\n"
    )
    monkeypatch.setattr(__import__(__name__), "SRC", pkg)
    found = _imports(pkg / "turn" / "traversal.py")
    assert found == {"coilpath", "coilpath.io", "coilpath.kinematics", "coilpath.turn.geometry", "coilpath.plot.base"}
    assert {_unit(m) for m in found} == {"coilpath", "io", "kinematics", "turn", "plot"}


# ---------------------------------------------------------------------------------------------
# Docs that are true: every cited file and section exists; every coilpath.x.y imports.

DOC_FILES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
CITING_FILES = DOC_FILES + MODULES + sorted((ROOT / "benchmarks").glob("*.py"))
# A repository path (docs/…, src/…, tests/…) or a top-level document (DESIGN.md), with an optional #section.
FILE_REF = re.compile(
    r"(?<![\w./-])((?:docs|src|tests|scenarios|benchmarks)/[\w./-]*\w\.\w+|[A-Z][A-Z_]+\.md)(#[\w-]+)?"
)
MD_LINK = re.compile(r"\]\((?!https?:|mailto:)([^)#\s]*)(#[^)\s]+)?\)")
DOTTED = re.compile(r"`(coilpath(?:\.[A-Za-z_]\w*)+)")


def _anchors(doc: Path) -> set[str]:
    """GitHub's anchors of the headings of a Markdown file."""
    heads = re.findall(r"^#+\s+(.+?)\s*$", doc.read_text(encoding="utf-8"), flags=re.M)
    return {re.sub(r"[^\w\- ]", "", h.lower()).replace(" ", "-") for h in heads}


def _cited(path: Path) -> list[tuple[str, Path, str | None]]:
    text = path.read_text(encoding="utf-8")
    refs = [(m.group(0), ROOT / m.group(1), m.group(2)) for m in FILE_REF.finditer(text)]
    if path.suffix == ".md":
        refs += [(m.group(0), (path.parent / m.group(1)).resolve(), m.group(2)) for m in MD_LINK.finditer(text)]
    return refs


def test_docs_and_docstrings_cite_only_files_and_sections_that_exist():
    broken = []
    for path in CITING_FILES:
        for shown, target, anchor in _cited(path):
            if not target.exists():
                broken.append(f"{path.relative_to(ROOT)}: {shown}: no such file")
            elif anchor and target.suffix == ".md" and anchor[1:] not in _anchors(target):
                broken.append(f"{path.relative_to(ROOT)}: {shown}: no such section")
    assert broken == [], "\n".join(broken)


def _resolves(dotted: str) -> bool:
    parts = dotted.split(".")
    for i in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:i]))
        except ImportError:
            continue
        try:
            for attr in parts[i:]:
                obj = getattr(obj, attr)
        except AttributeError:
            return False
        return True
    return False


@pytest.mark.parametrize("doc", DOC_FILES, ids=lambda p: p.name)
def test_every_coilpath_name_in_the_docs_imports(doc):
    names = sorted(set(DOTTED.findall(doc.read_text(encoding="utf-8"))))
    assert [n for n in names if not _resolves(n)] == []
