"""Atomic file output: every file flexjoint writes goes to a temporary name in the target directory and is renamed
into place only when complete, so a crash, an error or Ctrl-C never leaves a half-written file behind."""

from __future__ import annotations

import contextlib
import errno
import os
import re
import shutil
import stat
import tempfile
from pathlib import Path
from typing import Iterator


def _umask() -> int:
    """The process umask, read without changing it where /proc allows (os.umask(0) would briefly affect files
    other threads create)."""
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except OSError:
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _not_a_regular_file(path: Path) -> str | None:
    """Why ``path`` must not be replaced by a written file (a symbolic link, a device node, a FIFO, a socket, a
    folder), or None when it is missing or a regular file. The link itself is examined (lstat), not its target."""
    try:
        st = os.lstat(path)
    except FileNotFoundError:
        return None
    except OSError:
        return None  # not reachable: the write reports it
    mode = st.st_mode
    if stat.S_ISREG(mode):
        return None
    if stat.S_ISLNK(mode):
        return f"is a symbolic link (to {os.readlink(path)!r}); give the path of a regular file (the link is not followed " \
               "or replaced)"
    kind = ("a folder" if stat.S_ISDIR(mode) else "a character device" if stat.S_ISCHR(mode) else
            "a block device" if stat.S_ISBLK(mode) else "a FIFO (named pipe)" if stat.S_ISFIFO(mode) else
            "a socket" if stat.S_ISSOCK(mode) else "not a regular file")
    return f"is {kind}, not a regular file; give the path of a regular file (new or to be replaced)"


def check_replaceable(path, what: str = "output") -> Path:
    """Raise FlexjointError when ``path`` exists and is not a regular file: writing it would replace a symbolic
    link, a device node (``/dev/null``), a FIFO or a socket with a regular file. Returns the path."""
    from .errors import FlexjointError

    why = _not_a_regular_file(Path(path))
    if why:
        raise FlexjointError(f"{what} {path}: {why}")
    return Path(path)


@contextlib.contextmanager
def atomic_path(path, prefix: str | None = None) -> Iterator[str]:
    """Yield a temporary path next to ``path``; on normal exit it is given the usual file mode (0666 & ~umask, not
    mkstemp's 0600) and renamed onto ``path``; on any exception it is removed and the exception propagates. A
    ``path`` that exists and is not a regular file (a symbolic link, a device, a FIFO, a socket) is refused before
    anything is written (FlexjointError): the rename would replace it."""
    path = Path(path)
    check_replaceable(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    # the writer's pid in the name: clean_stale() removes the files of processes that no longer exist
    fd, tmp = tempfile.mkstemp(prefix=f"{prefix or f'.{path.name}.'}{os.getpid()}-", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        yield tmp
        os.chmod(tmp, 0o666 & ~_umask())
        check_replaceable(path)  # made a link, a FIFO, ... while the file was written
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def atomic_write_text(path, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically; returns the path."""
    with atomic_path(path) as tmp:
        Path(tmp).write_text(text, encoding="utf-8")
    return Path(path)


# ---------------------------------------------------------------------------------------------- destinations
_STALE = re.compile(r"^\..*?[.-](\d+)-[^/]*\.tmp$")


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OSError):
        return True
    return True


def clean_stale(folder) -> int:
    """Remove the temporary files and folders (``.<name>.<pid>-*.tmp``) that processes which no longer exist left
    in ``folder`` (killed while writing); returns how many. A missing folder has none."""
    n = 0
    try:
        entries = list(os.scandir(folder))
    except OSError:
        return 0
    for e in entries:
        m = _STALE.match(e.name)
        if not m or int(m.group(1)) == os.getpid() or _alive(int(m.group(1))):
            continue
        try:
            if e.is_dir(follow_symlinks=False):
                shutil.rmtree(e.path)
            else:
                os.unlink(e.path)
            n += 1
        except OSError:
            pass
    return n


def check_destination(path, kind: str = "folder", what: str = "--out") -> Path:
    """Fail before anything is computed or created when ``path`` cannot receive the output: ``kind`` 'folder' (it
    must be a folder or not exist yet) or 'file' (it must not be a folder). The nearest existing ancestor must be a
    folder in which a file can be created (a read-only file system or a missing permission is found here, not
    after a long run). Creates nothing. Raises FlexjointError naming the path and the reason."""
    from .errors import FlexjointError

    p = Path(path)
    if kind == "folder" and p.exists() and not p.is_dir():
        raise FlexjointError(f"{what} {p}: exists and is not a folder; give a folder (it is created if missing)")
    if kind == "file" and p.is_dir():
        raise FlexjointError(f"{what} {p}: is a folder; give a file name such as {p / 'run.nc'}")
    if kind == "file":
        check_replaceable(p, what)
    if os.path.islink(p) and not p.exists():
        raise FlexjointError(f"{what} {p}: is a symbolic link to {os.readlink(p)!r}, which does not exist; give an "
                             "existing folder or a new path")
    probe = p if kind == "folder" else p.parent
    anc = probe
    while not anc.exists():
        if anc.parent == anc:
            break
        anc = anc.parent
    if not anc.is_dir():
        raise FlexjointError(f"{what} {p}: cannot be created, {anc} is a file, not a folder")
    try:
        fd, t = tempfile.mkstemp(prefix=f".flexjoint-probe.{os.getpid()}-", suffix=".tmp", dir=anc)
        os.close(fd)
        os.unlink(t)
    except OSError as e:
        reason = {errno.EROFS: "the file system is read-only", errno.EACCES: "permission denied",
                  errno.EPERM: "permission denied", errno.ENOSPC: "no space left on the device"}.get(
                      e.errno, e.strerror or str(e))
        raise FlexjointError(f"{what} {p}: cannot write in {anc}: {reason} (errno {e.errno})") from None
    return p


def os_error_message(e: OSError) -> str:
    """A one-line message for an OSError met while writing output (full disk, read-only folder, ...)."""
    hint = {errno.ENOSPC: "no space left on the device: free some space and run again",
            errno.EROFS: "the file system is read-only: choose another output folder",
            errno.EACCES: "permission denied: choose another output folder",
            errno.EDQUOT: "disk quota exceeded"}.get(e.errno, e.strerror or str(e))
    where = f" ({e.filename})" if getattr(e, "filename", None) else ""
    return f"cannot write the output{where}: {hint} (errno {e.errno}); files already complete were kept, " \
           "nothing half-written was left behind"
