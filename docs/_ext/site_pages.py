"""Sphinx extension that writes the site's generated pages from the code, at every build.

* the API reference: one page per module of ``curriculum_envs`` and ``agents_torchrl`` (found by
  walking the packages, so a new module gets its page without anyone listing it), and for each
  package the names it exports, as short entries that point at their defining module;
* the command-line reference: each console script of ``pyproject.toml`` with its ``--help``;
* one page per domain (MultiRoom, BipedalWalker, each Procgen game), from its task-space
  declaration (:mod:`domain_pages`);
* the teachers page (:mod:`teacher_pages`).

It also makes the strict build fail on what a reader would miss: a public name without a
docstring (autodoc would silently leave it out), and it records every code block of the built
site in ``code_blocks.json`` (beside the HTML) for the test that runs them.
"""

from __future__ import annotations

import contextlib
import importlib
import inspect
import io
import json
import pkgutil
import re
import tomllib
from pathlib import Path

from docutils import nodes
from sphinx.application import Sphinx
from sphinx.ext import napoleon
from sphinx.util import logging
from sphinx.util.nodes import make_refnode

logger = logging.getLogger(__name__)

ROOT = Path(__file__).resolve().parents[2]
GENERATED = ROOT / "docs" / "generated"
PACKAGES = ("curriculum_envs", "agents_torchrl")
CODE_BLOCKS = "code_blocks.json"


def write_if_changed(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` unless it already holds it (an unchanged page is not rebuilt)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    if not path.exists() or path.read_text() != text:
        path.write_text(text)


def module_names() -> list[str]:
    """Every module of the two packages, sorted, packages included."""
    names = list(PACKAGES)
    for package in PACKAGES:
        module = importlib.import_module(package)
        names += [info.name for info in pkgutil.walk_packages(module.__path__, package + ".")]
    return sorted(set(names))


def summary(obj: object) -> str:
    """The first sentence-line of an object's docstring ('' when it has none)."""
    doc = inspect.getdoc(obj) or ""
    return doc.split("\n\n")[0].replace("\n", " ").strip()


def _directive_for(obj: object) -> str:
    if inspect.isclass(obj):
        return "py:exception" if issubclass(obj, BaseException) else "py:class"
    if callable(obj):
        return "py:function"
    return "py:data"


def plain_signature(obj: object) -> str:
    """``(name, space, **kwargs)``: the parameters without their annotations (the defining module's
    page has those), so that an entry does not read as a call without arguments; '' if unknown."""
    try:
        signature = inspect.signature(obj)
    except (TypeError, ValueError):
        return ""
    parameters = [parameter.replace(annotation=inspect.Parameter.empty) for parameter in signature.parameters.values()]
    return str(signature.replace(parameters=parameters, return_annotation=inspect.Signature.empty))


def exports_block(package: str) -> str:
    """One short entry per name a package re-exports, pointing at the module that defines it.

    The entries are not targets of their own (each object has one, on its defining module's page);
    a reference written against the package, ``curriculum_envs.TaskSpace``, resolves there through
    :func:`resolve_by_python`.
    """
    module = importlib.import_module(package)
    lines = []
    for name in getattr(module, "__all__", []):
        obj = getattr(module, name, None)
        if obj is None or inspect.ismodule(obj):
            continue  # a submodule listed in __all__ has its own page
        home = getattr(obj, "__module__", None)
        if home is None or home == package or not hasattr(obj, "__qualname__"):
            continue
        canonical = f"{home}.{obj.__qualname__}"
        directive = _directive_for(obj)
        signature = plain_signature(obj) if directive == "py:function" else ""
        lines += [
            f".. {directive}:: {name}{signature}",
            "   :no-index:",
            "",
            f"   {summary(obj)} Defined in :mod:`{home}`: :py:obj:`{canonical}`.",
            "",
        ]
    return "\n".join(lines)


def api_page(name: str) -> str:
    """The Markdown source of one module's API page."""
    module = importlib.import_module(name)
    is_package = hasattr(module, "__path__")
    body = [f"# `{name}`", "", "```{eval-rst}", f".. automodule:: {name}"]
    if is_package:
        body += ["   :no-members:", "", exports_block(name)]
    body += ["```", ""]
    return "\n".join(body)


def write_api_pages() -> list[str]:
    """Write ``generated/api/*.md`` and its index; returns the module names."""
    names = module_names()
    for name in names:
        write_if_changed(GENERATED / "api" / f"{name}.md", api_page(name))
    toc = "\n".join(names)
    index = (
        "# API reference\n\n"
        "Every module of the two packages, generated from the docstrings. Start with\n"
        "{mod}`curriculum_envs` (what `import curriculum_envs` gives you), the task spaces\n"
        "({mod}`curriculum_envs.spaces`), the teachers ({mod}`curriculum_envs.teachers`) and the\n"
        "learner's settings ({mod}`agents_torchrl.config`).\n\n"
        f"```{{toctree}}\n:maxdepth: 1\n\n{toc}\n```\n"
    )
    write_if_changed(GENERATED / "api" / "index.md", index)
    return names


def console_scripts() -> dict[str, str]:
    """``pyproject.toml``'s console scripts: name → ``module:function``."""
    return tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["scripts"]


def script_help(target: str) -> str:
    """What ``<script> --help`` prints, by calling the script's entry point in this process."""
    module_name, function = target.split(":")
    main = getattr(importlib.import_module(module_name), function)
    out = io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.suppress(SystemExit):
        main(["--help"])
    return out.getvalue().rstrip()


def write_cli_page() -> None:
    """Write ``generated/cli.md``: every console script and its ``--help``."""
    parts = [
        "# Command line",
        "",
        "Every console script the package installs, with what its `--help` prints (generated at",
        "build time from the scripts themselves).",
        "",
    ]
    for script, target in console_scripts().items():
        module_name = target.split(":")[0]
        parts += [
            f"## `{script}`",
            "",
            f"Entry point: {{func}}`{target.replace(':', '.')}` (module {{mod}}`{module_name}`).",
            "",
            "```text",
            script_help(target).replace("```", "'''"),
            "```",
            "",
        ]
    write_if_changed(GENERATED / "cli.md", "\n".join(parts))


def readme_section(pattern: str) -> tuple[str, str | None] | None:
    """The README heading matching ``pattern`` (case-insensitive) and the next heading of its level."""
    lines = (ROOT / "README.md").read_text().splitlines()
    for index, line in enumerate(lines):
        match = re.match(r"(#+) ", line)
        if match and re.search(pattern, line, flags=re.I):
            level = len(match.group(1))
            following = (other for other in lines[index + 1 :] if re.match(rf"#{{1,{level}}} ", other))
            return line, next(following, None)
    return None


def include_readme(heading: str, until: str | None) -> list[str]:
    """A MyST include of the README between two headings, its links kept relative to the README."""
    # Quoted: an unquoted option value starting with "#" would be read as a comment (no value).
    options = [f":start-after: {json.dumps(heading, ensure_ascii=False)}"] + (
        [f":end-before: {json.dumps(until, ensure_ascii=False)}"] if until else []
    )
    return ["```{include} ../../README.md", *options, ":relative-docs: .", ":relative-images:", "```", ""]


def write_guarantees_page() -> None:
    """Write ``generated/guarantees.md``: the README's guarantees section, and where each is enforced."""
    lines = ["# Guarantees", ""]
    section = readme_section(r"guarantee")
    if section is not None:
        lines += include_readme(*section)
    else:
        lines += [
            "What the package promises about runs, bad input and data files, and where it is enforced.",
            "The full statements are in the guide: [checkpoints and resuming](/README.md#training-with-the-reference-learner-agents_torchrl),",
            "[what every teacher checks](/README.md#teachers), [task spaces are data](/README.md#task-spaces).",
            "",
        ]
    lines += [
        "## Where it is enforced",
        "",
        "- **A kill costs at most one checkpoint interval.** {mod}`agents_torchrl.checkpoint` writes every checkpoint",
        "  atomically and verifies it on load; a corrupt or mismatched one is a one-line",
        "  {class}`~curriculum_envs.errors.CheckpointError`. `curate-train --resume` continues from the last complete one.",
        "- **Bad input is refused before it changes state**, with an error naming the value and what was expected:",
        "  {class}`~curriculum_envs.errors.InvalidTaskError` and {class}`~curriculum_envs.errors.TaskSpaceError` for tasks",
        "  and declarations, {class}`~curriculum_envs.errors.UnknownNameError` and",
        "  {class}`~curriculum_envs.errors.UnknownSettingError` for names and settings. Every teacher checks what it",
        "  learns from ({meth}`~curriculum_envs.teachers.Teacher.observe`) and whose state it loads",
        "  ({meth}`~curriculum_envs.teachers.Teacher.load_state_dict`).",
        "- **Data files never run code.** Task spaces ({meth}`~curriculum_envs.spaces.TaskSpace.from_file`), configs",
        "  ({mod}`agents_torchrl.config`) and checkpoints are TOML, YAML or JSON read as data; the model weights load with",
        "  `torch.load(weights_only=True)`.",
        "",
    ]
    write_if_changed(GENERATED / "guarantees.md", "\n".join(lines))


def write_experiments_page() -> None:
    """Write ``generated/experiments.md``: every page and plot of ``docs/experiments``."""
    folder = ROOT / "docs" / "experiments"
    pages = sorted(folder.glob("*.md"))
    plots = sorted(folder.glob("*.png"))
    lines = [
        "# Experiment results",
        "",
        "Runs of the paper's experiments with the reference learner (`curate-experiment`). The commands, machines",
        "and tables are in [Benchmarks: Paper experiment](/benchmarks/README.md#paper-experiment-multiroom-table-1).",
        "",
    ]
    if pages:
        lines += ["```{toctree}", ":maxdepth: 1", "", *(f"/docs/experiments/{page.stem}" for page in pages), "```", ""]
    for plot in plots:
        title = plot.stem.replace("-", " ")
        lines += [f"## {title}", "", f"![{title}](/docs/experiments/{plot.name})", ""]
    write_if_changed(GENERATED / "experiments.md", "\n".join(lines))


def generate(app: Sphinx) -> None:
    """``builder-inited``: write every generated page before Sphinx reads the sources."""
    import domain_pages
    import teacher_pages

    write_api_pages()
    write_cli_page()
    write_guarantees_page()
    write_experiments_page()
    domain_pages.write_domain_pages(GENERATED / "domains", pictures=app.config.site_pictures)
    teacher_pages.write_teachers_page(
        GENERATED / "teachers.md", results=app.config.site_results, cache=ROOT / "build" / "docs-cache"
    )


def is_public(name: str) -> bool:
    """A name a user is meant to touch: no leading underscore, dunders excluded."""
    return not name.startswith("_")


def check_docstring(app: Sphinx, what: str, name: str, obj: object, skip: bool, options: dict) -> bool | None:
    """``autodoc-skip-member``: warn about a public function, class or method without a docstring.

    Autodoc silently leaves such a member out; in the strict build the warning fails the build.
    Data attributes are left alone: a class documents its fields in its own docstring.
    """
    if isinstance(obj, (classmethod, staticmethod)):
        obj = obj.__func__
    elif inspect.ismethod(obj):  # a classmethod, as the class hands it out
        obj = obj.__func__
    if not is_public(name) or not (
        inspect.isfunction(obj) or inspect.isclass(obj) or isinstance(obj, property) or inspect.ismethoddescriptor(obj)
    ):
        return None
    if skip and getattr(obj, "__doc__", None):
        return None  # skipped for another reason (not in __all__, imported, ...)
    if not (inspect.getdoc(obj) if not isinstance(obj, property) else obj.__doc__):
        if skip and not _defined_in_documented_module(app, obj):
            return None
        logger.warning(
            f"public {what} member {name!r} ({_where(obj)}) has no docstring: add one line saying what it is for"
        )
    return None


def _defined_in_documented_module(app: Sphinx, obj: object) -> bool:
    target = obj.fget if isinstance(obj, property) else obj
    module = getattr(target, "__module__", "") or ""
    return module.split(".")[0] in PACKAGES


def _where(obj: object) -> str:
    target = obj.fget if isinstance(obj, property) else obj
    try:
        return f"{inspect.getsourcefile(target)}:{inspect.getsourcelines(target)[1]}"
    except (TypeError, OSError):
        return getattr(target, "__qualname__", repr(target))


MISSING = object()
"""What :func:`lookup` returns for a name that exists nowhere (None is a legitimate value)."""


def lookup(module_name: str | None, class_name: str | None, target: str) -> object:
    """What ``target`` names where it is written, or :data:`MISSING`.

    Looked up in its class, its module's namespace, the packages above the module, as a fully
    qualified name, and finally in every module of the two packages (when exactly one has it).
    A docstring's ``:class:`CheckpointError``` means the ``CheckpointError`` its module imports;
    Sphinx alone only finds names documented in that same module.
    """
    scopes: list[object] = []
    if module_name:
        with contextlib.suppress(ImportError):
            module = importlib.import_module(module_name)
            if class_name:
                owner = _follow(module, class_name)
                if owner is not MISSING:
                    scopes.append(owner)
            scopes.append(module)
            parts = module_name.split(".")
            scopes += [importlib.import_module(".".join(parts[:end])) for end in range(len(parts) - 1, 0, -1)]
    for scope in scopes:
        found = _follow(scope, target)
        if found is not MISSING:
            return found
    head, _, rest = target.partition(".")
    with contextlib.suppress(ImportError):  # a fully qualified name
        return _follow(importlib.import_module(head), rest) if rest else importlib.import_module(head)
    candidates = []
    for name in module_names():
        found = _follow(importlib.import_module(name), target)
        if found is not MISSING and all(found is not other for other in candidates):
            candidates.append(found)
    if len(candidates) == 1:
        return candidates[0]
    if not candidates and "." not in target:  # a submodule named by its last part (``:mod:`evaluate```)
        modules = [name for name in module_names() if name.rsplit(".", 1)[-1] == target]
        if len(modules) == 1:
            return importlib.import_module(modules[0])
    return MISSING


def _follow(scope: object, dotted: str) -> object:
    obj = scope
    for part in dotted.split(".") if dotted else []:
        if inspect.ismodule(obj) and not hasattr(obj, part):
            with contextlib.suppress(ImportError):
                importlib.import_module(f"{obj.__name__}.{part}")
        if inspect.isclass(obj):
            owner, obj = obj, inspect.getattr_static(obj, part, MISSING)
            if obj is MISSING and part in getattr(owner, "__dataclass_fields__", {}):
                obj = None  # a dataclass field without a default: real, documented by its class
        else:
            obj = getattr(obj, part, MISSING)
        if obj is MISSING:
            return MISSING
    return obj


def qualified_name(obj: object) -> str | None:
    """``module.qualname`` of a module, class, function, method or property; None for plain data."""
    if inspect.ismodule(obj):
        return obj.__name__
    if isinstance(obj, (staticmethod, classmethod)):
        obj = obj.__func__
    if isinstance(obj, property):
        obj = obj.fget
    module, qualname = getattr(obj, "__module__", None), getattr(obj, "__qualname__", None)
    return f"{module}.{qualname}" if module and qualname else None


def resolve_by_python(app: Sphinx, env, node, contnode):
    """``missing-reference``: resolve a Python reference as Python would, from where it is written.

    The name is looked up in its class and module (:func:`lookup`); when it is one of ours and
    documented, the reference links there. A name that exists but is not part of the reference
    (a private helper, another library's method such as gymnasium's ``Env.step``) is kept as code
    text, without a warning. A name that does not exist stays a warning: a broken reference.
    """
    if node.get("refdomain") != "py":
        return None
    target = node["reftarget"].lstrip("~.")
    obj = lookup(node.get("py:module"), node.get("py:class"), target)
    domain = env.get_domain("py")
    if obj is MISSING:  # a method named alone from its module's docstring: the one documented object of that name
        matches = [name for name in domain.objects if name.endswith("." + target)]
        if len(matches) == 1:
            entry = domain.objects[matches[0]]
            return make_refnode(app.builder, node["refdoc"], entry.docname, entry.node_id, contnode, matches[0])
        return None
    full = qualified_name(obj)
    if full is not None:
        if full in domain.modules:
            entry = domain.modules[full]
            return make_refnode(app.builder, node["refdoc"], entry.docname, entry.node_id, contnode, full)
        if full in domain.objects:
            entry = domain.objects[full]
            return make_refnode(app.builder, node["refdoc"], entry.docname, entry.node_id, contnode, full)
    if full is None or full.split(".")[0] not in PACKAGES or any(part.startswith("_") for part in full.split(".")):
        return contnode  # real, but not part of this reference
    return None


ABSOLUTE_VALUE = re.compile(r"(?<![\\\w|`])\|(?=[^\s|])([^|\n`]*?[^\s|\\])\|(?![\w|`])")


def escape_absolute_values(app: Sphinx, what: str, name: str, obj: object, options: dict, lines: list[str]) -> None:
    """``autodoc-process-docstring`` (before napoleon): ``|Â_t|`` is an absolute value, not an rST substitution."""
    for index, line in enumerate(lines):
        if "|" in line and not line.lstrip().startswith(("| ", "+-", "+=")):
            lines[index] = ABSOLUTE_VALUE.sub(lambda match: rf"\|{match.group(1)}\|", line)


def inherited_from_elsewhere(app: Sphinx, what: str, name: str, obj: object, options: dict, lines: list[str]) -> None:
    """``autodoc-process-docstring``: a method that inherits another library's docstring says so.

    ``ParametricProcgenEnv.step`` without a docstring of its own would show gymnasium's
    ``Env.step`` text (written for another site's markup); a pointer to it is what helps.
    """
    if what != "method" or getattr(obj, "__doc__", None) or not lines:
        return
    owner_name, _, attribute = name.rpartition(".")
    owner = lookup(owner_name.rpartition(".")[0], None, owner_name.rpartition(".")[2]) if "." in owner_name else MISSING
    if not inspect.isclass(owner):
        return
    for base in owner.__mro__[1:]:
        if attribute in vars(base) and getattr(vars(base)[attribute], "__doc__", None):
            if base.__module__.split(".")[0] not in PACKAGES:
                lines[:] = [f"As ``{base.__module__}.{base.__qualname__}.{attribute}`` (documented there)."]
            return


def napoleon_except_attributes(app: Sphinx, what: str, name: str, obj: object, options: dict, lines: list[str]) -> None:
    """Napoleon for functions and classes only: an attribute's docstring here is prose.

    Napoleon reads the first line of an attribute's docstring as ``type: description``, so
    ``"Every Procgen game: a 64×64 RGB frame."`` would document a type named "Every Procgen game".
    """
    if what not in ("data", "attribute", "property"):
        napoleon._process_docstring(app, what, name, obj, options, lines)


def collect_code_blocks(app: Sphinx, doctree: nodes.document, docname: str) -> None:
    """``doctree-resolved``: remember every literal block of the page with its language."""
    blocks = app.env.__dict__.setdefault("site_code_blocks", {})
    page = []
    for node in doctree.findall(nodes.literal_block):
        page.append({"language": node.get("language", ""), "source": node.astext()})
    blocks[docname] = page


def write_code_blocks(app: Sphinx, exception: Exception | None) -> None:
    """``build-finished``: write ``code_blocks.json`` beside the HTML."""
    if exception is None:
        blocks = app.env.__dict__.get("site_code_blocks", {})
        (Path(app.outdir) / CODE_BLOCKS).write_text(json.dumps(blocks, indent=1, sort_keys=True))


def setup(app: Sphinx) -> dict:
    """Register the settings and the event handlers."""
    app.add_config_value("site_pictures", "cached", "env")
    app.add_config_value("site_results", "skip", "env")
    app.connect("builder-inited", generate)
    app.connect("autodoc-skip-member", check_docstring)
    app.setup_extension("sphinx.ext.napoleon")
    for listener in list(app.events.listeners.get("autodoc-process-docstring", [])):
        if listener.handler is napoleon._process_docstring:
            app.disconnect(listener.id)
    app.connect("autodoc-process-docstring", escape_absolute_values, priority=400)
    app.connect("autodoc-process-docstring", inherited_from_elsewhere, priority=450)
    app.connect("autodoc-process-docstring", napoleon_except_attributes)
    app.connect("missing-reference", resolve_by_python)
    app.connect("doctree-resolved", collect_code_blocks)
    app.connect("build-finished", write_code_blocks)
    return {"parallel_read_safe": False, "parallel_write_safe": True}
