"""One call runs a scenario: ``run(scenario) -> Run``.

The pipeline in one line: a ``Scenario`` (pure data) goes in; ``run`` applies
its ``certify`` policy, builds its closed loop with the one builder
(``freeswing.diagrams.closed_loop.add_closed_loop``), advances Drake's
Simulator with ``freeswing.diagrams.stepping.advance`` and returns a ``Run``:
the log, the outcome, where it stopped and a summary whose keys are the same
for every model.
"""

from freeswing.diagrams.stepping import OUTCOMES
from freeswing.runner.run import Run, data_columns, run

__all__ = ["OUTCOMES", "Run", "data_columns", "run"]
