"""The paper's quintic line and circle as trajectory sources."""

import numpy as np
import pytest

from freeswing.systems.dynamics import FreeswingError
from freeswing.systems.trajectories import (
    CircleSource,
    StraightLineSource,
    paper_circle,
    paper_line,
    quintic_coefficients,
)


def test_line_reproduces_the_printed_coefficients():
    """Section 5.1.1: a0 = -0.5, a3 = 0.08, a4 = -0.024, a5 = 0.00192 for y_d."""
    coefficients = paper_line().coefficients
    np.testing.assert_allclose(coefficients[1], [-0.5, 0, 0, 0.08, -0.024, 0.00192], atol=1e-15)


def test_line_lies_on_x_equals_minus_y():
    """The printed end points lie on x = alpha y + beta with alpha = -1 (erratum)."""
    p, _, _ = paper_line().sample(np.linspace(0, 5, 101))
    np.testing.assert_allclose(p[:, 0], -p[:, 1], atol=1e-15)
    np.testing.assert_allclose(p[0], [0.5, -0.5])
    np.testing.assert_allclose(p[-1], [-0.5, 0.5])


def test_circle_reproduces_the_printed_coefficients():
    """b3 = 0.502655, b4 = -0.150796, b5 = 0.012064 (printed to 6 digits)."""
    b = paper_circle().angle_coefficients
    np.testing.assert_allclose(b[:3], 0.0)
    np.testing.assert_allclose(b[3:], [0.502655, -0.150796, 0.012064], atol=5e-7)


def test_circle_stays_on_the_circle_and_closes():
    p, pdot, _ = paper_circle().sample(np.linspace(0, 5, 201))
    np.testing.assert_allclose(np.hypot(p[:, 0], p[:, 1]), 0.5, atol=1e-15)
    np.testing.assert_allclose(p[0], [0.5, 0.0], atol=1e-15)
    np.testing.assert_allclose(p[-1], [0.5, 0.0], atol=1e-15)
    np.testing.assert_allclose(pdot[[0, -1]], 0.0, atol=1e-15)


@pytest.mark.parametrize("source", [paper_line(), paper_circle()])
def test_derivatives_are_consistent_and_rest_to_rest(source):
    t = np.linspace(0.01, 4.99, 50)
    h = 1e-6
    p, pdot, pddot = source.sample(t)
    p_plus, pdot_plus, _ = source.sample(t + h)
    p_minus, pdot_minus, _ = source.sample(t - h)
    np.testing.assert_allclose((p_plus - p_minus) / (2 * h), pdot, atol=1e-8)
    np.testing.assert_allclose((pdot_plus - pdot_minus) / (2 * h), pddot, atol=1e-7)
    _, v, a = source.sample([0.0, 5.0, 7.0])
    np.testing.assert_allclose(v, 0.0, atol=1e-15)
    np.testing.assert_allclose(a, 0.0, atol=1e-14)
    # holds the end point after t_final
    np.testing.assert_allclose(source.sample([5.0])[0], source.sample([9.0])[0])


@pytest.mark.parametrize("source", [paper_line(), paper_circle()])
def test_ports_output_the_sample(source):
    context = source.CreateDefaultContext()
    context.SetTime(1.7)
    p, pdot, pddot = source.sample([1.7])
    np.testing.assert_allclose(
        source.GetOutputPort("desired_state").Eval(context),
        np.concatenate([p[0], pdot[0]]),
    )
    np.testing.assert_allclose(source.GetOutputPort("desired_acceleration").Eval(context), pddot[0])


def test_generic_quintic():
    c = quintic_coefficients([1.0, 2.0], [3.0, -2.0], 2.0)
    t = 2.0
    poly = np.polynomial.polynomial.polyval(t, c.T)
    np.testing.assert_allclose(poly, [3.0, -2.0])


@pytest.mark.parametrize(
    "make, message",
    [
        (lambda: StraightLineSource((0, 0), (1, 1), 0.0), "t_final must be a positive"),
        (lambda: StraightLineSource((0, 0), (1, 1, 1), 1.0), "end must be 2 finite"),
        (lambda: CircleSource((0, 0), -0.5, 5.0), "radius must be a positive"),
        (lambda: CircleSource((0, 0, 0), 0.5, 5.0), "center must be 2 finite"),
    ],
)
def test_bad_paths(make, message):
    with pytest.raises(FreeswingError, match=message):
        make()
