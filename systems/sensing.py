"""Sensors between the plant and a controller: sampled, noisy, delayed joint measurements."""

from __future__ import annotations

from typing import Annotated

import numpy as np
from numpy.typing import ArrayLike
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import LeafSystem

from freeswing.systems.arguments import Range, check_arguments
from freeswing.systems.dynamics import FreeswingError, check_period

# Samples drawn at once (a memo of the noise of 1,024 samples, about 0.1 MB for 14 states).
_NOISE_BLOCK = 1024


# The largest noise standard deviation (rad or m, rad/s or m/s): a joint's whole range
# (MAX_ABS_POSITION of a scenario) and more; beyond, a noisy state overflows the law.
MAX_STD = 1e6
# The largest seed: 18 digits, the longest integer a scenario file keeps an integer (a
# longer one reads as the float it stands for), so a run's scenario.yaml reruns it.
MAX_SEED = 10**18 - 1


def _standard_deviations(name: str, value, size: int) -> np.ndarray:
    try:
        values = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise FreeswingError(f"{name} must be numbers, got {value!r}") from None
    if values.size == 1:
        values = np.full(size, values.item())
    if values.size != size or not np.all(np.isfinite(values)) or np.any(values < 0.0):
        raise FreeswingError(
            f"{name} must be one finite number >= 0 or {size} of them, got {value!r}"
        )
    if np.any(values > MAX_STD):
        raise FreeswingError(f"{name} must be at most {MAX_STD:g} (rad or m, per s), got {value!r}")
    return values


class JointStateSensor(LeafSystem):
    """Samples the plant state every ``period`` s, with seeded Gaussian noise and optional delay.

    .. pydrake_system::

        name: JointStateSensor
        input_ports:
        - state
        output_ports:
        - measured_state

    Ports:
        state: the plant state [q; v] (nq + nv).
        measured_state: the last sample, [q + n_q; v + n_v], held between
            samples (zero-order hold); with ``delay`` the sample before it
            (one sample old; at the first sample, that sample itself).

    Each sample draws n_q ~ N(0, position_std^2) and n_v ~ N(0,
    velocity_std^2), independent per coordinate and per sample: sample k (0
    at initialization) from counter-based numpy Generators (Philox with key
    ``seed``, one per block of 1,024 samples), so the noise is a function of
    the seed and the sample's number and the Context holds only numbers. A
    run from a fresh context is repeatable, what one context draws never
    changes another's (a clone goes on from its own sample number), and
    nothing is copied per sample but a few floats (a Generator held as
    abstract state was deep-copied on every update). The samples are
    discrete state [latest (nx); previous (nx); k].

    Sampling is an unrestricted update at initialization and every
    ``period`` (offset 0). Drake applies unrestricted updates before
    discrete ones at the same instant, so a sampled controller
    (``ControllerConfig.period``) with the same period reads the sample of
    that instant, at initialization too.

    Args:
        plant: the finalized MultibodyPlant whose state is measured (for nq
            and nv).
        period: sampling period (s), > 0.
        position_std: noise standard deviation of q (rad or m), one value
            or nq; 0 by default.
        velocity_std: of v (rad/s or m/s), one value or nv; 0 by default.
        delay: True for a one-sample delay.
        seed: the generator's seed (an int >= 0).
    """

    def __init__(
        self,
        plant: MultibodyPlant,
        period: float,
        *,
        position_std: ArrayLike = 0.0,
        velocity_std: ArrayLike = 0.0,
        delay: bool = False,
        seed: Annotated[int, Range(0, MAX_SEED)] = 0,
    ):
        super().__init__()
        period = check_period(period)
        if not isinstance(delay, bool):
            raise FreeswingError(f"delay must be true or false, got {delay!r}")
        if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
            raise FreeswingError(f"seed must be an integer >= 0, got {seed!r}")
        if int(seed) > MAX_SEED:  # exactly (the annotation's range compares floats)
            raise FreeswingError(f"seed must be at most {MAX_SEED} (18 digits), got {seed!r}")
        nq, nv = plant.num_positions(), plant.num_velocities()
        self._nx = nq + nv
        self._period = period
        self._delay = delay
        self._std = np.concatenate(
            (
                _standard_deviations("position_std", position_std, nq),
                _standard_deviations("velocity_std", velocity_std, nv),
            )
        )
        self._state_port = self.DeclareVectorInputPort("state", self._nx)
        self._seed = int(seed)
        self._block = None  # (block number, its draws): a memo, see _noise
        self._samples = self.DeclareDiscreteState(2 * self._nx + 1)
        self.DeclareInitializationUnrestrictedUpdateEvent(self._first_sample)
        self.DeclarePeriodicUnrestrictedUpdateEvent(period, 0.0, self._sample)
        self.DeclareVectorOutputPort(
            "measured_state",
            self._nx,
            self._calc_measured_state,
            prerequisites_of_calc={self.discrete_state_ticket(self._samples)},
        )

    @property
    def period(self) -> float:
        return self._period

    @property
    def delay(self) -> bool:
        return self._delay

    def _noise(self, k: int) -> np.ndarray:
        """The standard normal draws of sample k (nx): row k % BLOCK of block k // BLOCK.

        A block's draws are a pure function of (seed, block), made at once (one
        Generator per block, not per sample) and kept while the samples are in it:
        a memo of that function, the same for every Context.
        """
        block, row = divmod(k, _NOISE_BLOCK)
        if self._block is None or self._block[0] != block:
            # The block number in the counter's second word: blocks 2^64 apart never overlap.
            generator = np.random.Generator(
                np.random.Philox(key=self._seed, counter=[0, block, 0, 0])
            )
            self._block = (block, generator.standard_normal((_NOISE_BLOCK, self._nx)))
        return self._block[1][row]

    def _draw(self, context, k: int) -> np.ndarray:
        x = self._state_port.Eval(context)
        if not self._std.any():
            return np.array(x, dtype=float)
        return x + self._std * self._noise(k)

    def _first_sample(self, context, state):
        noisy = self._draw(context, 0)
        samples = state.get_mutable_discrete_state(self._samples)
        samples.SetFromVector(np.concatenate((noisy, noisy, [0.0])))

    def _sample(self, context, state):
        samples = context.get_discrete_state(self._samples).get_value()
        k = int(samples[-1]) + 1
        noisy = self._draw(context, k)
        state.get_mutable_discrete_state(self._samples).SetFromVector(
            np.concatenate((noisy, samples[: self._nx], [float(k)]))
        )

    def _calc_measured_state(self, context, output):
        samples = context.get_discrete_state(self._samples).get_value()
        nx = self._nx
        output.SetFromVector(samples[nx : 2 * nx] if self._delay else samples[:nx])


check_arguments(globals())
