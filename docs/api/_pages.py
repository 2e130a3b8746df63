"""The API reference pages, generated from the live ``__all__`` lists, and the check that keeps them so.

``python docs/api/_pages.py`` rewrites ``docs/api/rotjax.md`` and ``docs/api/models.md`` from
``rotjax.__all__`` and ``rotjax.models.__all__``. The same file is a MkDocs hook (``hooks:`` in
mkdocs.yml): before every build it fails if a page is not what this script would write (a public name
missing from the reference, or a stale one) or if a public object has no docstring of its own, so that
``mkdocs build --strict`` in CI catches both.
"""

from __future__ import annotations

import inspect
import pathlib
import sys

HERE = pathlib.Path(__file__).resolve().parent
ROOT = HERE.parent.parent

# one page per namespace: (file, module name, title, introduction, sections). The names are grouped
# into sections by the private module that defines them (rotjax/_linearization/... -> "Linearisations
# ..."), in this order; a module not listed gets a section of its own at the end, so nothing is lost.
PAGES = (
    ("rotjax.md", "rotjax", "API reference: `rotjax`",
     "Everything in `rotjax.__all__` (the models are on [their own page](models.md)), by topic and "
     "alphabetically within a topic. `import rotjax as rj`.",
     {"_core": "Models and mechanics", "models": "Models and mechanics",
      "_equilibria": "Relative equilibria",
      "_linearization": "Linearisations, spectra and Campbell diagrams",
      "_continuation": "Continuation", "_simulation": "Simulation", "_design": "Design",
      "_sweeps": "Sweeps", "_accuracy": "Accuracy: convergence and model choice"}),
    ("models.md", "rotjax.models", "API reference: `rotjax.models`",
     "Everything in `rotjax.models.__all__`: the model zoo. Every model is an "
     "[`rj.AbstractModel`][rotjax.AbstractModel]; its fields are its parameters.",
     {"hub": "The hub", "beam": "Beams with two or three fields", "inextensible": "The inextensible beam",
      "rod": "The rod and the shear beam", "string": "The rotating string",
      "pendulum": "Pendulums and the bead on a hoop", "chain": "Chains of rigid links",
      "disc": "Discs with a spring-mass", "rigid_body": "A rigid body with a spring-mass",
      "_continuum": "Warnings"}),
)


def _module(name: str):
    if sys.path[:1] != [str(ROOT)]:  # this checkout's rotjax, not another one that is installed
        sys.path.insert(0, str(ROOT))
    import importlib

    return importlib.import_module(name)


def _names(module) -> list[str]:
    """The documented names of ``module``: its ``__all__`` minus submodules (they have their own page)."""
    return sorted((n for n in module.__all__ if not inspect.ismodule(getattr(module, n))), key=str.lower)


def _package():
    import griffe

    _module("rotjax")
    return griffe.load("rotjax", search_paths=[str(ROOT)], resolve_aliases=True)


def _node(package, module_name: str, name: str):
    node = package if module_name == "rotjax" else package[module_name.removeprefix("rotjax.")]
    obj = node[name]
    return obj.final_target if obj.is_alias else obj


def render(module_name: str, title: str, intro: str, sections: dict, package=None) -> str:
    """The page: the names of ``module_name.__all__`` in sections named after their defining module."""
    package = package or _package()
    depth = module_name.count(".") + 1  # rotjax._linearization._x.f -> "_linearization"
    groups: dict[str, list[str]] = {}
    for n in _names(_module(module_name)):
        key = _node(package, module_name, n).path.split(".")[depth]
        groups.setdefault(sections.get(key, key.strip("_").replace("_", " ").capitalize()), []).append(n)
    order = list(dict.fromkeys(sections.values()))
    lines = [f"# {title}", "", intro, ""]
    for section in sorted(groups, key=lambda t: (order.index(t) if t in order else len(order), t)):
        lines += [f"## {section}", ""]
        for n in groups[section]:
            lines += [f"::: {module_name}.{n}", ""]
    return "\n".join(lines)


# Public methods that have no docstring yet (their docstrings are being written); skipped by the
# check below, listed so that nothing else can go missing meanwhile. Remove names as they get one.
PENDING: set[str] = set()  # names allowed, for now, to have no docstring (none)


def missing_docstrings() -> list[str]:
    """Public objects that mkdocstrings would show without a docstring (or hide, for methods): every
    name of the pages, and every public method or property of their classes that does not override a
    documented method of a base class. Read with griffe, as mkdocstrings reads them."""
    package = _package()
    out = []
    for _, module_name, _, _, _ in PAGES:
        for n in _names(_module(module_name)):
            obj = _node(package, module_name, n)
            path = f"{module_name}.{n}"
            if not (obj.docstring and obj.docstring.value.strip()):
                out.append(path)
            if not obj.is_class:
                continue
            bases = obj.mro()
            for k, member in obj.members.items():
                if k.startswith("_") or member.is_alias or not member.is_function or member.docstring:
                    continue
                if any(k in b.members and b.members[k].docstring for b in bases):
                    continue  # an override: its base's docstring documents it
                out.append(f"{path}.{k}")
    return out


def problems() -> list[str]:
    out = []
    package = _package()
    for fname, module_name, title, intro, sections in PAGES:
        path = HERE / fname
        want = render(module_name, title, intro, sections, package)
        have = path.read_text() if path.exists() else ""
        if have != want:
            out.append(f"docs/api/{fname} is not generated from {module_name}.__all__: "
                       f"run `python docs/api/_pages.py`")
    out += [f"{p} has no docstring" for p in missing_docstrings() if p not in PENDING]
    return out


# Modules whose docstrings explain a method the public docstrings point to ("see the module docstring"):
# rendered, docstring only, on a page generated at build time ("How it works").
INTERNALS = (
    ("Mechanics by automatic differentiation", "rotjax._core._mechanics"),
    ("The shared mechanics of the beams", "rotjax.models._continuum"),
    ("The inextensible beam", "rotjax.models.inextensible"),
    ("What to linearise about", "rotjax._linearization._targets"),
    ("Campbell diagrams about a fixed point", "rotjax._linearization._polynomial"),
    ("The linearised operators", "rotjax._linearization._operators"),
    ("The series in omega", "rotjax._linearization._series"),
    ("Spectra of the quadratic pencil", "rotjax._linearization._spectrum"),
    ("Spectrum routes and structure tests", "rotjax._linearization._routes"),
    ("Mode tracking", "rotjax._linearization._tracking"),
    ("Host linear algebra on one BLAS thread", "rotjax._core._host"),
    ("Compile options of rotjax's programs", "rotjax._core._compile"),
    ("Runtime checks as data in rotjax's own programs", "rotjax._core._deferred"),
    ("Locality (Theorem 4.1)", "rotjax._linearization._locality"),
    ("Continuation", "rotjax._continuation._continuation"),
    ("Continuation test functions", "rotjax._continuation._detectors"),
    ("The vector field of a simulation", "rotjax._simulation._field"),
    ("Critical speeds", "rotjax._design._critical"),
    ("The constrained optimiser", "rotjax._design._optimize"),
    ("Richardson estimates", "rotjax._accuracy._richardson"),
    ("Truncated linearisations as models", "rotjax._accuracy._series_model"),
)


def internals_page() -> str:
    lines = ["# How it works", "",
             "The methods behind the public functions, from the docstrings of the private modules that "
             "implement them (the public docstrings link here). These modules are not part of the API.", ""]
    for title, module in INTERNALS:
        lines += [f"## {title}", "", f"::: {module}", "    options:", "      members: false",
                  "      show_root_heading: false", ""]
    return "\n".join(lines)


def results_page() -> str:
    """The table of every solver outcome, from the live ``rj.RESULTS`` (made at build time, never stale)."""
    RESULTS = _module("rotjax").RESULTS
    lines = ["# Solver outcomes: `rj.RESULTS`", "",
             "Every solver returns its outcome in `.result`, one of these items (data inside `jit` and `vmap`; "
             "with `throw=True` an unsuccessful one raises [`rj.RotjaxError`][rotjax.RotjaxError] carrying its "
             "message). Compare with `result == rj.RESULTS.name`; `rj.RESULTS[result]` is the message. "
             "The first ones are optimistix's and diffrax's. This page is generated from `rj.RESULTS` "
             "when the site is built.", "",
             "| name | message |", "|---|---|"]
    for name, item in RESULTS._name_to_item.items():
        msg = " ".join(str(RESULTS[item]).split()).replace("|", "\\|") or "(the successful outcome)"
        lines.append(f"| `{name}` | {msg} |")
    return "\n".join(lines) + "\n"


def on_files(files, config, **kwargs):  # MkDocs hook: the generated outcomes page
    from mkdocs.structure.files import File

    files.append(File.generated(config, "api/results.md", content=results_page()))
    files.append(File.generated(config, "api/internals.md", content=internals_page()))
    return files


def on_pre_build(config, **kwargs):  # MkDocs hook
    from mkdocs.exceptions import PluginError

    found = problems()
    if found:
        raise PluginError("API reference: " + "; ".join(found))


if __name__ == "__main__":
    for fname, module_name, title, intro, sections in PAGES:
        (HERE / fname).write_text(render(module_name, title, intro, sections))
    for p in problems():
        print(p)
