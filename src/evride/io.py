"""Atomic file output.

Results are written to a temporary file in the destination folder and moved into
place with :func:`os.replace`, so an interrupted run never leaves a half-written file.
Files get the mode an ordinary ``open()`` would give them (``0o666`` less the umask), not
the ``0o600`` of :func:`tempfile.mkstemp`.

A run killed hard (SIGKILL, power loss) can leave its hidden staging folder
``.<name>.evride-stage-<host>-<pid>-<random>`` behind; :func:`remove_stale_stages` (called
by :func:`staged_dir`) removes those of dead processes on this host.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import re
import secrets
import shutil
import socket
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

__all__ = ["atomic_write_bytes", "atomic_write_json", "atomic_write_text", "dumps_json",
           "json_safe", "remove_stale_stages", "safe_name", "staged_dir"]

_STAGE_TAG = "evride-stage"
# mkdtemp appends 8 characters of this alphabet (tempfile._RandomNameSequence)
_STAGE_RE = re.compile(
    rf"^\..*\.{_STAGE_TAG}-(?P<host>[0-9a-f]{{8}})-(?P<pid>[0-9]+)-[a-z0-9_]{{8}}$"
)


# "Older than this process": stages last modified before this module was imported (early in
# a run). The wall clock, as file times use; psutil's start time is derived from the boot
# time in whole seconds and can lie up to a second early.
_PROCESS_START = time.time()


_HEAD_RE = re.compile(r"\[:([^\]]*)\]")
_UNSAFE_RE = re.compile(r"[^A-Za-z0-9._+-]+")


def safe_name(name: str) -> str:
    """``name`` as a portable file-name part: no brackets, colons, spaces or separators.

    A cycle head ``udds[:300s]`` becomes ``udds-head300s``; every other run of characters
    outside ``A-Za-z0-9._+-`` becomes one ``-`` (leading/trailing ``-`` and dots dropped).

    Examples
    --------
    >>> safe_name("udds[:300s]")
    'udds-head300s'
    >>> safe_name("my cycle: v2/b")
    'my-cycle-v2-b'
    """
    text = _HEAD_RE.sub(lambda m: f"-head{m.group(1)}", str(name))
    text = _UNSAFE_RE.sub("-", text).strip("-.")
    return text or "unnamed"


def _host_tag() -> str:
    return hashlib.sha1(socket.gethostname().encode("utf-8", "replace")).hexdigest()[:8]


def _pid_alive(pid: int) -> bool:
    if pid <= 0:
        return True  # never a real owner; keep the folder
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OverflowError, OSError):
        return True  # exists (another user's) or cannot tell: keep
    return True


def remove_stale_stages(out_dir: str | os.PathLike[str]) -> list[Path]:
    """Remove staging folders left in ``out_dir``'s parent by killed runs; return them.

    Only folders whose name matches the staging pattern exactly, that were made on this
    host by a process that no longer exists and that are older than the current process
    are removed. Staging folders of live processes or other hosts are kept.
    """
    parent = Path(out_dir).parent
    removed: list[Path] = []
    try:
        entries = list(os.scandir(parent))
    except OSError:
        return removed
    host = _host_tag()
    for entry in entries:
        m = _STAGE_RE.match(entry.name)
        if m is None or m.group("host") != host:
            continue
        try:
            if not entry.is_dir(follow_symlinks=False):
                continue
            if entry.stat(follow_symlinks=False).st_mtime >= _PROCESS_START:
                continue
        except OSError:
            continue
        pid = int(m.group("pid"))
        if pid == os.getpid() or _pid_alive(pid):
            continue
        shutil.rmtree(entry.path, ignore_errors=True)
        if not os.path.lexists(entry.path):
            removed.append(Path(entry.path))
    return removed


def _create_tmp(path: Path) -> tuple[int, Path]:
    """Open a new hidden temporary file next to ``path``, mode ``0o666`` less the umask."""
    flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_NOFOLLOW", 0)
    flags |= getattr(os, "O_CLOEXEC", 0) | getattr(os, "O_BINARY", 0)
    for _ in range(100):
        tmp = path.parent / f".{path.name}.{secrets.token_hex(4)}.tmp"
        try:
            # the kernel applies the umask (and default ACLs) to 0o666, as open() does;
            # no need to read the process-wide umask, which os.umask cannot do thread-safely
            return os.open(tmp, flags, 0o666), tmp
        except FileExistsError:
            continue
    raise FileExistsError(f"no free temporary file name next to {path}")


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically (temporary file + rename)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = _create_tmp(path)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise
    return path


def atomic_write_text(path: str | os.PathLike[str], text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    return atomic_write_bytes(path, text.encode("utf-8"))


def atomic_write_json(path: str | os.PathLike[str], obj: Any) -> Path:
    """Write ``obj`` as indented JSON to ``path`` atomically (non-finite floats as ``null``)."""
    return atomic_write_text(path, dumps_json(obj) + "\n")


def json_safe(obj: Any) -> Any:
    """``obj`` with plain JSON types only; every non-finite float (NaN, ±inf) becomes None.

    The one sanitiser of every JSON evride writes (files, ``--json`` on stdout): JSON has no
    NaN or Infinity (Python's ``json`` would write the non-standard tokens ``NaN`` and
    ``Infinity``, which strict readers reject), so a missing or undefined number is ``null``.
    Mappings become dicts (keys as given), tuples, lists and numpy arrays become lists, numpy
    scalars Python numbers, paths strings. Anything else is returned as is (``json`` then
    raises on what it cannot write).

    Examples
    --------
    >>> json_safe({"a": float("nan"), "b": [1.0, float("inf")], "c": (2, "x")})
    {'a': None, 'b': [1.0, None], 'c': [2, 'x']}
    """
    import math
    from collections.abc import Mapping

    import numpy as np

    if isinstance(obj, float):  # also np.float64 (a float subclass)
        return float(obj) if math.isfinite(obj) else None
    if obj is None or isinstance(obj, (str, int)):
        return obj
    if isinstance(obj, Mapping):
        return {k: json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_safe(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return [json_safe(v) for v in obj.tolist()] if obj.ndim else json_safe(obj.item())
    if isinstance(obj, np.generic):
        return json_safe(obj.item())
    if isinstance(obj, Path):
        return str(obj)
    return obj


def dumps_json(obj: Any, *, indent: int | None = 2) -> str:
    """JSON text of :func:`json_safe` ``(obj)``, written with ``allow_nan=False``.

    A non-finite float that ever slipped past the sanitiser fails loudly (``ValueError``)
    instead of producing a file a strict JSON reader cannot read.
    """
    return json.dumps(json_safe(obj), indent=indent, sort_keys=False, allow_nan=False,
                      default=_json_default)


def _json_default(obj: Any) -> Any:
    import numpy as np

    if isinstance(obj, (np.generic, np.ndarray, Path)):
        return json_safe(obj)
    raise TypeError(f"object of type {type(obj).__name__} is not JSON serialisable")


@contextlib.contextmanager
def staged_dir(out_dir: str | os.PathLike[str]) -> Iterator[Path]:
    """Stage the files of one output folder and move them into place on success.

    Files are written into a hidden temporary folder next to ``out_dir``; when the
    ``with`` block ends without an exception each file is moved into ``out_dir`` with
    :func:`os.replace` (atomic per file). On an exception the staging folder is removed
    and ``out_dir`` is left as it was. Staging folders of killed earlier runs in the same
    parent are removed first (:func:`remove_stale_stages`).
    """
    out = Path(out_dir)
    out.parent.mkdir(parents=True, exist_ok=True)
    remove_stale_stages(out)
    prefix = f".{out.name}.{_STAGE_TAG}-{_host_tag()}-{os.getpid()}-"
    stage = Path(tempfile.mkdtemp(prefix=prefix, dir=out.parent))
    try:
        yield stage
        out.mkdir(parents=True, exist_ok=True)
        for src in sorted(stage.rglob("*")):
            if src.is_file():
                dst = out / src.relative_to(stage)
                dst.parent.mkdir(parents=True, exist_ok=True)
                os.replace(src, dst)
    finally:
        shutil.rmtree(stage, ignore_errors=True)
