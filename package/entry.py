"""The ``freeswing`` console script: its first instruction guards the signals."""

from freeswing import signals


def main(argv=None) -> int:
    """``freeswing COMMAND ...``: Ctrl-C and SIGTERM are clean from the first instruction.

    The console script's, called once as the process's last work: it leaves Ctrl-C
    and SIGTERM ignored for the interpreter's exit. A program that runs commands in
    its own process calls ``freeswing.scenarios.cli.main`` instead.
    """
    signals.while_loading()
    import os

    # The command draws only into files: Agg, whatever MPLBACKEND says (a name matplotlib
    # does not know would end the run in its traceback).
    os.environ["MPLBACKEND"] = "Agg"
    import logging

    # A cache folder matplotlib cannot make (XDG_CACHE_HOME a file) is its warning of two
    # lines before the run's own; it then uses a temporary one, which is all a run needs.
    logging.getLogger("matplotlib").setLevel(logging.ERROR)
    from freeswing.scenarios.cli import main as command_line

    signals.while_running()
    try:
        return command_line(argv)
    finally:
        signals.after_running()
        # The command has said how it ended. What the tasks of a cluster whose start was
        # interrupted log as the interpreter collects them ("Task exception was never
        # retrieved", asyncio's logger) is not the user's to read.
        for name in ("asyncio", "distributed", "tornado"):
            logging.getLogger(name).setLevel(logging.CRITICAL + 1)
