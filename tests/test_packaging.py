"""The package layout: one namespace, every package listed, README commands."""

from __future__ import annotations

import re
from pathlib import Path

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib  # type: ignore[no-redef]

ROOT = Path(__file__).resolve().parent.parent


def test_every_package_is_listed_in_pyproject():
    cfg = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    listed = set(cfg["packages"])
    mapping = cfg["package-dir"]
    found = {"cdasys"}
    for pkg, folder in mapping.items():
        for init in (ROOT / folder).rglob("__init__.py"):
            rel = init.parent.relative_to(ROOT / folder)
            found.add(".".join([pkg, *rel.parts]) if rel.parts else pkg)
    assert found == listed, f"missing: {found - listed}, extra: {listed - found}"


def test_readme_has_the_two_setup_commands():
    text = (ROOT / "README.md").read_text()
    blocks = re.findall(r"```(?:sh|bash)\n(.*?)```", text, re.S)
    setup = [b for b in blocks if "pip install" in b]
    assert len(setup) == 2
    assert "cdasys run models/cda.yaml" in setup[0]
    assert "pytest" in setup[1]
    ci = (ROOT / ".ci/run").read_text()
    cmd = [ln for ln in setup[1].splitlines() if "pytest" in ln][0].strip()
    assert cmd.split("&&")[-1].strip() in ci
