"""Sphinx configuration of the documentation site (``make docs``; the source root is the repository).

The site is built from the repository root so that the Markdown files people read on the forge
(README.md, benchmarks/README.md, docs/*.md) are pages of the site unchanged, with their relative
links intact. Every other page is generated from the code at build time by
``docs/_ext/site_pages.py``: the API reference, the command-line reference, one page per domain
and per Procgen game, the teachers page.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "docs" / "_ext"))

project = "curriculum-envs"
author = "curriculum-envs developers"
copyright = "curriculum-envs developers"  # noqa: A001 (Sphinx's setting name)
release = version = "0.1.0"

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.mathjax",
    "site_pages",
]

root_doc = "docs/index"
include_patterns = ["README.md", "benchmarks/README.md", "docs/**"]
exclude_patterns = ["docs/_ext/**", "docs/_root/**"]
source_suffix = {".md": "markdown", ".rst": "restructuredtext"}

# Strict: every unresolved cross-reference is a warning, and `make docs` turns warnings into errors.
nitpicky = True
# Names of other libraries (no network at build time, so no intersphinx inventories): their
# references stay plain text instead of links.
nitpick_ignore_regex = [
    (
        r"py:.*",
        r"(numpy|np|gym|gymnasium|torch|torchrl|tensordict|scipy|sklearn|minigrid|ray|stable_baselines3|procgen|gym3|matplotlib|argparse|collections|typing|pathlib|os|io|enum|dataclasses|concurrent|multiprocessing|threading|contextlib|types|abc|json|csv|random|logging|signal|subprocess|builtins|Box2D|pygame)(\..*)?",
    ),
    (r"py:.*", r"(dict|list|tuple|set|frozenset|str|int|float|bool|bytes|object|None|type|callable)(\[.*)?"),
    (
        r"py:.*",
        r"(NDArray|ArrayLike|Path|Any|Callable|Sequence|Mapping|Iterable|Iterator|Literal|Optional|Union|TypeVar|Self|Generator|ndarray|Env|VectorEnv|Space|Box|Discrete|Dict|Tensor|TensorDict|TensorDictBase|Module|Figure|Axes|Namespace|ArgumentParser|Popen|Event|Lock|T|SupportsFloat)",
    ),
]

autodoc_default_options = {"members": True, "show-inheritance": True, "member-order": "bysource"}
autodoc_typehints = "signature"
autodoc_class_signature = "separated"
autodoc_preserve_defaults = False
napoleon_google_docstring = True
napoleon_numpy_docstring = False
napoleon_use_rtype = False
napoleon_attr_annotations = True

myst_heading_anchors = 4
myst_enable_extensions = ["dollarmath", "colon_fence"]
suppress_warnings = []

html_theme = "furo"
html_title = "curriculum-envs"
html_extra_path = ["_root"]  # index.html at the site's root, pointing at docs/index.html
html_show_sourcelink = False
html_copy_source = False

# What the page generator does with the level pictures: "draw" redraws a picture whose task-space
# declaration changed (make docs); "cached" uses the committed pictures and warns (so a strict
# build fails) when one is stale (the test suite's fast build).
site_pictures = os.environ.get("CURRICULUM_DOCS_PICTURES", "cached")
# "compute" runs the simulated-student comparison of the teachers (cached by the sources it
# depends on, under build/); "skip" leaves it out (the test suite's fast build).
site_results = os.environ.get("CURRICULUM_DOCS_RESULTS", "skip")
