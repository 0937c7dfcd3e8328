"""A digital controller's output stage: ``SampleAndHold`` (zero-order hold from t = 0).

A robot's torque loop computes its law once per period and holds the result
until the next tick. ``SampleAndHold`` does that for any law upstream of it:
at initialization and every ``period`` it evaluates its inputs (the law's
torque and singularity measure, through a ``PortSwitch`` when there are
several laws) and holds them. Between ticks nothing upstream is evaluated,
so the law runs once per period, not at every integrator stage, and the
integrator only sees piecewise-constant torques.

Unlike Drake's ``ZeroOrderHold`` it takes its first sample at initialization
(so the held value is the law's at t = 0, not zero, before the first step),
and it holds several named signals sampled at the same instant.
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import LeafSystem

from freeswing.systems.arguments import check_arguments
from freeswing.systems.dynamics import FreeswingError, check_count, check_period

# The largest signal a SampleAndHold holds: far past any robot's state.
MAX_SIGNAL_SIZE = 10_000


class SampleAndHold(LeafSystem):
    """Samples named vector inputs every ``period`` s (first at initialization) and holds them.

    .. pydrake_system::

        name: SampleAndHold
        input_ports:
        - (one per signal, by its name)
        output_ports:
        - (one per signal, the same name)

    Each output is its input's value at the last tick. Drake applies the
    unrestricted updates of a tick (a ``JointStateSensor``'s sample) before
    its discrete ones (this hold), so a law fed by a sensor of the same
    period is evaluated on that tick's sample.

    Args:
        period: the sampling period (s), > 0.
        sizes: signal name -> size (each >= 1), in port order.
    """

    def __init__(self, period: float, sizes: dict[str, int]):
        super().__init__()
        period = check_period(period)
        if not isinstance(sizes, dict) or not sizes:
            raise FreeswingError(
                f"a SampleAndHold needs a dict of signal name -> size, at least one, got {sizes!r}"
            )
        for name, size in sizes.items():
            if not isinstance(name, str) or not name:
                raise FreeswingError(f"a SampleAndHold's signal names are text, got {name!r}")
            check_count(f"the size of signal {name!r}", size, minimum=1)
            if size > MAX_SIGNAL_SIZE:
                raise FreeswingError(
                    f"the size of signal {name!r} must be at most {MAX_SIGNAL_SIZE:,} (a robot's "
                    f"torques and state), got {size:,}"
                )
        self._period = period
        self._inputs, self._slices = {}, {}
        start = 0
        for name, size in sizes.items():
            self._inputs[name] = self.DeclareVectorInputPort(name, int(size))
            self._slices[name] = slice(start, start + int(size))
            start += int(size)
        self._held = self.DeclareDiscreteState(start)
        self.DeclareInitializationDiscreteUpdateEvent(self._sample)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._sample)
        ticket = {self.discrete_state_ticket(self._held)}
        for name, size in sizes.items():
            self.DeclareVectorOutputPort(
                name,
                int(size),
                lambda context, output, part=self._slices[name]: output.SetFromVector(
                    context.get_discrete_state(self._held).get_value()[part]
                ),
                prerequisites_of_calc=ticket,
            )

    @property
    def period(self) -> float:
        return self._period

    def _sample(self, context, discrete_state):
        values = np.concatenate([port.Eval(context) for port in self._inputs.values()])
        discrete_state.get_mutable_vector(self._held).SetFromVector(values)


__all__ = ["SampleAndHold"]


check_arguments(globals())
