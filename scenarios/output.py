"""Output folders that hold one complete run: checked first, replaced whole at the end.

``OutputFolder(path, command)`` checks the folder before any work: its parent
must be (or become) a writable folder, and an existing folder must be empty
or hold an earlier freeswing run of its kind (its summary.json names the command
that wrote it; ``kind_of``): so a run never deletes a user's files, a run never
replaces a sweep's rows or a collection of folders (``reproduce``'s), and a sweep
never a run's. ``write(files)`` writes every
file into a fresh hidden sibling folder, then swaps it in for the old one:
with Linux's renameat2(RENAME_EXCHANGE) the swap is one atomic step, so a kill
at any instant leaves the old complete set or the new one; elsewhere two
renames, the window between them recovered by the next run. Hidden siblings a
killed run left behind are removed when the next run checks the folder.
"""

from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
import glob
import io
import json
import os
import re
import shutil
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Literal

from freeswing.signals import deferred
from freeswing.systems.arguments import check_arguments, shown
from freeswing.systems.dynamics import FreeswingError

MARKER_KEY = "freeswing_command"
# The longest --out folder name: file systems stop at 255 bytes, and the hidden staging
# sibling a write makes (".NAME.XXXXXXXX.new") adds 15.
MAX_NAME_BYTES = 200
_RENAME_EXCHANGE = 2
_AT_FDCWD = -100
# The kinds of output folder: one run's files (run, track, failure, regions, and each of
# reproduce's figure folders), a sweep's table (sweep, and reproduce's study folders), and
# a folder of such folders (reproduce's --out). What a folder of each kind holds, and
# what each kind is, as a refusal names them.
KINDS = {
    "run": "a run's output",
    "sweep": "a sweep's output",
    "collection": "a collection of output folders",
}
_KIND_NAMES = {"run": "a run", "sweep": "a sweep", "collection": "a collection"}
SWEEP_COMMAND = "sweep"


def _alive(pid: int) -> bool:
    """Whether process ``pid`` exists (this one included)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OverflowError):
        return True
    return True


def _renameat2():
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        function = libc.renameat2
    except (OSError, AttributeError):
        return None
    function.argtypes = [
        ctypes.c_int,
        ctypes.c_char_p,
        ctypes.c_int,
        ctypes.c_char_p,
        ctypes.c_uint,
    ]
    function.restype = ctypes.c_int
    return function


def _exchange(a: Path, b: Path) -> bool:
    """Atomically swaps two existing paths; False when the system cannot."""
    function = _renameat2()
    if function is None:
        return False
    result = function(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE)
    if result == 0:
        return True
    errno = ctypes.get_errno()
    if errno in (22, 38, 95):  # EINVAL, ENOSYS, EOPNOTSUPP: not supported here
        return False
    raise OSError(errno, os.strerror(errno), str(b))


def out_path(path: str | os.PathLike) -> Path:
    """``--out`` as a Path; refuses an empty one (``Path("")`` is the folder a command
    runs in, which no command writes into), in the words of every command."""
    if not str(path).strip():
        raise FreeswingError(f"--out must name a folder, got {str(path)!r}")
    return Path(path)


def _check_file_name(who: str, name: str) -> None:
    """``name`` is one plain file name inside the folder (the folders hold no subfolders):
    not empty, no path separator, not '.' or '..', no NUL, at most MAX_NAME_BYTES bytes."""
    if (
        not name
        or name in (".", "..")
        or "/" in name
        or (os.altsep and os.altsep in name)
        or "\x00" in name
    ):
        raise FreeswingError(
            f"{who} must be one plain file name inside the folder (not empty, no '/', not '.' "
            f"or '..', no NUL), got {shown(name)}"
        )
    size = len(os.fsencode(name))
    if size > MAX_NAME_BYTES:
        raise FreeswingError(
            f"{who} must be a file name of at most {MAX_NAME_BYTES} bytes, got {size}: "
            f"{shown(name, 60)}"
        )


def _followed(out: Path) -> Path:
    """``out``, or the folder its symbolic link points to (the swap replaces folders, and a
    link swapped for a folder would leave the link behind as a hidden sibling)."""
    if not out.is_symlink():
        return out
    try:
        target = out.resolve(strict=True)
    except (OSError, RuntimeError):  # dangling, or a loop
        raise FreeswingError(
            f"--out {str(out)!r} is a symbolic link to {os.readlink(out)!r}, which does not "
            "lead to a folder"
        ) from None
    if not target.is_dir():
        raise FreeswingError(f"--out {str(out)!r} is a symbolic link to a file, not a folder")
    return target


class OutputFolder:
    """The folder one command's run is written to, whole or not at all.

    Args:
        path: the folder.
        command: the command writing it (recorded in summary.json as
            ``freeswing_command``).
        kind: what the folder will hold (KINDS): ``run``, ``sweep`` or
            ``collection``; by default ``sweep`` for the sweep command, ``run``
            for any other. An existing folder of another kind is refused.

    Raises:
        FreeswingError: when the folder cannot hold the run (a file, not
            writable, a folder of someone else's files, or of another kind).
    """

    def __init__(
        self,
        path: str | os.PathLike,
        command: str,
        kind: Literal["run", "sweep", "collection"] | None = None,
    ):
        out_path(path)
        if "\x00" in os.fsdecode(path):
            raise FreeswingError(f"--out must be a path without NUL characters, got {str(path)!r}")
        name = os.fsencode(Path(path).name)
        if len(name) > MAX_NAME_BYTES:  # its hidden staging sibling adds ~15 bytes
            raise FreeswingError(
                f"--out's folder name is {len(name)} bytes long, more than {MAX_NAME_BYTES} (a "
                "file system's names stop at 255 bytes)"
            )
        self.path = _followed(Path(path))
        self.command = command
        self.kind = kind or (SWEEP_COMMAND if command == SWEEP_COMMAND else "run")
        self._check()

    def _siblings(self):
        parent = self.path.parent
        if not parent.is_dir():
            return []
        # Only the names this class makes (.NAME.<pid>.<mkdtemp's>.new, .NAME.<pid>.old), of
        # a process that is gone (a run writing beside this one keeps its own), and an old
        # set only if it is a freeswing run: a user's own .NAME.keep stays.
        ours = re.compile(rf"\.{re.escape(self.path.name)}\.([0-9]+)\.(?:[a-z0-9_]+\.new|old)")
        found = []
        for p in parent.iterdir():
            match = ours.fullmatch(p.name)
            if not (match and p.is_dir()) or _alive(int(match.group(1))):
                continue
            if p.name.endswith(".new") or self._is_freeswing_run(p) or not any(p.iterdir()):
                found.append(p)
        return found

    def _check(self):
        out = self.path
        text = str(out)
        try:
            here = Path.cwd().resolve()
        except OSError:  # the folder the command runs in was deleted: --out is elsewhere
            here = None
        if here is not None and (out.resolve() == here or out.resolve() in here.parents):
            # The folder is replaced whole by a rename, which the folder a process runs in
            # (or one above it) cannot take.
            raise FreeswingError(
                f"--out {text!r} is the folder this command runs in (or holds it); name a "
                "folder inside it, e.g. --out ./run"
            )
        for parent in [out, *out.parents]:
            if parent.exists():
                if not parent.is_dir():
                    raise FreeswingError(f"--out {text!r}: {str(parent)!r} is a file, not a folder")
                break
        existing = parent
        if not os.access(existing, os.W_OK | os.X_OK):
            raise FreeswingError(f"--out {text!r}: the folder {str(existing)!r} is not writable")
        # A run killed between the two renames of the fallback swap left the old
        # set in a hidden sibling: put it back. Then drop stale staging folders.
        siblings = self._siblings()
        if not out.exists():
            old = [p for p in siblings if p.name.endswith(".old")]
            if old:
                old[0].rename(out)
                siblings.remove(old[0])
        for stale in siblings:
            shutil.rmtree(stale, ignore_errors=True)
        if out.is_dir():
            entries = [p.name for p in out.iterdir()]
            if entries and not self._is_freeswing_run(out):
                raise FreeswingError(
                    f"--out {text!r} holds files that are not a freeswing run "
                    f"({', '.join(sorted(entries)[:3])}{', ...' if len(entries) > 3 else ''}); "
                    "give an empty or new folder"
                )
            held = self.kind_of(out) if entries else None
            if held is not None and held != self.kind:
                would = "write its folders into" if self.kind == "collection" else "replace"
                raise FreeswingError(
                    f"--out {text!r} holds {KINDS[held]}, not {_KIND_NAMES[self.kind]}: "
                    f"{self._written_by(out)} wrote it, and `freeswing {self.command}` would "
                    f"{would} it; give an empty or new folder"
                )
        # The real test (/proc, a read-only mount, quotas), after every refusal (a folder
        # refused is left as it was): make a folder where the command's first one will be,
        # beside a run's folder (its staging) or inside a collection (its folders').
        if out.is_dir():
            existing = out if self.kind == "collection" else out.parent
        try:
            os.rmdir(tempfile.mkdtemp(prefix=".freeswing-probe.", dir=existing))
        except OSError as error:
            raise FreeswingError(
                f"--out {text!r}: cannot create a folder in {str(existing)!r} "
                f"({error.strerror or error})"
            ) from None

    @staticmethod
    def _written_by(folder: Path) -> str:
        """Which command wrote ``folder`` (its summary.json's marker), as text."""
        try:
            summary = json.loads((folder / "summary.json").read_text())
            return f"`freeswing {summary[MARKER_KEY]}`"
        except (OSError, ValueError, TypeError, KeyError):  # an interrupted collection
            return "a freeswing command"

    @staticmethod
    def kind_of(folder: str | os.PathLike) -> Literal["run", "sweep", "collection"] | None:
        """The kind (KINDS) of what a freeswing command wrote into ``folder``; None when it
        holds nothing, or nothing a freeswing command wrote.

        A folder with subfolders is a collection (a run's and a sweep's folders hold
        files only); else one whose summary.json names the sweep command is a sweep's,
        and any other marked one a run's.
        """
        folder = Path(folder)
        if not folder.is_dir() or not OutputFolder._is_freeswing_run(folder):
            return None
        if any(entry.is_dir() for entry in folder.iterdir()):
            return "collection"
        try:
            summary = json.loads((folder / "summary.json").read_text())
        except (OSError, ValueError):
            return None
        return "sweep" if summary.get(MARKER_KEY) == SWEEP_COMMAND else "run"

    @staticmethod
    def _is_freeswing_run(folder: Path) -> bool:
        """A folder a freeswing command wrote: its summary.json says so, or (a
        collection such as reproduce's, interrupted before its index) every entry
        is a folder a freeswing command wrote."""
        try:
            summary = json.loads((folder / "summary.json").read_text())
        except (OSError, ValueError):
            entries = list(folder.iterdir())
            return bool(entries) and all(
                e.is_dir() and OutputFolder._is_freeswing_run(e) for e in entries
            )
        return isinstance(summary, dict) and MARKER_KEY in summary

    def write_file(self, name: str, content: bytes) -> Path:
        """Writes (or replaces) one file in the folder in one rename; the rest stays.

        For a folder of folders (``reproduce``'s), whose index is written last.
        """
        _check_file_name("OutputFolder.write_file(): name", name)
        self.path.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{name}.", dir=self.path)
        try:
            with os.fdopen(fd, "wb") as stream:
                stream.write(content)
            os.chmod(tmp, 0o644)
            os.replace(tmp, self.path / name)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
        return self.path / name

    def write(self, files: dict[str, Callable[[io.BufferedWriter], None] | bytes]) -> Path:
        """Writes ``files`` (name -> bytes or writer) as the folder's whole content."""
        for name in files:  # all of them before anything is written
            _check_file_name("OutputFolder.write(): each name in files", name)
        out = self.path
        out.parent.mkdir(parents=True, exist_ok=True)
        with deferred():  # a staging folder is made and known, or not made
            staging = Path(
                tempfile.mkdtemp(
                    prefix=f".{out.name}.{os.getpid()}.", suffix=".new", dir=out.parent
                )
            )
        try:
            umask = os.umask(0)
            os.umask(umask)
            os.chmod(staging, 0o777 & ~umask)
            for name, content in files.items():
                with open(staging / name, "wb") as stream:
                    if isinstance(content, bytes):
                        stream.write(content)
                    else:
                        content(stream)
            if not out.exists():
                os.rename(staging, out)
                return out
            if _exchange(staging, out):
                shutil.rmtree(staging)  # now the old set
                return out
            old = out.parent / f".{out.name}.{os.getpid()}.old"
            os.rename(out, old)
            os.rename(staging, out)
            shutil.rmtree(old, ignore_errors=True)
            return out
        except OSError as error:  # name the folder asked for, not the hidden staging one
            with deferred():
                shutil.rmtree(staging, ignore_errors=True)
            raise OSError(error.errno, error.strerror or str(error), str(out)) from None
        except BaseException:
            with deferred():  # removed whole, even by an interrupt's clean-up
                shutil.rmtree(staging, ignore_errors=True)
            raise


def remove_own_staging(out) -> None:
    """This process's hidden staging folders (".NAME.<pid>.*.new") beside ``out`` and, for
    a collection, inside it: what an interrupt that landed in a write's own clean-up
    can leave behind."""
    if not isinstance(out, str | os.PathLike) or not str(out).strip():
        return
    path = Path(out)
    pid = os.getpid()
    with contextlib.suppress(OSError):
        places = [(path.parent, f".{glob.escape(path.name)}.{pid}.*.new")]
        if path.is_dir():
            places.append((path, f".*.{pid}.*.new"))
        for folder, pattern in places:
            for leftover in folder.glob(pattern):
                shutil.rmtree(leftover, ignore_errors=True)


check_arguments(globals())
