"""Every stage's deps in dvc.yaml cover what its script imports from src/hypertasr.

A module a stage imports but does not list would leave stale results that `dvc status` calls up
to date. The import closure is read statically (every `import`/`from ... import`, function-level
ones included, plus the packages' `__init__.py` files Python runs on the way), so the check needs
no simulator and runs in a second.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src"
PKG = "hypertasr"


def _module_file(name: str) -> Path | None:
    """src/ file of a dotted module name inside the package, or None."""
    if name != PKG and not name.startswith(PKG + "."):
        return None
    base = SRC.joinpath(*name.split("."))
    if (base / "__init__.py").is_file():
        return base / "__init__.py"
    if base.with_suffix(".py").is_file():
        return base.with_suffix(".py")
    return None


def _package_inits(name: str) -> list[Path]:
    parts = name.split(".")
    return [f for i in range(1, len(parts) + 1) if (f := _module_file(".".join(parts[:i])))]


def _imports(path: Path) -> set[str]:
    """Dotted names a file imports (module names, and module.attr candidates for `from` imports)."""
    tree = ast.parse(path.read_text(), filename=str(path))
    if path.is_relative_to(SRC):
        here = list(path.relative_to(SRC).parts[:-1])  # the package a relative import starts from
    else:
        here = []
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = here[: len(here) - node.level + 1] if node.level > 1 else here
                mod = ".".join([*base, *(node.module.split(".") if node.module else [])])
            else:
                mod = node.module or ""
            out.add(mod)
            out.update(f"{mod}.{a.name}" for a in node.names)
    return out


def import_closure(script: Path) -> set[Path]:
    """Every src/hypertasr file that running ``script`` can import."""
    seen: set[Path] = set()
    todo = [script]
    while todo:
        f = todo.pop()
        for name in _imports(f):
            for dep in [*_package_inits(name), _module_file(name)]:
                if dep is not None and dep not in seen:
                    seen.add(dep)
                    todo.append(dep)
    return seen


def _stages() -> list[tuple[str, Path, list[str]]]:
    """(stage name, script, deps) for each stage of dvc.yaml, templates left unexpanded."""
    dvc = yaml.safe_load((ROOT / "dvc.yaml").read_text())
    out = []
    for name, st in dvc["stages"].items():
        body = st.get("do", st)
        m = re.search(r"python (stages/\S+\.py)", body["cmd"])
        assert m, f"stage {name}: no `python stages/<script>.py` in its cmd"
        out.append((name, ROOT / m.group(1), [d for d in body.get("deps", []) if "${" not in d]))
    return out


def _covered(f: Path, deps: list[str]) -> bool:
    rel = f.relative_to(ROOT).as_posix()
    return any(rel == d.rstrip("/") or rel.startswith(d.rstrip("/") + "/") for d in deps)


@pytest.mark.parametrize("stage,script,deps", _stages(), ids=[s[0] for s in _stages()])
def test_deps_cover_import_closure(stage, script, deps):
    assert script.is_file(), f"stage {stage}: script {script.relative_to(ROOT)} does not exist"
    missing = sorted(f.relative_to(ROOT).as_posix() for f in import_closure(script) if not _covered(f, deps))
    assert not missing, f"stage {stage}: deps in dvc.yaml miss imported modules: {', '.join(missing)}"
    assert _covered(script, deps), f"stage {stage}: deps miss its own script {script.relative_to(ROOT)}"


def test_closure_finds_function_level_and_relative_imports(tmp_path):
    """The checker itself: a module imported inside a function counts."""
    script = tmp_path / "s.py"
    script.write_text("def main():\n    from hypertasr.data.demos import generate_demos\n")
    closure = {f.relative_to(SRC).as_posix() for f in import_closure(script)}
    assert {"hypertasr/__init__.py", "hypertasr/data/__init__.py", "hypertasr/data/demos.py"} <= closure
    assert "hypertasr/config/__init__.py" in closure  # demos.py imports it at module level


def test_per_run_stages_do_not_depend_on_the_run_list():
    """A stage per run (foreach train_runs.runs) reads its own run's entry, never the whole list:
    adding a seed to train_runs must leave every existing run's stages up to date."""
    stages = yaml.safe_load((ROOT / "dvc.yaml").read_text())["stages"]
    per_run = {k: v["do"] for k, v in stages.items() if v.get("foreach") == "${train_runs.runs}"}
    assert {"train", "offline", "eval", "summary"} <= set(per_run)
    for name, body in per_run.items():
        keys = [p if isinstance(p, str) else next(iter(p)) for p in body.get("params", [])]
        assert not [k for k in keys if k == "train_runs" or k.startswith("train_runs.")], name
