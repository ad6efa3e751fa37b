"""Sphinx configuration of lincam's documentation (`make docs`; output in docs/_build/html)."""

from __future__ import annotations

import ast
import os
import sys
from pathlib import Path

sys.path.insert(0, os.path.abspath(".."))

DOCS = Path(__file__).resolve().parent
EXAMPLES = DOCS.parent / "examples"


def write_example_pages() -> None:
    """One page per script of ``examples/`` (its docstring, its picture if ``images/examples/NAME.png``
    exists, its code), and their index from ``examples/README.md``: made from the scripts at each build,
    so the pages cannot drift from them (``docs/examples/`` is generated; git ignores it)."""
    out = DOCS / "examples"
    out.mkdir(exist_ok=True)
    names = sorted(p.stem for p in EXAMPLES.glob("*.py"))
    readme = (EXAMPLES / "README.md").read_text().split("\n", 1)[1]
    toc = "\n".join(names)
    (out / "index.md").write_text(f"# Examples\n{readme}\n```{{toctree}}\n:maxdepth: 1\n\n{toc}\n```\n")
    for name in names:
        doc = ast.get_docstring(ast.parse((EXAMPLES / f"{name}.py").read_text())) or ""
        title = doc.partition("\n")[0]
        picture = DOCS / "images" / "examples" / f"{name}.png"
        shown = f"![{name}](../images/examples/{name}.png)\n\n" if picture.is_file() else ""
        (out / f"{name}.md").write_text(  # the docstring's body is the listing's first lines: not shown twice
            f"# `{name}.py`\n\n{title}\n\n{shown}"
            f"```{{literalinclude}} ../../examples/{name}.py\n:language: python\n```\n")


write_example_pages()

project = "lincam"
author = "the lincam developers"
copyright = "2026, the lincam developers"  # noqa: A001 - Sphinx's name

extensions = ["sphinx.ext.autodoc", "sphinx.ext.autosummary", "numpydoc", "myst_parser", "sphinx.ext.mathjax"]
source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
exclude_patterns = ["_build", "images"]
autosummary_generate = False
autodoc_default_options = {"members": True, "undoc-members": False, "show-inheritance": False}
autodoc_member_order = "bysource"
autodoc_typehints = "none"  # the numpydoc sections give the types (with shapes)
numpydoc_show_class_members = False
numpydoc_validation_checks: set[str] = set()
myst_heading_anchors = 3
suppress_warnings = ["myst.header"]
html_theme = "furo"
html_title = "lincam"
