"""Running the `freeswing` command as a user does: a subprocess of the console script."""

import re
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

# The console script installed beside this interpreter (the venv may not be on PATH).
FREESWING = str(Path(sys.executable).with_name("freeswing"))


@dataclass
class Result:
    code: int
    out: str
    err: str


def freeswing(*args, timeout: float = 600, cwd=None, input_text=None) -> Result:
    result = subprocess.run(
        [FREESWING, *map(str, args)],
        capture_output=True,
        text=True,
        timeout=timeout,
        cwd=cwd,
        input=input_text,
    )
    return Result(result.returncode, result.stdout, result.stderr)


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
