"""fkbs is a plain library: no module in it imports Django or RNA's apps."""

import ast
from pathlib import Path

import fkbs

BANNED = {"django", "robot", "dashboard", "rna_site", "channels", "celery"}
OPTIONAL = {"skfuzzy", "fuzzylite"}


def _imports(path):
    tree = ast.parse(path.read_text(encoding="utf-8"))
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                yield a.name.split(".")[0], node
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            yield node.module.split(".")[0], node


def test_no_module_in_fkbs_imports_django_or_the_apps():
    files = sorted(Path(fkbs.__file__).parent.glob("*.py"))
    assert files
    for path in files:
        for name, _ in _imports(path):
            assert name not in BANNED, f"{path.name} imports {name}"


def test_only_numpy_and_the_standard_library_are_imported_at_module_level():
    import sys

    allowed = {"numpy", "fkbs"} | set(sys.stdlib_module_names)
    for path in sorted(Path(fkbs.__file__).parent.glob("*.py")):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for node in tree.body:
            if isinstance(node, ast.Import | ast.ImportFrom) and getattr(node, "level", 0) == 0:
                names = (
                    [a.name for a in node.names] if isinstance(node, ast.Import) else [node.module]
                )
                for n in names:
                    assert n.split(".")[0] in allowed, f"{path.name} imports {n} at module level"
        for name, _ in _imports(path):
            if name in OPTIONAL:
                assert path.name == "bench.py", f"{path.name} imports optional {name}"
