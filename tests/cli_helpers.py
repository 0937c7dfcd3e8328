"""Running the `freeswing` command as a user does, and the README's examples.

``freeswing(...)`` runs the command line's ``main`` in this process, with the
process's own file descriptors 1 and 2 captured, so what Drake's C++ code
writes there is seen as well as Python's ``print``; a test of the console
script itself (its start-up, signals, ``python -m``) passes ``process=True``
to run the installed script as a subprocess.
"""

import contextlib
import io
import os
import re
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

# The console script installed beside this interpreter (the venv may not be on PATH).
FREESWING = str(Path(sys.executable).with_name("freeswing"))


@dataclass
class Result:
    code: int
    out: str
    err: str


def freeswing(*args, timeout: float = 600, cwd=None, process: bool = False) -> Result:
    argv = [str(a) for a in args]
    if process:
        done = subprocess.run(
            [FREESWING, *argv], capture_output=True, text=True, timeout=timeout, cwd=cwd
        )
        return Result(done.returncode, done.stdout, done.stderr)
    return _in_process(argv, cwd)


@contextlib.contextmanager
def _captured_fd(fd: int):
    """Everything written to file descriptor ``fd`` while inside, as text at exit."""
    sink = tempfile.TemporaryFile()
    saved = os.dup(fd)
    os.dup2(sink.fileno(), fd)
    text = io.StringIO()
    try:
        yield text
    finally:
        os.dup2(saved, fd)
        os.close(saved)
        sink.seek(0)
        text.write(sink.read().decode("utf-8", "replace"))
        sink.close()


def _in_process(argv, cwd) -> Result:
    from freeswing.scenarios.cli import main

    here = os.getcwd()
    out_text, err_text = io.StringIO(), io.StringIO()
    for stream in (sys.stdout, sys.stderr):
        stream.flush()
    with _captured_fd(1) as fd_out, _captured_fd(2) as fd_err:
        try:
            if cwd is not None:
                os.chdir(cwd)
            with contextlib.redirect_stdout(out_text), contextlib.redirect_stderr(err_text):
                try:
                    code = main(argv)
                except SystemExit as exit:  # argparse: --help, --version, a usage error
                    code = exit.code if isinstance(exit.code, int) else 1
        finally:
            os.chdir(here)
    return Result(
        code, fd_out.getvalue() + out_text.getvalue(), fd_err.getvalue() + err_text.getvalue()
    )


def assert_one_sentence(result: Result, needle: str, code: int = 2):
    """A refusal: the exit code, one line on stderr naming the value, no traceback."""
    assert result.code == code, (result.code, result.err)
    lines = result.err.strip().splitlines()
    assert len(lines) == 1, result.err
    assert lines[0].startswith("freeswing: error: "), lines[0]
    assert needle in lines[0], (needle, lines[0])
    assert "Traceback" not in result.err


def run_python_block(
    text: str, folder: Path, *, timeout: float = 300
) -> subprocess.CompletedProcess:
    """Runs the first ```python block of ``text`` (a README section) as a script in ``folder``."""

    code = re.search(r"```python\n(.*?)```", text, re.S).group(1)
    script = Path(folder) / "example.py"
    script.write_text(code)
    return subprocess.run(
        [sys.executable, str(script)], capture_output=True, text=True, timeout=timeout, cwd=folder
    )
