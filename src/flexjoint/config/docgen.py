"""Generate the field reference of docs/scenario.md from the pydantic models: every TOML field of a scenario
with its type, default, allowed range and description, and each model's own parameter sheet (its docstring).

    python -m flexjoint.config.docgen            rewrite the generated part of docs/scenario.md
    python -m flexjoint.config.docgen --check    exit 1 if it is out of date
    python -m flexjoint.config.docgen --stdout   print the generated part (works without the repository)

The page is docs/scenario.md of the repository around the current folder (or ``--page PATH``).

Only the text between the BEGIN/END markers is generated; the recipes around it are written by hand.
"""

from __future__ import annotations

import inspect
import sys
import types
import typing
from pathlib import Path

from pydantic import BaseModel
from pydantic_core import PydanticUndefined

BEGIN = "<!-- BEGIN GENERATED: python -m flexjoint.config.docgen (do not edit by hand) -->"
END = "<!-- END GENERATED -->"


def _strip(t):
    while typing.get_origin(t) is typing.Annotated:
        t = typing.get_args(t)[0]
    return t


def _members(t) -> list:
    t = _strip(t)
    if typing.get_origin(t) in (typing.Union, getattr(types, "UnionType", typing.Union)):
        return [_strip(a) for a in typing.get_args(t) if a is not type(None)]
    return [t]


def _type_name(t) -> str:
    t = _strip(t)
    o = typing.get_origin(t)
    if o in (list, typing.List):
        return f"list of {_type_name(typing.get_args(t)[0])}"
    if o is typing.Literal:
        return " \\| ".join(repr(a) for a in typing.get_args(t))
    if o in (typing.Union, getattr(types, "UnionType", typing.Union)):
        args = [a for a in typing.get_args(t) if a is not type(None)]
        opt = len(args) < len(typing.get_args(t))
        return " or ".join(_type_name(a) for a in args) + (" (optional)" if opt else "")
    if isinstance(t, type) and issubclass(t, BaseModel):
        return f"table ({t.__name__})"
    return getattr(t, "__name__", str(t))


def _range(f) -> str:
    parts = []
    for m in f.metadata:
        for attr, sym in (("gt", ">"), ("ge", ">="), ("lt", "<"), ("le", "<=")):
            v = getattr(m, attr, None)
            if v is not None:
                parts.append(f"{sym} {v:g}" if isinstance(v, (int, float)) else f"{sym} {v}")
    return ", ".join(parts)


def _default(f) -> str:
    if f.default is not PydanticUndefined:
        return "required" if f.default is Ellipsis else repr(f.default)
    if f.default_factory is not None:
        try:
            v = f.default_factory()
        except TypeError:
            return "(computed)"
        return f"{type(v).__name__}()" if isinstance(v, BaseModel) else repr(
            [x.__class__.__name__ + "()" if isinstance(x, BaseModel) else x for x in v] if isinstance(v, list) else v)
    return "required"


def _models(root) -> list:
    """(TOML path, model) pairs, depth first, each model once per path."""
    out = []

    def walk(model, path):
        out.append((path, model))
        for name, f in model.model_fields.items():
            for m in _members(f.annotation):
                o = typing.get_origin(m)
                if o in (list, typing.List):
                    for e in _members(typing.get_args(m)[0]):
                        if isinstance(e, type) and issubclass(e, BaseModel):
                            tag = e.model_fields.get("type")
                            sub = f"{path}.{name}[]" + (f" (type = {tag.default!r})" if tag is not None and
                                                        tag.default is not None else "")
                            walk(e, sub.lstrip("."))
                elif isinstance(m, type) and issubclass(m, BaseModel):
                    walk(m, f"{path}.{name}".lstrip("."))

    walk(root, "")
    return out


def render() -> str:
    from .scenario import Scenario

    lines = [BEGIN, "", "## Field reference", "",
             "Generated from the pydantic models of `flexjoint.config`. `[]` marks a list with one entry per joint "
             "(an array of tables in TOML: `[[controllers]]`); unknown fields, NaN and Inf are refused everywhere. "
             "Ranges are those the models check; some fields have further checks (named in each model's sheet).", ""]
    for path, model in _models(Scenario):
        title = path or "scenario (top level)"
        lines += [f"### `{title}` — {model.__name__}", "", "| field | type | default | allowed | description |",
                  "|---|---|---|---|---|"]
        for name, f in model.model_fields.items():
            desc = (f.description or "").replace("|", "\\|")
            lines.append(f"| `{name}` | {_type_name(f.annotation)} | `{_default(f)}` | {_range(f)} | {desc} |")
        doc = inspect.cleandoc(model.__doc__ or "")
        if doc:
            lines += ["", "```text", *doc.splitlines(), "```"]
        lines.append("")
    lines.append(END)
    return "\n".join(lines) + "\n"


def page_path(start: Path | None = None) -> Path:
    """docs/scenario.md to update: in the current folder (or ``start``) or one above it holding ``docs/``, else
    in the source tree this module is part of (a ``make dev`` or editable install). Raises FileNotFoundError,
    with what to do, when there is none (an installed package has no docs/)."""
    here = Path(start or Path.cwd()).resolve()
    cands = [d / "docs" / "scenario.md" for d in (here, *here.parents)]
    cands.append(Path(__file__).resolve().parents[3] / "docs" / "scenario.md")
    for c in cands:
        if c.is_file() and BEGIN in c.read_text(encoding="utf-8"):
            return c
    raise FileNotFoundError(f"no docs/scenario.md with the generated section in {here} or above it, nor in a source "
                            "tree next to this package: run the command in the repository's folder, give --page "
                            "PATH, or --stdout to print the reference")


def update(text: str) -> str:
    """``text`` (the page) with its generated part replaced by :func:`render`."""
    a, b = text.index(BEGIN), text.index(END) + len(END) + 1
    return text[:a] + render() + text[b:]


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    usage = "usage: python -m flexjoint.config.docgen [--check] [--page PATH] [--stdout]"
    page = None
    if "--page" in argv:
        i = argv.index("--page")
        if i + 1 >= len(argv):
            print(f"{usage}\ndocgen: error: --page needs a path", file=sys.stderr)
            return 2
        page = argv.pop(i + 1)
        argv.pop(i)
    if "-h" in argv or "--help" in argv:
        print(f"{usage}\n\n{__doc__}")
        return 0
    unknown = [a for a in argv if a not in ("--check", "--stdout")]
    if unknown:
        print(f"{usage}\ndocgen: error: unknown argument(s) {' '.join(unknown)}", file=sys.stderr)
        return 2
    args = types.SimpleNamespace(check="--check" in argv, stdout="--stdout" in argv, page=page)
    if args.stdout:
        sys.stdout.write(render())
        return 0
    try:
        p = Path(args.page) if args.page else page_path()
        text = p.read_text(encoding="utf-8")
        new = update(text)
    except (OSError, ValueError) as e:  # missing page, or a page without the markers (str.index: ValueError)
        why = e if isinstance(e, FileNotFoundError) and not args.page else \
            f"{args.page or p}: {getattr(e, 'strerror', None) or 'has no generated section (BEGIN/END markers)'}"
        print(f"docgen: error: {why}", file=sys.stderr)
        return 2
    if args.check:
        if new != text:
            print(f"{p} is out of date: run python -m flexjoint.config.docgen", file=sys.stderr)
            return 1
        return 0
    if new != text:
        from .._atomic import atomic_write_text

        atomic_write_text(p, new)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
