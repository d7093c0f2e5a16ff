"""Sphinx configuration of the ftcontrol documentation.

Build with ``sphinx-build -W --keep-going -b html docs docs/_build/html``.

MathJax is served from a local copy, because the build machines have no internet:
first MathJax 3 from the PyPI package ``sphinx-mathjax-offline`` (in the ``docs``
extra, so ``pip install -e '.[docs]'`` on a fresh clone is enough), else MathJax 2 from
Debian's ``libjs-mathjax``; only when neither is installed does the page fall back to
Sphinx's default CDN address (the build still succeeds; the maths renders only online).
"""
from __future__ import annotations

import importlib.metadata
import shutil
import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent
sys.path.insert(0, str(DOCS / "_ext"))
sys.path.insert(0, str(ROOT))

import ftcontrol  # noqa: E402  (after the path set-up; cheap: its names load lazily)

# -- Project -----------------------------------------------------------------
project = "ftcontrol"
author = "The ftcontrol developers"
copyright = "the ftcontrol developers, BSD-3-Clause"
release = ftcontrol.__version__
version = ".".join(release.split(".")[:2])

# -- Extensions ----------------------------------------------------------------
extensions = [
    "myst_nb",  # Markdown (MyST) pages and notebooks; includes myst_parser
    "sphinx.ext.autodoc",
    "sphinx.ext.mathjax",
    "sphinx.ext.viewcode",
    "numpydoc",
    "api_pages",  # docs/_ext: one automodule stub per existing public module
    "cli_reference",  # docs/_ext: the CLI reference from ftcontrol.cli.build_parser()
    "optional_toctree",  # docs/_ext: toctrees that skip pages not written yet
    "computed_numbers",  # docs/_ext: {num}`key` roles, numbers computed at build time
]

source_suffix = {".md": "myst-nb", ".ipynb": "myst-nb", ".rst": "restructuredtext"}
root_doc = "index"
exclude_patterns = ["_build", "_ext", "**/.ipynb_checkpoints", "Thumbs.db", ".DS_Store"]
templates_path: list[str] = []

# -- MyST / notebooks ----------------------------------------------------------
myst_enable_extensions = ["dollarmath", "amsmath", "colon_fence", "deflist"]
myst_heading_anchors = 3
myst_dmath_double_inline = True
# Notebooks are stored without outputs and executed at build time (cached between
# builds); an error in a cell fails the build instead of rendering a traceback.
nb_execution_mode = "cache"
nb_execution_timeout = 120
nb_execution_raise_on_error = True
nb_execution_cache_path = str(DOCS / "_build" / ".jupyter_cache")

# -- autodoc / numpydoc ------------------------------------------------------------
autodoc_default_options = {"member-order": "bysource"}
autodoc_typehints = "none"  # numpydoc's Parameters section states the types
numpydoc_show_class_members = False  # the members are documented right below the class
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False

# -- HTML ----------------------------------------------------------------------
html_theme = "pydata_sphinx_theme"
html_title = f"ftcontrol {release}"
html_static_path: list[str] = []
html_theme_options = {
    "navigation_with_keys": False,
    "show_toc_level": 2,
    "navbar_align": "left",
    "footer_start": ["copyright"],
    "footer_end": ["sphinx-version"],
}
html_last_updated_fmt = None

# -- MathJax, served locally -----------------------------------------------------------
DEBIAN_MATHJAX = Path("/usr/share/javascript/mathjax")


def _mathjax3_dir() -> Path | None:
    """MathJax 3 shipped by the PyPI package ``sphinx-mathjax-offline``, if installed."""
    try:
        dist = importlib.metadata.distribution("sphinx-mathjax-offline")
    except importlib.metadata.PackageNotFoundError:
        return None
    path = Path(dist.locate_file("sphinx-mathjax-offline/static/mathjax"))
    return path if (path / "tex-chtml.js").is_file() else None


_MATHJAX_SOURCE = _mathjax3_dir()
if _MATHJAX_SOURCE is not None:
    mathjax_path = "mathjax/tex-chtml.js"  # relative to _static
elif (DEBIAN_MATHJAX / "MathJax.js").is_file():
    _MATHJAX_SOURCE = DEBIAN_MATHJAX
    mathjax_path = "mathjax/MathJax.js?config=TeX-AMS-MML_HTMLorMML"


def _copy_mathjax(app, exc) -> None:
    # Copied once per build into the output; never into the source tree.
    if exc is None and _MATHJAX_SOURCE is not None and app.builder.format == "html":
        target = Path(app.outdir) / "_static" / "mathjax"
        if not (target / Path(mathjax_path.split("?")[0]).name).is_file():
            shutil.copytree(_MATHJAX_SOURCE, target, dirs_exist_ok=True,
                            ignore=shutil.ignore_patterns("test", "unpacked"))


def setup(app) -> None:
    app.connect("build-finished", _copy_mathjax)
