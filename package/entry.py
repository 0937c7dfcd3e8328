"""The ``freeswing`` console script: its first instruction guards the signals."""

from freeswing import signals


def main(argv=None) -> int:
    """``freeswing COMMAND ...``: Ctrl-C and SIGTERM are clean from the first instruction."""
    signals.while_loading()
    from freeswing.scenarios.cli import main as command_line

    signals.while_running()
    return command_line(argv)
