"""The cases a test expects refused: label -> (call, message regex)."""

import dataclasses
import re

from freeswing.systems.arguments import FreeswingError


def not_refused(cases: dict) -> list[str]:
    """The cases not refused in one FreeswingError sentence matching their message: each
    as "label: what happened" (another exception, another sentence, or accepted)."""
    failures = []
    for label, (call, message) in cases.items():
        try:
            call()
        except FreeswingError as error:
            if not re.search(message, str(error)):
                failures.append(f"{label}: {error}")
        except Exception as error:  # noqa: BLE001 - the point of the check
            failures.append(f"{label}: {type(error).__name__}: {error}")
        else:
            failures.append(f"{label}: accepted")
    return failures


def remade(record, **changes):
    """``record`` with ``changes``, built as its producer builds it (``_make``, which
    runs the record's checks): a result record's constructor, and so
    ``dataclasses.replace``, refuses every call (``arguments.result_record``)."""
    values = {f.name: getattr(record, f.name) for f in dataclasses.fields(record)}
    return type(record)._make(**{**values, **changes})
