"""Sphinx configuration of rled's documentation site.

Built by ``sphinx-build -W -n -b html docs docs/_build/html`` (warnings are errors, every
cross-reference must resolve).  The tutorials are sphinx-gallery scripts under
``docs/examples``, run at build time in this process, so their figures and printed output
are the build's own; the CLI reference is read off ``rled.cli.parser()`` by sphinx-argparse
and the scenario reference off ``rled.io.scenario.schema.SCHEMA``.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path
from typing import Any

HERE = Path(__file__).parent
sys.path.insert(0, str(HERE))

from paths_page import paths_table  # noqa: E402
from schema_page import schema_page  # noqa: E402

project = "rled"
author = "the rled developers"
copyright = "2026, the rled developers"

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    # MathJax served from the site itself (copied into _static/mathjax): the model's
    # equations render without a network, as the site is read from docs/_build
    "sphinx-mathjax-offline",
    "numpydoc",
    "myst_parser",
    "sphinx_gallery.gen_gallery",
    "sphinxarg.ext",
    "sphinx_copybutton",
]

# flags print as typed: Sphinx's smart quotes would turn the CLI reference's "--solver"
# into an en dash, and a copied flag would fail
smartquotes = False

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
exclude_patterns = [
    "_build",
    "examples/*.md",
    "examples/GALLERY_HEADER.rst",
    "explanation/paths-table.md",
]
myst_enable_extensions = ["dollarmath"]
myst_heading_anchors = 3

# -- the API reference: autosummary pages from the numpydoc docstrings -----------------
autosummary_generate = True
autodoc_typehints = "none"  # the numpydoc sections give types, shapes and units
numpydoc_show_class_members = False
numpydoc_xref_param_type = False
# No intersphinx (the build runs without a network): names from numpy, scipy and the
# standard library are plain text, not missing references of rled.
# The reference documents the public API (``rled.__all__``); a docstring that names an
# internal module or function (``rled.sim.rodas.resolved_method``, or a bare ``KINDS``)
# renders it as code; a name of the public API (``rled.simulate``) must resolve.
nitpick_ignore_regex = [
    ("py:.*", r"(numpy|np|scipy|numba|dask|collections|typing|enum|pathlib|argparse)\..*"),
    ("py:.*", r"rled\.(core|model|control|sim|analysis|io|export|cli)(\..*)?"),
    ("py:.*", r"(?!rled\.)[A-Za-z_]\w*(\.\w+)?"),
]
templates_path = ["_templates"]
# |u| and |i| in the CLI's help are absolute values, not reStructuredText substitutions
rst_prolog = "\n".join(
    f".. |{name}| replace:: \\|{name}\\|" for name in ("u", "i", "q - q_d", "q - q(0)")
)

# -- the tutorials: scripts run at build time -----------------------------------------
sphinx_gallery_conf = {
    "examples_dirs": "examples",
    "gallery_dirs": "tutorials",
    "filename_pattern": r"/\d\d_",
    "within_subsection_order": "FileNameSortKey",
    "download_all_examples": False,
    "show_memory": False,
    "remove_config_comments": True,
    "abort_on_example_error": True,
    "capture_repr": (),  # a cell's last value (an exit status) is not echoed
}

# -- the site ------------------------------------------------------------------------
html_theme = "pydata_sphinx_theme"
html_title = "rled"
html_theme_options = {
    "navigation_depth": 2,
    "show_toc_level": 2,
    "navbar_align": "left",
}
html_sidebars: dict[str, list[str]] = {}


def _absolute_values(
    app: Any, what: str, name: str, obj: Any, options: Any, lines: list[str]
) -> None:
    """Escape ``|x|`` (an absolute value in rled's docstrings) so reST reads no substitution."""
    lines[:] = [re.sub(r"(?<!\\)\|", r"\\|", line) for line in lines]


def _write_if_changed(path: Path, text: str) -> None:
    """Write a generated page only when its text changed (keeps Sphinx's cache of it)."""
    if not path.exists() or path.read_text(encoding="utf-8") != text:
        path.write_text(text, encoding="utf-8")


def setup(app: Any) -> None:
    """Write the scenario reference and the paths table; escape absolute values in docstrings."""
    _write_if_changed(HERE / "reference" / "scenario-keys.md", schema_page())
    _write_if_changed(HERE / "explanation" / "paths-table.md", paths_table())
    app.connect("autodoc-process-docstring", _absolute_values)
