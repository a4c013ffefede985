"""MkDocs hooks of dropkit's documentation site (``mkdocs.yml``: ``hooks:``).

Two jobs, both dropkit choices that keep ``mkdocs build --strict`` independent of which pages and
modules exist at build time:

- *optional pages*: nav entries whose file is listed under ``extra.optional_pages`` are dropped
  when the file is absent (pages written on other branches); any other missing page stays an
  error;
- *home page*: ``index.md`` is the repository's ``README.md`` (links into ``docs/`` rewritten), so
  the two never drift apart;
- *API reference*: one generated page per package of ``src/dropkit`` found on disk, sub-packages
  (``dropkit.dsp.metrics``) included and listed under their parent, and one for ``dropkit``
  itself, generated at build time so a package or name added or removed never leaves it stale.
  A package's page shows its public names only — what it exports
  (:func:`dropkit._api.exported`), each documented where it is defined — after the package
  docstring; the top-level page adds the modules an extension is written against
  (:data:`EXTENSION_MODULES`); a sub-package of registry entries (``dsp.metrics``,
  ``sim.layers``, ``report.sections``) lists every entry module.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

from mkdocs.structure.files import File, Files

#: nav order of the reference ("" = the top-level modules of dropkit); packages found on disk
#: and not listed here follow, sorted
PACKAGE_ORDER = ("", "io", "store", "dsp", "sim", "plot", "report")
#: packages left out: the CLI is documented by the user guide (its modules are typer commands)
SKIPPED_PACKAGES = frozenset({"cli"})
REFERENCE_DIR = "reference"
#: modules documented whole on the top-level page: the types and registries extensions use
EXTENSION_MODULES = ("dropkit.errors", "dropkit.plugins", "dropkit.layer_spec",
                     "dropkit.viscoelastic")


def _src(config: Any) -> Path:
    return Path(config["config_file_path"]).parent / "src" / "dropkit"


def _packages(src: Path) -> list[str]:
    """The documented packages in nav order (``""``: dropkit's own top-level modules)."""
    found = {p.parent.name for p in src.glob("*/__init__.py")} - SKIPPED_PACKAGES
    return [p for p in PACKAGE_ORDER if not p or p in found] + sorted(found - set(PACKAGE_ORDER))


def _folder(src: Path, package: str) -> Path:
    return src.joinpath(*package.split(".")) if package else src


def _subpackages(src: Path, package: str) -> list[str]:
    """Dotted names (below ``dropkit``) of the public sub-packages of ``package``, at any
    depth, each after its parent (``"dsp"`` → ``["dsp.metrics"]``)."""
    names = []
    for init in sorted(_folder(src, package).glob("*/__init__.py")):
        if not init.parent.name.startswith("_"):
            name = f"{package}.{init.parent.name}"
            names += [name, *_subpackages(src, name)]
    return names


def _modules(src: Path, package: str) -> list[str]:
    """Dotted names of the public modules of ``package`` (``""``: dropkit's own modules;
    ``"dsp.metrics"``: a sub-package's)."""
    names = []
    if package:
        names.append(f"dropkit.{package}")
    for path in sorted(_folder(src, package).glob("*.py")):
        if path.name.startswith("_"):
            continue
        names.append(".".join(p for p in ("dropkit", package, path.stem) if p))
    return names


def _owners(src: Path) -> dict[str, str]:
    """Dotted path of every exported name → the page that documents it: the package it is
    defined in when that package exports it, else the first page (in nav order) that does, so
    each name is documented once in the whole reference."""
    if str(src.parent) not in sys.path:
        sys.path.insert(0, str(src.parent))
    from dropkit._api import exported, reference_path

    owners: dict[str, str] = {}
    for package in _packages(src):
        for obj in exported(_title(package)).values():
            path = reference_path(obj)
            home = package and obj.__module__.startswith(f"dropkit.{package}")
            if path not in owners or home:
                owners[path] = package
    return owners


def _public_blocks(package: str, owners: dict[str, str]) -> list[str]:
    """The mkdocstrings blocks of a top-level package's page (``""``: dropkit's own): the
    package docstring, then the exported names this page documents (:func:`_owners`); the
    top-level page ends with :data:`EXTENSION_MODULES`."""
    blocks = [f"::: {_title(package)}\n    options:\n      members: false"]
    blocks += [_name_block(path) for path, page in owners.items() if page == package
               and not any(path.startswith(m + ".") for m in EXTENSION_MODULES)]
    return blocks if package else blocks + [f"::: {m}" for m in EXTENSION_MODULES]


def _name_block(path: str) -> str:
    """One exported name's block. A name defined in a private module (``dropkit.io._spec``) is
    headed by its name alone (``ReaderSpec``, on the page of the package it is imported from),
    not by that module's path; its anchor stays the path where it is defined."""
    module = path.rpartition(".")[0]
    if not any(part.startswith("_") for part in module.split(".")):
        return f"::: {path}"
    return f"::: {path}\n    options:\n      show_root_full_path: false"


def _package_block(package: str, owners: dict[str, str]) -> str:
    """A sub-package's own block: its docstring and the exported names its ``__init__``
    defines, less those a package page documents already (:func:`_owners`)."""
    from dropkit._api import exported, reference_path

    module = f"dropkit.{package}"
    names = [name for name, obj in exported(module).items()
             if obj.__module__ == module and reference_path(obj) not in owners]
    members = f"[{', '.join(sorted(names))}]" if names else "false"
    return f"::: {module}\n    options:\n      members: {members}"


def _blocks(src: Path, package: str, owners: dict[str, str]) -> list[str]:
    """The ``:::`` blocks of ``package``'s page: public names of a top-level package; for a
    sub-package of registry entries its own block and every entry module."""
    if "." in package:
        return [_package_block(package, owners),
                *(f"::: {name}" for name in _modules(src, package)[1:])]
    return _public_blocks(package, owners)


def _pages(src: Path) -> list[str]:
    """Every package with a reference page, in nav order: each top-level package, then its
    sub-packages."""
    return [name for p in _packages(src) for name in (p, *(_subpackages(src, p) if p else ()))]


def _title(package: str) -> str:
    return f"dropkit.{package}" if package else "dropkit"


def _page_uri(package: str) -> str:
    return f"{REFERENCE_DIR}/{package or 'dropkit'}.md"


def _filter_nav(items: list[Any], docs_dir: Path, optional: set[str]) -> list[Any]:
    """``items`` without the optional pages whose file is absent (recursively)."""
    kept: list[Any] = []
    for item in items:
        if isinstance(item, dict):
            ((title, value),) = item.items()
            if isinstance(value, list):
                sub = _filter_nav(value, docs_dir, optional)
                if sub:
                    kept.append({title: sub})
                continue
            item_path = value
        else:
            item_path = item
        absent = isinstance(item_path, str) and not (docs_dir / item_path).is_file()
        if absent and item_path in optional:
            continue
        kept.append(item)
    return kept


def on_config(config: Any) -> Any:
    docs_dir = Path(config["docs_dir"])
    optional = set(config["extra"].get("optional_pages", []))
    nav = _filter_nav(list(config["nav"] or []), docs_dir, optional)
    src = _src(config)
    reference = []
    for p in _packages(src):
        subs = _subpackages(src, p) if p else []
        page = {_title(p): _page_uri(p)}
        reference.append({_title(p): [page, *({_title(q): _page_uri(q)} for q in subs)]}
                         if subs else page)
    nav.append({"API reference": reference})
    config["nav"] = nav
    return config


def _home_page(config: Any) -> str:
    """README.md with its links into ``docs/`` made relative to the site root."""
    readme = (Path(config["config_file_path"]).parent / "README.md").read_text(encoding="utf-8")
    return readme.replace("](docs/", "](")


def on_files(files: Files, config: Any) -> Files:
    files.append(File.generated(config, "index.md", content=_home_page(config)))
    src = _src(config)
    owners = _owners(src)
    for package in _pages(src):
        title = _title(package)
        blocks = "\n\n".join(_blocks(src, package, owners))
        what = ("every entry module of the registry" if "." in package
                else "the public names the package exports")
        intro = f"# {title}\n\nGenerated from the docstrings (numpydoc) of {what}.\n\n"
        files.append(File.generated(config, _page_uri(package), content=intro + blocks + "\n"))
    return files
