"""Sphinx configuration of the skicarve documentation.

Build: ``python -m sphinx -W --keep-going -b html docs docs/_build/html``
(after ``pip install -e '.[docs]'``). Sphinx, because the docstrings are numpydoc
(numpydoc renders them), the gallery runs and renders the examples
(sphinx-gallery), and the CLI reference comes from the argparse parser
(sphinx-argparse); the narrative pages are Markdown (MyST), so they read the same
on a code host.
"""

from __future__ import annotations

import os
from pathlib import Path

import skicarve

ROOT = Path(__file__).resolve().parent.parent

project = "skicarve"
author = "skicarve developers"
copyright = "2026, skicarve developers"
release = skicarve.__version__
version = release

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "sphinx-mathjax-offline",  # MathJax 3 copied into the site: the math renders offline too
    "sphinx.ext.intersphinx",
    "numpydoc",
    "myst_parser",
    "sphinx_gallery.gen_gallery",
    "sphinxarg.ext",
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
exclude_patterns = [
    "_build",
    "Thumbs.db",
    ".DS_Store",
    "auto_examples/*.ipynb",
    "auto_examples/*.py",
    "auto_examples/*.zip",
    "auto_examples/*.json",
    "auto_examples/*.md5",
]
myst_enable_extensions = ["dollarmath", "amsmath", "colon_fence"]
myst_heading_anchors = 3

# API reference: only the public names of skicarve (skicarve.__all__)
autosummary_generate = True
autodoc_default_options = {"members": True, "inherited-members": False}
autodoc_typehints = "none"  # numpydoc renders the types from the docstrings
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False

intersphinx_mapping = {}  # offline build: no inventories are fetched

sphinx_gallery_conf = {
    "examples_dirs": str(ROOT / "examples"),
    "gallery_dirs": "auto_examples",
    "filename_pattern": r"/plot_",
    "ignore_pattern": r"__init__\.py",
    "within_subsection_order": "FileNameSortKey",
    "download_all_examples": False,
    "remove_config_comments": True,
    "reset_modules": ("matplotlib",),
    "abort_on_example_error": True,
    "show_memory": False,
    "min_reported_time": 1,
}

html_theme = "pydata_sphinx_theme"
html_title = f"skicarve {release}"
html_theme_options = {
    "navigation_with_keys": False,
    "show_toc_level": 2,
}
html_static_path: list[str] = []

# the examples plot with matplotlib's non-interactive backend
os.environ.setdefault("MPLBACKEND", "Agg")


def _check_api_page() -> None:
    """Fail the build when a public name of skicarve is missing from api.rst."""
    text = (Path(__file__).parent / "api.rst").read_text(encoding="utf-8")
    missing = [n for n in skicarve.__all__ if f"\n   {n}\n" not in text and f"``{n}``" not in text]
    if missing:
        raise RuntimeError(f"docs/api.rst does not list these names of skicarve.__all__: {missing}")


_check_api_page()
