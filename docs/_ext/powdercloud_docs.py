"""Sphinx directives of the powdercloud site: a module's API page and a command's help.

``.. api-module:: powdercloud.runs`` (in ``docs/api/powdercloud.runs.rst``) documents a module: its
docstring, a table of every name in its ``__all__``, and the full entry of each name whose home it
is.  A name's home is the page of the module that defines it, else of the nearest package above that
exports it (``powdercloud.runs.start``, defined in ``powdercloud.runs.session``), so each object is
documented once.  A reference to a powdercloud object under any name it is importable as
(``powdercloud.PhysicalParams``, ``powdercloud.runs.session.start``, or a bare name the docstring's
module imports) resolves to its home; one to an object that exists but has no page (a name outside
the package, a private module) is left as text.  Anything else is a broken reference and fails a
``-W`` build.

Markdown links to folders of the repository become text (``FolderLinks``).

``.. cli-help:: run`` is the help of ``powdercloud run`` as the command prints it, at a fixed width.

``figure_scraper`` shows the tutorials' figures (sphinx-gallery's ``image_scrapers``).
"""

from __future__ import annotations

import ast
import builtins
import functools
import importlib
import importlib.util
import inspect
import logging
import re
import sys
import typing
from pathlib import Path

from docutils import nodes
from docutils.parsers.rst import directives
from docutils.statemachine import StringList
from sphinx import addnodes
from sphinx.pycode import ModuleAnalyzer
from sphinx.transforms.post_transforms import SphinxPostTransform
from sphinx.util.docutils import SphinxDirective
from sphinx.util.nodes import get_node_source

API_DIR = "docs/api/"
HELP_WIDTH = 100


def api_pages(env) -> list[str]:
    """The modules with a page (the documents docs/api/<module>), packages before their modules."""
    return sorted(doc.removeprefix(API_DIR) for doc in env.found_docs if doc.startswith(API_DIR + "powdercloud"))


def _exports(module_name: str, name: str) -> bool:
    return name in getattr(importlib.import_module(module_name), "__all__", ())


def _attribute_doc(module_name: str, name: str) -> list[str]:
    analyzer = ModuleAnalyzer.for_module(module_name)
    analyzer.analyze()
    return analyzer.find_attr_docs().get(("", name), [])


def _first_paragraph(lines: list[str]) -> list[str]:
    lines = [line.strip() for line in lines]
    return lines[: lines.index("")] if "" in lines else lines


@functools.cache
def _assigned(module_name: str) -> frozenset[str]:
    """The names a module's own source assigns at its top level (not those it imports)."""
    tree = ast.parse(inspect.getsource(sys.modules[module_name]))
    targets = [
        t
        for node in tree.body
        if isinstance(node, (ast.Assign, ast.AnnAssign))
        for t in (node.targets if isinstance(node, ast.Assign) else [node.target])
    ]
    return frozenset(n.id for t in targets for n in ast.walk(t) if isinstance(n, ast.Name))


def _defining_module(obj: object, name: str, exporter: str) -> str:
    """The module whose source defines ``obj`` (for a value: the one that assigns it to ``name``)."""
    if inspect.isclass(obj) or inspect.isroutine(obj):
        return obj.__module__
    candidates = [
        m for m, mod in list(sys.modules.items()) if m.startswith("powdercloud") and getattr(mod, name, None) is obj and name in _assigned(m)
    ]
    return min(candidates, key=lambda m: (not _attribute_doc(m, name), -m.count(".")), default=exporter)


def home_of(obj: object, name: str, exporter: str, pages: list[str]) -> str | None:
    """The page that documents ``obj``, exported as ``name`` by ``exporter``; None if none does."""
    module = _defining_module(obj, name, exporter)
    while module:
        if module in pages and _exports(module, name):
            return module
        module = module.rpartition(".")[0]
    return next((p for p in pages if _exports(p, name) and getattr(sys.modules[p], name) is obj), None)


class ApiModule(SphinxDirective):
    """A module's page: its docstring, a table of ``__all__``, and the entries of the names at home here."""

    required_arguments = 1

    def run(self) -> list[nodes.Node]:
        module_name = self.arguments[0]
        module = importlib.import_module(module_name)
        pages = api_pages(self.env)
        rows, items, entries = [], [], []
        for name in module.__all__:
            obj = getattr(module, name)
            home = home_of(obj, name, module_name, pages)
            summary = " ".join(_first_paragraph(self._doc(home, name, obj)))
            rows += [f"   * - :py:obj:`~{home}.{name}`", f"     - {summary}"]
            where = f"docstring of {_defining_module(obj, name, home)}.{name}"  # the context of its references
            items += [(where, 0), (where, 0)]
            if home == module_name:
                entries += self._entry(module_name, name, obj) + [""]
        lines = [f".. automodule:: {module_name}", "   :no-members:", ""]
        if rows:
            lines += [".. list-table::", "   :class: api-summary", "   :widths: 30 70", ""]
        source = f"api-module {module_name}"
        content = StringList(lines, source=source)
        content.extend(StringList(rows, items=items))
        content.extend(StringList(["", *entries], source=source))
        node = nodes.section()
        node.document = self.state.document
        self.state.nested_parse(content, self.content_offset, node, match_titles=True)
        return node.children

    @staticmethod
    def _doc(home: str, name: str, obj: object) -> list[str]:
        if inspect.isclass(obj) or inspect.isroutine(obj):
            return (inspect.getdoc(obj) or "").splitlines()
        return _attribute_doc(_defining_module(obj, name, home), name)

    def _entry(self, module_name: str, name: str, obj: object) -> list[str]:
        if inspect.isclass(obj):
            kind = "autoexception" if issubclass(obj, BaseException) else "autoclass"
            return [f".. {kind}:: {module_name}.{name}", "   :members:", "   :show-inheritance:"]
        if inspect.isroutine(obj):
            return [f".. autofunction:: {module_name}.{name}"]
        doc = self._doc(module_name, name, obj)
        value = [f"   :value: {text}"] if len(text := repr(obj)) <= 60 else []
        return [f".. py:data:: {name}", f"   :module: {module_name}", *value, "", *(f"   {line}" for line in doc)]


class CliHelp(SphinxDirective):
    """The ``--help`` of ``powdercloud [COMMAND]`` as a literal block."""

    optional_arguments = 1
    option_spec = {"width": directives.positive_int}

    def run(self) -> list[nodes.Node]:
        from typer.testing import CliRunner

        from powdercloud.cli import app

        width = self.options.get("width", HELP_WIDTH)
        args = [*self.arguments, "--help"]
        result = CliRunner().invoke(
            app, args, prog_name="powdercloud", terminal_width=width, env={"COLUMNS": str(width), "NO_COLOR": "1", "TERM": "dumb"}
        )
        if result.exit_code != 0:
            raise self.error(f"powdercloud {' '.join(args)} exited with {result.exit_code}: {result.output}")
        return [nodes.literal_block(result.output, result.output, language="text")]


def _locate(dotted: str) -> tuple[str, str, str] | None:
    """(module, the name it has there, the attributes after it) of an importable dotted name, a
    field without a default included; for a module, (module, "", "")."""
    parts = dotted.split(".")
    if len(parts) == 1:
        return ("builtins", dotted, "") if hasattr(builtins, dotted) else None
    try:
        if importlib.util.find_spec(dotted) is not None:
            return dotted, "", ""
    except (ImportError, ValueError):
        pass
    for k in range(len(parts) - 1, 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:k]))
        except ImportError:
            continue
        for i, attr in enumerate(parts[k:], start=k):
            fields = getattr(obj, "__annotations__", {}) if inspect.isclass(obj) else {}
            if not hasattr(obj, attr) and not (attr in fields and i == len(parts) - 1):
                return None
            obj = getattr(obj, attr, None)
        return ".".join(parts[:k]), parts[k], "".join(f".{p}" for p in parts[k + 1 :])
    return None


def _docstring_module(node) -> str | None:
    """The module whose docstring holds ``node`` (autodoc names it in the node's source)."""
    try:
        match = re.search(r"docstring of ([\w.]+)", get_node_source(node))
    except ValueError:  # no source
        return None
    found = _locate(match.group(1)) if match else None
    return found[0] if found else None


def resolve_by_import(app, env, node, contnode):
    """The ``missing-reference`` handler: see the module docstring."""
    if node.get("refdomain") != "py":
        return None
    target = node["reftarget"].lstrip("~.")
    if not all(part.isidentifier() for part in target.split(".")):
        return None
    if target.startswith("types.") and hasattr(typing, target[6:]):
        return contnode  # Sphinx names typing.Annotated types.Annotated
    pages = api_pages(env)
    py = env.get_domain("py")
    module, cls = node.get("py:module"), node.get("py:class")
    contexts = (f"{module}.{cls}" if module and cls else None, module, _docstring_module(node), None)
    for context in dict.fromkeys(contexts):
        found = _locate(f"{context}.{target}" if context else target)
        if found is None:
            continue
        module_name, name, rest = found
        if not module_name.startswith("powdercloud") or name.startswith("_") or rest.startswith("._"):
            return contnode
        if not name:  # a module: its page, if it has one
            return py.resolve_xref(env, node["refdoc"], app.builder, "mod", module_name, node, contnode) or contnode
        home = home_of(getattr(sys.modules[module_name], name), name, module_name, pages)
        if home is None:
            return contnode
        tries = [(node["reftype"], f"{home}.{name}{rest}")] + ([("obj", f"{home}.{name}")] if rest else [])
        for reftype, dotted in tries:
            if (dotted, reftype) != (node["reftarget"], node["reftype"]):
                resolved = py.resolve_xref(env, node["refdoc"], app.builder, reftype, dotted, node, contnode)
                if resolved is not None:  # the object, or the class of an attribute without an entry
                    return resolved
    return None


class FolderLinks(SphinxPostTransform):
    """A Markdown link to a folder of the repository (``[examples/](examples/)``, useful on a code
    host) becomes its text here: a site has no page for it.  Runs before MyST resolves links, so a
    link to anything else that is not a page still fails the build."""

    default_priority = 8

    def run(self, **kwargs) -> None:
        folder = (Path(self.env.srcdir) / self.env.docname).parent
        for node in list(self.document.findall(addnodes.pending_xref)):
            target = node.get("reftarget", "")
            if node.get("reftype") == "myst" and "://" not in target and (folder / target).is_dir():
                node.replace_self(nodes.literal(target, node.astext()))


def figure_scraper(block, block_vars, gallery_conf) -> str:
    """sphinx-gallery's scraper of the Figures a tutorial's code block leaves in its variables:
    powdercloud draws on Agg canvases of its own, outside pyplot (which the matplotlib scraper reads)."""
    import matplotlib.pyplot as plt
    from matplotlib.figure import Figure
    from sphinx_gallery.scrapers import figure_rst

    paths = []
    for value in list(block_vars["example_globals"].values()):
        if not isinstance(value, Figure) or getattr(value, "_sphinx_gallery_shown", False):
            continue
        value._sphinx_gallery_shown = True
        manager = value.canvas.manager
        if manager is not None and plt.fignum_exists(manager.num):
            continue  # a pyplot figure: the matplotlib scraper, after this one, shows it
        path = next(block_vars["image_path_iterator"])
        value.savefig(path)
        paths.append(path)
    return figure_rst(paths, gallery_conf["src_dir"])


def readable_signature(app, what, name, obj, options, signature, return_annotation):
    """Dataclass and pydantic defaults made by a factory read ``...``, so the signature parses."""
    if signature and "<factory>" in signature:
        return signature.replace("<factory>", "..."), return_annotation
    return None


def skip_pydantic_config(app, what, name, obj, skip, options):
    """pydantic's ``model_config`` is machinery, not part of a configuration table."""
    return True if name == "model_config" else None


def quiet_root_logger(app) -> None:
    """accessible-pygments (furo's) gives the root logger an INFO handler when imported; back to
    WARNING, so that the tutorials' runs do not log every step into the build's output."""
    root = logging.getLogger()
    for handler in [root, *root.handlers]:
        handler.setLevel(logging.WARNING)


def setup(app):
    app.add_directive("api-module", ApiModule)
    app.add_directive("cli-help", CliHelp)
    app.add_post_transform(FolderLinks)
    app.connect("builder-inited", quiet_root_logger, priority=400)  # before sphinx-gallery runs the tutorials
    app.connect("missing-reference", resolve_by_import)
    app.connect("autodoc-process-signature", readable_signature)
    app.connect("autodoc-skip-member", skip_pydantic_config)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
