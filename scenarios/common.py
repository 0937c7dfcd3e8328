"""What the commands share: the parser, the errors as exit codes, arm and output options.

Each command module (run, track, regions, failure, sweep, reproduce) has
COMMAND, HELP, ``add_arguments(parser)`` and ``run(args) -> exit code``;
``freeswing.scenarios.cli`` gathers them under one ``freeswing`` command, and
``script_main`` runs one of them as a plain script (``python scenarios/track.py``).
"""

from __future__ import annotations

import argparse
import contextlib
import functools
import inspect
import os
import signal
import sys
import types
import typing
import warnings
from collections.abc import Callable, Sequence
from typing import Literal

from freeswing.diagrams.arm import CASES, TABLES, ArmParameters, preset
from freeswing.scenarios.output import remove_own_staging
from freeswing.signals import Terminated, ended_by
from freeswing.systems.arguments import Range, check_arguments, check_number, is_number, shown
from freeswing.systems.dynamics import FreeswingError

# The keywords of argparse.ArgumentParser in this Python (3.14 adds color and
# suggest_on_error, which its subparsers pass on).
_PARSER_KEYWORDS = frozenset(inspect.signature(argparse.ArgumentParser.__init__).parameters)


class Parser(argparse.ArgumentParser):
    """argparse, with its errors as one sentence (not a usage block before it).

    Its keywords are argparse.ArgumentParser's (those of this Python's argparse beyond
    these, such as 3.14's ``color``, as ``newer``); a bad one is one FreeswingError
    sentence, not argparse's exception."""

    def __init__(
        self,
        prog: str | None = None,
        usage: str | None = None,
        description: str | None = None,
        epilog: str | None = None,
        parents: Sequence[argparse.ArgumentParser] = (),
        formatter_class: type[argparse.HelpFormatter] = argparse.HelpFormatter,
        prefix_chars: str = "-",
        fromfile_prefix_chars: str | None = None,
        argument_default: typing.Any = None,
        conflict_handler: Literal["error", "resolve"] = "error",
        add_help: bool = True,
        allow_abbrev: bool = True,
        exit_on_error: bool = True,
        **newer: bool,
    ):
        if not (
            isinstance(formatter_class, type)
            and issubclass(formatter_class, argparse.HelpFormatter)
        ):
            raise FreeswingError(
                "Parser(): formatter_class must be argparse.HelpFormatter or a subclass of it, "
                f"got {shown(formatter_class)}"
            )
        if not prefix_chars or prefix_chars.isspace():
            raise FreeswingError(
                f"Parser(): prefix_chars must be one or more characters (such as '-'), got "
                f"{prefix_chars!r}"
            )
        unknown = sorted(set(newer) - _PARSER_KEYWORDS)
        if unknown:
            raise FreeswingError(
                f"Parser(): got an unexpected keyword argument {unknown[0]!r} (argparse's "
                "ArgumentParser has none of that name)"
            )
        super().__init__(
            prog=prog,
            usage=usage,
            description=description,
            epilog=epilog,
            parents=list(parents),
            formatter_class=formatter_class,
            prefix_chars=prefix_chars,
            fromfile_prefix_chars=fromfile_prefix_chars,
            argument_default=argument_default,
            conflict_handler=conflict_handler,
            add_help=add_help,
            allow_abbrev=allow_abbrev,
            exit_on_error=exit_on_error,
            **newer,
        )

    def error(self, message: str):
        self.exit(2, f"freeswing: error: {message} (see {self.prog} --help)\n")

    def _print_message(self, message, file=None):
        """--help and --version: a reader that went away is one sentence and exit 5
        (argparse's own says nothing and exits 0)."""
        try:
            if (file or sys.stdout) is None:  # standard output closed (`>&-`)
                raise BrokenPipeError
            (file or sys.stdout).write(message)
            (file or sys.stdout).flush()
        except BrokenPipeError:
            if file is not sys.stderr:
                sys.stdout = None
                with contextlib.suppress(OSError):
                    sys.stderr.write(
                        "freeswing: error: standard output's reader went away (broken pipe)\n"
                    )
            sys.exit(5)


def exit_code(error: SystemExit) -> int:
    """The exit code a SystemExit stands for (argparse's --help and usage errors): None
    is 0, a number itself, any other value 1, printed on stderr as Python does."""
    code = error.code
    if code is None:
        return 0
    if isinstance(code, int) and not isinstance(code, bool):
        return code
    with contextlib.suppress(OSError, AttributeError):
        print(code, file=sys.stderr)
    return 1


def command_text(item: str | os.PathLike | float) -> str:
    """One item of a command line as text: a string itself, a path its file system name,
    a number its text (``0.5`` -> ``"0.5"``)."""
    if isinstance(item, str):
        return item
    if isinstance(item, os.PathLike):
        return os.fsdecode(item)
    return str(item)


def parse(parser: argparse.ArgumentParser, argv: Sequence[str]) -> argparse.Namespace | int:
    """``parser.parse_args(argv)``, or the exit code argparse ends with (0 after --help or
    --version, 2 after a usage error's one line, 5 when stdout's reader went away)."""
    try:
        return parser.parse_args(argv)
    except SystemExit as error:
        return exit_code(error)


@functools.cache
def _parser_of(module: types.ModuleType) -> argparse.ArgumentParser:
    parser = Parser(prog=f"freeswing {module.COMMAND}")
    module.add_arguments(parser)
    return parser


def _one_value(action: argparse.Action, value) -> bool:
    """Whether ``value`` is what ``action`` makes of one command-line word."""
    if action.choices is not None and value not in action.choices:
        return False
    kind = action.type
    if kind is float:
        return is_number(value)  # argparse's float takes nan and inf; the command refuses them
    if kind is int:
        return isinstance(value, int) and not isinstance(value, bool)
    return isinstance(value, str)  # no type, or str.upper


def _option_value(action: argparse.Action, value) -> bool:
    """Whether ``value`` is what ``parse_args`` can give ``action``'s dest."""
    if isinstance(action, argparse._StoreTrueAction | argparse._StoreFalseAction):
        return isinstance(value, bool)
    if value is None and not action.required:
        return action.default is None
    if isinstance(action, argparse._AppendAction) or action.nargs in ("+", "*"):
        return isinstance(value, list) and all(_one_value(action, v) for v in value)
    if value == action.default and type(value) is type(action.default):
        return True
    return _one_value(action, value)


def check_parsed(
    args: argparse.Namespace,
    who: str,
    module: types.ModuleType,
    names: Sequence[str] | None = None,
) -> None:
    """``args`` is what the parser of ``module``'s command makes (``parse_args``): every
    option it defines (or those of ``names``) there, each of its type; else one
    FreeswingError sentence naming the first that is not."""
    _check_command_module("check_parsed", module, ("COMMAND", "add_arguments"))
    parser = _parser_of(module)
    actions = [
        a
        for a in parser._actions
        if not isinstance(a, argparse._HelpAction | argparse._VersionAction)
    ]
    if names is not None:
        actions = [a for a in actions if a.dest in names]
    for action in actions:
        option = action.option_strings[-1] if action.option_strings else action.dest
        if not hasattr(args, action.dest):
            got = f"no {option}"
        elif not _option_value(action, getattr(args, action.dest)):
            got = f"{option} {shown(getattr(args, action.dest))}"
        else:
            continue
        raise FreeswingError(
            f"{who}(): args must be the parsed command line of freeswing {module.COMMAND} "
            f"(its parser's parse_args), got {got}"
        )


def execute(command: Callable[[argparse.Namespace], int], args: argparse.Namespace) -> int:
    """Runs ``command(args)``; how it ends is its exit code, and at most one line on stderr.

    0-4 are the command's own (its run's outcome); 2 bad input (FreeswingError);
    5 the operating system refused (disk full, permission, broken pipe); 130
    interrupted (Ctrl-C); 143 terminated (SIGTERM).
    """
    # Overflow and NaN are caught by name (the controller, the guards, strict JSON);
    # numpy's RuntimeWarnings would only add lines of code to that one sentence.
    warnings.filterwarnings("ignore", category=RuntimeWarning)
    if sys.stdout is None:  # started with its standard output closed (`>&-`)
        print("freeswing: error: standard output is closed", file=sys.stderr)
        return 5
    try:
        return command(args)
    except FreeswingError as error:
        print(f"freeswing: error: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as error:  # Ctrl-C, or SIGTERM as Terminated
        remove_own_staging(getattr(args, "out", None))
        line, code = ended_by(signal.SIGTERM if isinstance(error, Terminated) else signal.SIGINT)
        print(line, file=sys.stderr)
        return code
    except BrokenPipeError:
        # The reader of stdout went away (e.g. `| head`): nothing more on that stream, the
        # sentence on stderr (a folder the command wrote is whole: it was written first).
        sys.stdout = None
        with contextlib.suppress(OSError):
            print(
                "freeswing: error: standard output's reader went away (broken pipe)",
                file=sys.stderr,
            )
        return 5
    except OSError as error:
        where = f" ({error.filename})" if error.filename else ""
        print(f"freeswing: error: {error.strerror or error}{where}", file=sys.stderr)
        return 5
    except Exception as error:
        # A Ctrl-C that an import turned into another error (matplotlib's Agg backend,
        # imported as the first figure is saved, answers it with "ImportError:
        # initialization failed") is the interrupt; anything else is a bug, shown whole.
        interrupt = interrupt_behind(error)
        if interrupt is None:
            raise
        line, code = ended_by(
            signal.SIGTERM if isinstance(interrupt, Terminated) else signal.SIGINT
        )
        print(line, file=sys.stderr)
        return code


def interrupt_behind(error: BaseException) -> KeyboardInterrupt | None:
    """The Ctrl-C (or SIGTERM) that ``error`` is, or that it was raised while handling or
    because of (its cause and context, followed); None when there is none."""
    seen = set()
    while error is not None and id(error) not in seen:
        if isinstance(error, KeyboardInterrupt):
            return error
        seen.add(id(error))
        error = error.__cause__ or error.__context__
    return None


def _check_command_module(who: str, module, names: tuple[str, ...]) -> None:
    if not all(hasattr(module, name) for name in names):
        raise FreeswingError(
            f"{who}(): module must be a command module ({', '.join(names)}), got {shown(module)}"
        )


@contextlib.contextmanager
def adding_options(who: str):
    """Adding a command's options to a parser: an option the parser has already (the
    options added twice) is one FreeswingError sentence, not argparse's ArgumentError."""
    try:
        yield
    except argparse.ArgumentError as error:
        raise FreeswingError(
            f"{who}(): parser must not have these options already ({error})"
        ) from None


def adds_options(function):
    """Decorator of a command's ``add_arguments(parser, ...)``: see ``adding_options``."""

    @functools.wraps(function)
    def add(parser, *args, **kwargs):
        with adding_options(function.__name__):
            return function(parser, *args, **kwargs)

    return add


def add_command(commands: argparse._SubParsersAction, module: types.ModuleType) -> None:
    """Adds a command module's subparser to ``commands`` (argparse subparsers)."""
    _check_command_module("add_command", module, ("COMMAND", "HELP", "add_arguments", "run"))
    with adding_options("add_command"):
        sub = commands.add_parser(
            module.COMMAND,
            help=module.HELP,
            description=module.__doc__,
            formatter_class=argparse.RawDescriptionHelpFormatter,
        )
    module.add_arguments(sub)
    sub.set_defaults(run=module.run)


def script_main(
    module: types.ModuleType, argv: Sequence[str | os.PathLike | float] | None = None
) -> int:
    """Runs one command module as a plain script, with the CLI's errors and exit codes
    (returned: argparse's own exits, --help and usage errors, too); ``argv`` items are
    words of the command line, a number given as its text."""
    _check_command_module("script_main", module, ("COMMAND", "add_arguments", "run"))
    parser = Parser(
        prog=f"freeswing {module.COMMAND}",
        description=module.__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    module.add_arguments(parser)
    argv = sys.argv[1:] if argv is None else [command_text(a) for a in argv]
    args = parse(parser, argv)
    if isinstance(args, int):  # --help, or a usage error (its line said)
        return args
    args.argv = [module.COMMAND, *argv]
    return execute(module.run, args)


def add_arm_arguments(parser: argparse.ArgumentParser, *, default_passive: int = 3):
    """--table, --passive, --lengths, --masses: the arm of a scenario (``default_passive``
    one of the paper's cases' passive joints: 1, 2 or 3)."""
    if default_passive not in CASES.values():
        raise FreeswingError(
            f"add_arm_arguments(): default_passive must be a passive joint of the paper's cases "
            f"({', '.join(map(str, sorted(CASES.values())))}), got {default_passive!r}"
        )
    with adding_options("add_arm_arguments"):
        _add_arm_arguments(parser, default_passive)


def _add_arm_arguments(parser, default_passive: int):
    group = parser.add_argument_group("arm")
    group.add_argument(
        "--table",
        default="I",
        type=str.upper,
        choices=sorted(TABLES),
        help="link parameters: the paper's Table II or III, or our Table I "
        "(three unit rods of 1 kg; the paper's values were lost). Default: I.",
    )
    group.add_argument(
        "--passive",
        type=int,
        default=default_passive,
        metavar="N",
        help=f"number (1 = base) of the passive joint. Default: {default_passive} "
        f"(paper's Case {next(c for c, j in CASES.items() if j == default_passive)}).",
    )
    group.add_argument(
        "--lengths",
        type=float,
        nargs="+",
        metavar="L",
        help="override the link lengths (m)",
    )
    group.add_argument(
        "--masses",
        type=float,
        nargs="+",
        metavar="M",
        help="override the link masses (kg)",
    )


def arm_from_arguments(
    args: argparse.Namespace, plane: Literal["horizontal", "vertical"] = "horizontal"
) -> ArmParameters:
    """The arm the options of ``add_arm_arguments`` describe (``args`` holds them)."""
    _check_arm_arguments(args)
    return preset(
        args.table,
        passive=args.passive,
        plane=plane,
        lengths=args.lengths,
        masses=args.masses,
    )


def _check_arm_arguments(args) -> None:
    """args holds what add_arm_arguments' options give."""
    kinds = {
        "table": lambda v: v in TABLES,
        "passive": lambda v: isinstance(v, int) and not isinstance(v, bool),
        "lengths": lambda v: v is None or (isinstance(v, list) and all(map(is_number, v))),
        "masses": lambda v: v is None or (isinstance(v, list) and all(map(is_number, v))),
    }
    for name, test in kinds.items():
        if not hasattr(args, name) or not test(getattr(args, name)):
            got = (
                f"--{name} {shown(getattr(args, name))}" if hasattr(args, name) else f"no --{name}"
            )
            raise FreeswingError(
                "arm_from_arguments(): args must hold the arm options (--table, --passive, "
                f"--lengths, --masses) as parse_args gives them, got {got}"
            )


def add_output_arguments(parser: argparse.ArgumentParser, default_out: str):
    """--out (default ``default_out``) and --quiet."""
    with adding_options("add_output_arguments"):
        _add_output_arguments(parser, default_out)


def _add_output_arguments(parser, default_out: str):
    parser.add_argument(
        "--out",
        default=default_out,
        metavar="DIR",
        help=f"folder the figure, data and summary are written to (replaced whole). "
        f"Default: {default_out}",
    )
    parser.add_argument("--quiet", action="store_true", help="no progress messages on stderr")


def progress(args: argparse.Namespace, message: str):
    """One progress line on stderr, unless --quiet."""
    if not getattr(args, "quiet", False):
        print(message, file=sys.stderr, flush=True)


# The largest total a bar counts to: a run's longest path and hold (s), or any count.
MAX_PROGRESS_TOTAL = 1e10


def progress_bar(
    total: typing.Annotated[float, Range(0.0, MAX_PROGRESS_TOTAL)],
    label: str,
    *,
    quiet: bool = False,
    unit: str = "step",
):
    """A tqdm progress bar on stderr (rate, ETA); silent with ``quiet``.

    On a terminal it is redrawn in place; in a log (CI, a pipe) it writes a
    line at most every 10 seconds.
    """
    check_number("progress_bar(): total", total, nonnegative=True)
    from tqdm import tqdm

    return tqdm(
        total=total,
        desc=label,
        unit=unit,
        disable=quiet,
        file=sys.stderr,
        mininterval=0.2 if sys.stderr.isatty() else 10.0,
        dynamic_ncols=True,
        # Seconds of simulated time are floats: print them rounded (4.27/5.00 s).
        bar_format=(
            "{desc}: {percentage:3.0f}%|{bar}| {n:.2f}/{total:.2f} s [{elapsed}<{remaining}]"
            if unit == "s"
            else None
        ),
    )


check_arguments(globals())
