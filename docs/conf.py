"""Sphinx configuration of the powdercloud site.

Build it from the repository root (README.md gives the same command):

    python -m sphinx -W --keep-going -b html -c docs . docs/_build/html

The source is the repository itself: README.md, ARCHITECTURE.md, CHANGELOG.md and docs/*.md as they
are (so their links work here as on a code host), the API reference from the docstrings
(docs/api/), the command's help (docs/cli.md), and the tutorials docs/tutorials/*.py, which
sphinx-gallery runs at every build.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

# The tutorials run at small N, where one numba thread is the fastest (threads only add overhead,
# and on a busy machine they wait for each other); set before powdercloud imports numba.
os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import powdercloud  # noqa: E402

sys.path.insert(0, str(Path(__file__).parent / "_ext"))

project = "powdercloud"
author = "the powdercloud developers"
copyright = "the powdercloud developers, BSD 3-Clause"
release = version = powdercloud.__version__

extensions = ["myst_parser", "numpydoc", "sphinx.ext.autodoc", "sphinx_gallery.gen_gallery", "powdercloud_docs"]

root_doc = "docs/index"
source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
include_patterns = ["README.md", "ARCHITECTURE.md", "CHANGELOG.md", "docs/**"]
exclude_patterns = [
    "docs/_build",
    "docs/campaign",
    "docs/beyond/cap20000",
    "docs/tutorials/README.rst",
    "docs/auto_tutorials/*.ipynb",
    "docs/auto_tutorials/*.py",
]

# Broken links fail the build: every cross-reference must resolve (powdercloud_docs turns names
# outside the package into text), and so must every Markdown link between the pages.
nitpicky = True
# pydantic's and annotated-types' constraint markers, as the records' annotations show them
# (``Annotated[float, Field(gt=0)]``): not documented objects of any inventory the site links to.
nitpick_ignore = [("py:class", name) for name in ("Gt", "Ge", "AllowInfNan", "FieldInfo", "NoneType")]
myst_heading_anchors = 3

autodoc_default_options = {"member-order": "bysource"}
autodoc_typehints = "signature"
autodoc_preserve_defaults = True
python_use_unqualified_type_names = True
numpydoc_show_class_members = False
numpydoc_xref_param_type = False

sphinx_gallery_conf = {
    "examples_dirs": "docs/tutorials",
    "gallery_dirs": "docs/auto_tutorials",
    "filename_pattern": r"/\d\d_",
    "within_subsection_order": "FileNameSortKey",
    "download_all_examples": False,
    "remove_config_comments": True,
    "abort_on_example_error": True,
    "show_memory": False,
    "matplotlib_animations": False,
    "image_scrapers": ("powdercloud_docs.figure_scraper", "matplotlib"),
    "capture_repr": (),  # the tutorials print what they show
    "write_computation_times": False,  # no sg_execution_times.rst in the repository root
}

html_theme = "furo"
html_title = f"powdercloud {version}"
html_extra_path = ["_root"]  # index.html at the top of the site, pointing at docs/index.html
