"""The control laws' outputs on random states, against those of the laws before issue 21.

Issue 21 rewrote the laws' hot path for speed (one Python callback per output,
the state-only terms kept by value, fewer numpy calls); it was to change their
outputs by rounding only. ``data/controller_outputs.json`` holds the actuation
and the singularity measure of every law of the cases below, at random times
and states, as the laws computed them at commit e513329 (before the rewrite;
written by ``python tests/test_controller_outputs.py --write`` there). This
test evaluates the same laws at the same inputs and compares: every task kind
(position, pointing, pose), r = m and r > m, the null-space damping and the
posture term, the damped inverse near a singular state and the finite law at
one (``stop_at_singularity`` off), failed actuators (the switch's laws) and the
locked-joint law of the brake variant.
"""

import json
import sys
from pathlib import Path

import numpy as np
import pytest
from pydrake.systems.framework import DiagramBuilder
from replay_helpers import installed

from freeswing.diagrams.closed_loop import add_closed_loop
from freeswing.diagrams.scenario import scenario_from_yaml, shipped_scenario, with_values

DATA = Path(__file__).parent / "data" / "controller_outputs.json"
SAMPLES = 6
RELATIVE = 1e-12
NO_POSTURE = "controller: {posture_frequency: 0.0}\n"


def _oriented(name):
    sys.path.insert(0, str(Path(__file__).parent))
    from test_robots import oriented_scenario

    return oriented_scenario(name)


def _planar(extra: str):
    return scenario_from_yaml(
        "name: case\nmodel: {lengths: [1.0, 0.8, 0.6, 0.4], masses: [2.0, 1.5, 1.0, 0.5], "
        "passive_joints: [4], plane: vertical}\npath: {start: [1.2, -0.4], end: [0.8, 0.4]}\n"
        f"certify: skip\n{extra}"
    )


def cases():
    """name -> (scenario, state spread around its start in rad and rad/s)."""
    figure9 = shipped_scenario("figure9")
    out = {
        "figure9": (figure9, 0.3),
        "figure8": (shipped_scenario("figure8"), 0.3),
        # Near the straight arm (singular), and at it (the last sample: q = 0).
        "figure9_damped_near_singular": (
            with_values(figure9, [("controller.damping", 0.2)]),
            0.15,
        ),
        "figure9_near_singular": (figure9, 0.15),
        # A scenario's controller has the posture term on by default (since the data were
        # written); the cases without it say so.
        "planar4_null_space": (
            _planar("controller: {null_space_damping: 3.0, posture_frequency: 0.0}\n"),
            0.3,
        ),
        "planar4_posture": (
            _planar("controller: {posture_frequency: 5.0, null_space_damping: 1.0}\n"),
            0.3,
        ),
        "planar4_switch_laws": (
            _planar(f"failure: {{actuator: motor2, time: 1.0}}\n{NO_POSTURE}"),
            0.3,
        ),
        "planar4_brake_laws": (
            _planar(f"failure: {{actuator: motor2, time: 1.0, variant: brake}}\n{NO_POSTURE}"),
            0.3,
        ),
    }
    if installed("example-robot-data"):
        # ur5_line as it was: null-space damping 5, no posture term.
        old_line = with_values(
            shipped_scenario("ur5_line"),
            [("controller.null_space_damping", 5.0), ("controller.posture_frequency", 0.0)],
        )
        out["ur5_line"] = (old_line, 0.2)
        out["ur5_pointing"] = (_oriented("ur5_pointing"), 0.2)
        out["panda_pose"] = (_oriented("panda_pose"), 0.2)
    return out


def _start(loop, scenario):
    from freeswing.diagrams.initial import initial_state

    rotation = loop.source.start_rotation()
    q0, _, _ = initial_state(
        scenario,
        loop.model,
        loop.source.start_point(),
        None if rotation is None else rotation.matrix(),
    )
    return np.asarray(q0)


def evaluate(name, scenario, spread, samples=None):
    """[(t, x, [(actuation, measure) per law])] at seeded random (or given) samples."""
    builder = DiagramBuilder()
    loop = add_closed_loop(builder, scenario)
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    plant = loop.plant
    plant_context = plant.GetMyMutableContextFromRoot(context)
    if samples is None:
        rng = np.random.default_rng(sum(map(ord, name)))
        q0 = _start(loop, scenario)
        nv = plant.num_velocities()
        samples = []
        for k in range(SAMPLES):
            t = float(rng.uniform(0.0, scenario.path.t_final))
            q = q0 + rng.normal(0.0, spread, q0.size)
            if "singular" in name:  # about the straight arm, and at it: det(D D^T) = 0
                q = rng.normal(0.0, spread, q0.size) if k < SAMPLES - 1 else np.zeros(q0.size)
            x = np.concatenate([q, rng.normal(0.0, 1.0, nv)])
            samples.append((t, x.tolist()))
    results = []
    for t, x in samples:
        context.SetTime(t)
        plant.SetPositionsAndVelocities(plant_context, np.asarray(x))
        outputs = []
        for law in loop.laws:
            law_context = law.GetMyContextFromRoot(context)
            tau = law.GetOutputPort("actuation").Eval(law_context)
            measure = law.GetOutputPort("singularity_measure").Eval(law_context)
            outputs.append((tau.tolist(), float(measure[0])))
        results.append((t, list(x), outputs))
    return results


def write():
    data = {name: evaluate(name, scenario, spread) for name, (scenario, spread) in cases().items()}
    DATA.parent.mkdir(exist_ok=True)
    DATA.write_text(json.dumps(data, indent=0))


@pytest.mark.parametrize("name", list(json.loads(DATA.read_text())) if DATA.exists() else [])
def test_the_laws_outputs_are_those_before_the_rewrite_to_rounding(name):
    stored = json.loads(DATA.read_text())[name]
    available = cases()
    if name not in available:
        pytest.skip("example-robot-data is not installed (pip install 'freeswing[robots]')")
    scenario, spread = available[name]
    now = evaluate(name, scenario, spread, samples=[(t, x) for t, x, _ in stored])
    compared = 0
    for (t, _, before), (_, _, after) in zip(stored, now):
        for (tau_0, measure_0), (tau_1, measure_1) in zip(before, after, strict=True):
            tau_0, tau_1 = np.array(tau_0), np.array(tau_1)
            scale = max(np.abs(tau_0).max(), 1e-300)
            assert np.abs(tau_1 - tau_0).max() <= RELATIVE * scale, (t, tau_0, tau_1)
            assert abs(measure_1 - measure_0) <= RELATIVE * max(abs(measure_0), 1e-300)
            compared += 1
    assert compared >= SAMPLES


if __name__ == "__main__" and "--write" in sys.argv:
    write()
