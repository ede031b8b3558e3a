"""What the prose says exists: every repository file a document or a comment names is there, every number it
quotes for a named C constant is the constant's value in the headers, and every numbered section it cites is there.

Read: README.md and docs/*.md (whole), the comments and docstrings of src/**/*.py, the comments of csrc/**/*.{c,h}.
Found by regular expressions, so the checks know no file by name:

* paths under a top folder of the repository (``csrc/engine/fj_step.c``, ``docs/model.md``, ``tests/c/``, ...),
  package-relative paths of a layer (``config/presets.py``, ``core/build.py``, ``engine/fj_step.c``) and bare C file
  names of the project (``fj_step.c``, ``fjc_sme.h``); placeholders (``fjc_<name>.h``, ``*.py``) are passed over and
  ``fjc_sme.{c,h}`` stands for both files;
* ``NAME = 8`` or ``NAME is 8`` for a constant NAME of the C headers (an integer ``#define`` or an enum member);
* ``model.md §8`` (and ``§2-5``, ``§4 "Title"``): the page has that numbered section (with that title).

The last tests show that each check fails on a deliberately wrong text.
"""

from __future__ import annotations

import ast
import io
import re
import subprocess
import tokenize
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
TOP = ("csrc", "src", "docs", "tests", "examples", "bench", "embedded")
#: package-relative paths: layer folder -> where the layer lives
LAYER_DIRS = {**{d: "src/flexjoint" for d in ("config", "core", "sim", "analysis", "sweep", "studies", "cli")},
              **{d: "csrc" for d in ("base", "ctrl", "dyn", "plant", "sense", "task", "engine", "include")}}
FILE_EXT = ("py", "c", "h", "md", "toml", "cpp", "json", "npz", "bin", "txt", "ld")

#: Findings in csrc/ (the C sources are the lead's; the C file names are changing there): cleared after the merge.
#: Each entry is (file, the text quoted) with what is wrong.
ALLOWED_IN_CSRC: set = set()
#: files the build writes (not in the repository): the drive table CMake collects from csrc/engine/drives/; and the
#: files of the add-a-drive example of docs/developing.md (tests/test_add_drive.py writes them into a copy)
GENERATED = {"fj_drive_table.c", "csrc/ctrl/fjc_ptau.h", "csrc/ctrl/fjc_ptau.c", "csrc/engine/drives/fj_drive_ptau.c",
             "tests/test_drive_ptau.py", "fjc_ptau.h", "fjc_ptau.c", "fj_drive_ptau.c"}


def tracked() -> list:
    out = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True, check=True).stdout
    return [p for p in out.splitlines() if (ROOT / p).exists()]


FILES = tracked()
BASENAMES = {}
for _p in FILES:
    BASENAMES.setdefault(Path(_p).name, []).append(_p)


# ---------------------------------------------------------------------------------------------- the texts
def python_prose(path: Path) -> str:
    """The comments and docstrings of a Python file, one per line (what a reader takes as prose)."""
    src = path.read_text()
    parts = []
    for tok in tokenize.generate_tokens(io.StringIO(src).readline):
        if tok.type == tokenize.COMMENT:
            parts.append(tok.string)
    for node in ast.walk(ast.parse(src)):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
            doc = ast.get_docstring(node, clean=False)
            if doc:
                parts.append(doc)
    return "\n".join(parts)


def c_prose(path: Path) -> str:
    """The comments of a C source or header."""
    src = path.read_text()
    return "\n".join(m.group(0) for m in re.finditer(r"/\*.*?\*/|//[^\n]*", src, flags=re.S))


def texts(root: Path = ROOT) -> dict:
    """Relative file name -> the prose to check."""
    out = {}
    for rel in [p for p in FILES if p == "README.md" or re.fullmatch(r"docs/[^/]+\.md", p)]:
        out[rel] = (root / rel).read_text()
    for rel in FILES:
        if rel.startswith("src/") and rel.endswith(".py"):
            out[rel] = python_prose(root / rel)
        elif rel.startswith("csrc/") and rel.endswith((".c", ".h")):
            out[rel] = c_prose(root / rel)
    return out


# ---------------------------------------------------------------------------------------------- (i) file names
_TOKEN = re.compile(r"(?<![\w./-])((?:%s)/[\w./-]*)" % "|".join(TOP + tuple(LAYER_DIRS)))
_BARE = re.compile(r"(?<![\w./<>-])(fjc?_\w+\.[ch])(?![\w<{])")


def _expand(token: str, after: str) -> list:
    """The path(s) a token stands for: ``x.{c,h}`` gives both; a placeholder (``<``, ``*``, ``{`` of a template,
    ``$``) gives none."""
    if after.startswith("{"):
        m = re.match(r"\{([\w,]+)\}", after)
        return [token + e for e in m.group(1).split(",")] if m and token.endswith(".") else []
    if after[:1] in ("<", "*", "$", "[") or token.endswith(("_", "-")):
        return []
    return [token.rstrip(".,:;")]


def _exists(rel: str) -> bool:
    p = ROOT / rel
    return p.is_dir() if rel.endswith("/") else p.exists()


def missing_files(text: str) -> list:
    """The repository paths ``text`` names that do not exist (package-relative ones resolved in their layer)."""
    bad = []
    for m in _TOKEN.finditer(text):
        token, after = m.group(1), text[m.end():m.end() + 20]
        for rel in _expand(token, after):
            first = rel.split("/", 1)[0]
            has_ext = re.search(r"\.(%s)$" % "|".join(FILE_EXT), rel)
            if first in LAYER_DIRS:
                if not has_ext:  # "config/" or "core/build" alone: a folder, or prose ("sim/analysis layers")
                    continue
                cands = [f"{LAYER_DIRS[first]}/{rel}", rel] + ([f"csrc/{rel}"] if first == "include" else [])
                if first == "include":
                    cands.append(f"src/flexjoint/{rel}")
                if not any(_exists(c) for c in cands):
                    bad.append(rel)
            elif not _exists(rel) and rel not in GENERATED:
                bad.append(rel)
    for m in _BARE.finditer(text):
        name = m.group(1)
        if name not in BASENAMES and name not in GENERATED:
            bad.append(name)
    return bad


# ---------------------------------------------------------------------------------------------- (ii) numbers
def c_constants(root: Path = ROOT) -> dict:
    """Every integer ``#define`` and enum member of the headers under csrc/: name -> value."""
    consts = {}
    for h in sorted((root / "csrc").rglob("*.h")):
        src = re.sub(r"/\*.*?\*/|//[^\n]*", " ", h.read_text(), flags=re.S)
        for m in re.finditer(r"^\s*#\s*define\s+(\w+)\s+\(?(-?\d+)\)?\s*$", src, flags=re.M):
            consts[m.group(1)] = int(m.group(2))
        for body in re.findall(r"\benum\b[^{;]*\{(.*?)\}", src, flags=re.S):
            value = -1
            for item in body.split(","):
                item = item.strip()
                if not item:
                    continue
                m = re.fullmatch(r"(\w+)\s*(?:=\s*(.+))?", item, flags=re.S)
                if not m:
                    continue
                if m.group(2) is not None:
                    expr = m.group(2).strip()
                    try:
                        value = int(expr, 0)
                    except ValueError:
                        value = consts.get(expr, value + 1)
                else:
                    value += 1
                consts[m.group(1)] = value
    return consts


CONSTANTS = c_constants()
#: ``NAME = 8``, ``NAME is 8``, ``NAME (8)``; and ``8 (NAME)``
_QUOTE = re.compile(r"\b(FJC?_[A-Z0-9_]+)`?\s*(?:=|==|is|\()\s*(-?\d+)(?![\w.])")
_QUOTE_BEFORE = re.compile(r"(?<![\w.])(-?\d+)\s*\(`?(FJC?_[A-Z0-9_]+)`?\)")


def wrong_numbers(text: str, consts: dict = CONSTANTS) -> list:
    """``(name, quoted, actual)`` for every number ``text`` quotes for a known C constant that is not its value."""
    quotes = [(m.start(), m.group(1), int(m.group(2))) for m in _QUOTE.finditer(text)]
    quotes += [(m.start(), m.group(2), int(m.group(1))) for m in _QUOTE_BEFORE.finditer(text)]
    return [(name, v, consts[name]) for _, name, v in sorted(quotes) if name in consts and consts[name] != v]


# ---------------------------------------------------------------------------------------------- (iii) sections
_SECTION = re.compile(r"\b(\w+)\.md`?\s*§\s*(\d+)(?:\s*-\s*(\d+))?(?:\s*\"([^\"]+)\")?")


def sections(page: Path) -> dict:
    """Number -> title of the numbered sections (``## 3. Title``) of a page."""
    if not page.is_file():
        return {}
    return {int(m.group(1)): m.group(2).strip() for m in re.finditer(r"^##\s+(\d+)\.\s+(.*)$", page.read_text(),
                                                                      flags=re.M)}


def wrong_sections(text: str, docs: Path = ROOT / "docs") -> list:
    """The ``page.md §N`` references of ``text`` whose page has no section N (or, with a title in quotes after
    it, whose section N has another title)."""
    bad = []
    for m in _SECTION.finditer(text):
        page, first, last, title = m.group(1), int(m.group(2)), m.group(3), m.group(4)
        have = sections(docs / f"{page}.md")
        if not (docs / f"{page}.md").is_file():
            continue  # a missing page is the file check's finding
        for n in range(first, int(last or first) + 1):
            if n not in have:
                bad.append(f"{page}.md §{n}")
        if title and first in have and title.lower() not in have[first].lower():
            bad.append(f"{page}.md §{first} \"{title}\" (the section is \"{have[first]}\")")
    return bad


# ---------------------------------------------------------------------------------------------- the checks
def _findings(check) -> dict:
    found = {}
    for rel, text in texts().items():
        for f in check(text):
            if rel.startswith("csrc/") and (rel, str(f)) in ALLOWED_IN_CSRC:
                continue
            found.setdefault(rel, []).append(f)
    return found


def test_the_texts_are_read():
    t = texts()
    assert "README.md" in t and "docs/developing.md" in t and "src/flexjoint/core/build.py" in t
    assert "csrc/include/fj.h" in t and "fj_model_init" in t["csrc/include/fj.h"]
    assert CONSTANTS["FJ_MAX_JOINTS"] > 0 and CONSTANTS["FJ_NREC"] > 30 and CONSTANTS["FJ_OK"] == 0


def test_every_file_named_exists():
    found = _findings(missing_files)
    assert found == {}, "files named but not in the repository:\n" + "\n".join(
        f"  {rel}: {', '.join(sorted(set(v)))}" for rel, v in sorted(found.items()))


def test_every_number_quoted_for_a_c_constant_is_its_value():
    found = _findings(wrong_numbers)
    assert found == {}, "numbers quoted for C constants that have another value:\n" + "\n".join(
        f"  {rel}: " + ", ".join(f"{n} = {q} (the header says {a})" for n, q, a in v) for rel, v in sorted(found.items()))


def test_every_numbered_section_cited_exists():
    found = _findings(wrong_sections)
    assert found == {}, "sections cited that the page does not have:\n" + "\n".join(
        f"  {rel}: {'; '.join(v)}" for rel, v in sorted(found.items()))


def test_the_csrc_allow_list_holds_only_what_is_still_found():
    """An entry the lead has fixed must leave the list (it would hide a new finding of the same text)."""
    t = texts()
    for rel, quoted in ALLOWED_IN_CSRC:
        found = missing_files(t[rel]) + wrong_numbers(t[rel]) + wrong_sections(t[rel])
        assert rel in t and quoted in map(str, found), (rel, quoted)


# ---------------------------------------------------------------------------------------------- they can fail
def test_a_wrong_quote_fails(tmp_path):
    n = CONSTANTS["FJ_MAX_JOINTS"]
    doc = tmp_path / "wrong.md"
    doc.write_text(f"Up to `FJ_MAX_JOINTS` = {n + 1} joints (FJ_NREC is {CONSTANTS['FJ_NREC']}; at most 3 (FJ_NREC),"
                   f" FJ_MAX_JOINTS ({n}) rows), see\n"
                   "`csrc/engine/fj_nothing.c`, docs/no_such_page.md, core/missing.py and fjc_nothing.h;\n"
                   "but fjc_<name>.h, `csrc/ctrl/fjc_sme.{c,h}`, docs/model.md and config/presets.py are fine.\n")
    text = doc.read_text()
    assert wrong_numbers(text) == [("FJ_MAX_JOINTS", n + 1, n), ("FJ_NREC", 3, CONSTANTS["FJ_NREC"])]
    assert sorted(missing_files(text)) == ["core/missing.py", "csrc/engine/fj_nothing.c", "docs/no_such_page.md",
                                           "fjc_nothing.h"]


def test_a_wrong_section_fails(tmp_path):
    (tmp_path / "page.md").write_text("# Page\n\n## 1. Rigid arm\n\ntext\n\n## 2. Elastic joint\n")
    text = ('see page.md §1 "Rigid arm", `page.md` §1-2, docs/page.md §3, page.md §2 "PMSM" and other.md §9')
    assert wrong_sections(text, tmp_path) == ["page.md §3", 'page.md §2 "PMSM" (the section is "Elastic joint")']


def test_a_wrong_quote_in_a_python_comment_or_a_c_comment_is_found(tmp_path):
    py = tmp_path / "m.py"
    py.write_text('"""See docs/gone.md."""\n\nx = "docs/strings_are_code.md"  # FJ_NREC = 3\n')
    assert missing_files(python_prose(py)) == ["docs/gone.md"]  # the string literal is code, not prose
    assert wrong_numbers(python_prose(py)) == [("FJ_NREC", 3, CONSTANTS["FJ_NREC"])]
    c = tmp_path / "m.c"
    c.write_text('/* tests/none.py */\nconst char *s = "docs/in_a_string.md"; // FJ_MAX_JOINTS is 1\n')
    assert missing_files(c_prose(c)) == ["tests/none.py"]
    assert wrong_numbers(c_prose(c)) == [("FJ_MAX_JOINTS", 1, CONSTANTS["FJ_MAX_JOINTS"])]


@pytest.mark.parametrize("header, name, value", [
    ("#define FJ_X 7\n", "FJ_X", 7),
    ("typedef enum { FJ_A = 0, FJ_B, FJ_C = 5, FJ_D } fj_e;\n", "FJ_D", 6),
    ("typedef enum {\n  FJ_P, /* first */\n  FJ_Q  // second\n} fj_f;\n", "FJ_Q", 1),
])
def test_the_constants_are_read_from_defines_and_enums(tmp_path, header, name, value):
    (tmp_path / "csrc").mkdir()
    (tmp_path / "csrc" / "x.h").write_text(header)
    assert c_constants(tmp_path)[name] == value
