"""The paper's quintic line and circle as trajectory sources."""

import numpy as np
import pytest

from freeswing.systems.dynamics import FreeswingError
from freeswing.systems.trajectories import (
    CircleSource,
    StraightLineSource,
    WaypointsSource,
    paper_circle,
    paper_line,
    quintic_blend,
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
        (lambda: CircleSource((0, 0), -0.5, 5.0), "radius must be a finite number > 0"),
        (lambda: CircleSource((0, 0, 0, 0), 0.5, 5.0), "center must be 2 or 3 finite"),
    ],
)
def test_bad_paths(make, message):
    with pytest.raises(FreeswingError, match=message):
        make()


@pytest.mark.parametrize("source", [paper_line(), paper_circle()])
def test_end_is_held_exactly(source):
    """From t_final on: the end point, zero rates, exactly (a constant segment)."""
    end = source.sample([source.t_final])[0][0]
    p, v, a = source.sample([source.t_final, source.t_final + 1e-9, 6.0, 50.0])
    np.testing.assert_array_equal(p, np.tile(end, (4, 1)))
    np.testing.assert_array_equal(v, 0.0)
    np.testing.assert_array_equal(a, 0.0)
    np.testing.assert_array_equal(source.sample([-1.0])[0][0], source.start_point())


def test_line_sources_are_drake_trajectory_sources():
    """No Python in the line's evaluation: only Drake's C++ TrajectorySource."""
    names = [type(system).__name__ for system in paper_line().GetSystems()]
    assert names == ["TrajectorySource", "TrajectorySource"]
    line = StraightLineSource((0.1, 0.2, 0.3), (0.4, -0.2, 0.9), 2.0)
    assert line.m == 3 and line.GetOutputPort("desired_state").size() == 6
    t = np.linspace(0, 2, 11)
    s, sdot, sddot = quintic_blend(t, 2.0)
    p, v, a = line.sample(t)
    delta = np.array([0.3, -0.4, 0.6])
    np.testing.assert_allclose(p, [0.1, 0.2, 0.3] + s[:, None] * delta, atol=1e-15)
    np.testing.assert_allclose(v, sdot[:, None] * delta, atol=1e-14)
    np.testing.assert_allclose(a, sddot[:, None] * delta, atol=1e-13)


@pytest.mark.parametrize(
    "normal, reference",
    [(None, None), ((0, 0, 1), None), ((1, 2, 2), None), ((1, 0, 0), None), ((0, 1, 1), (0, 0, 1))],
)
def test_circle_in_3d(normal, reference):
    center = np.array([0.2, -0.1, 0.4])
    source = CircleSource(
        center, 0.3, 4.0, theta_start=0.5, theta_end=-2.0, normal=normal, reference=reference
    )
    assert source.m == 3
    n = (
        np.array([0.0, 0.0, 1.0])
        if normal is None
        else np.asarray(normal, dtype=float) / np.linalg.norm(normal)
    )
    np.testing.assert_allclose(source.normal, n, atol=1e-15)
    u, w = source.in_plane_axes
    np.testing.assert_allclose([u @ n, w @ n, u @ w], 0.0, atol=1e-15)
    np.testing.assert_allclose(np.cross(u, w), n, atol=1e-15)  # theta turns about n
    if reference is not None:
        ref = np.asarray(reference, dtype=float)
        ref_in_plane = ref - (ref @ n) * n
        np.testing.assert_allclose(u, ref_in_plane / np.linalg.norm(ref_in_plane), atol=1e-15)
    t = np.linspace(0.0, 4.0, 81)
    p, pdot, pddot = source.sample(t)
    rel = p - center
    np.testing.assert_allclose(np.linalg.norm(rel, axis=1), 0.3, atol=1e-15)
    np.testing.assert_allclose(rel @ n, 0.0, atol=1e-15)
    # The angle follows the quintic: p = c + R (cos theta u + sin theta w).
    s, _, _ = quintic_blend(t, 4.0)
    theta = 0.5 + s * (-2.5)
    np.testing.assert_allclose(
        p, center + 0.3 * (np.cos(theta)[:, None] * u + np.sin(theta)[:, None] * w), atol=1e-15
    )
    # Rates match finite differences.
    inner = np.linspace(0.05, 3.95, 40)
    h = 1e-6
    p_plus, v_plus, _ = source.sample(inner + h)
    p_minus, v_minus, _ = source.sample(inner - h)
    _, v, a = source.sample(inner)
    np.testing.assert_allclose((p_plus - p_minus) / (2 * h), v, atol=1e-8)
    np.testing.assert_allclose((v_plus - v_minus) / (2 * h), a, atol=1e-7)


def test_a_3d_circle_normal_to_z_is_the_planar_circle():
    flat = paper_circle()
    spatial = CircleSource((0.0, 0.0, 0.7), 0.5, 5.0)
    t = np.linspace(0, 6, 37)
    for planar_part, spatial_part in zip(flat.sample(t), spatial.sample(t)):
        np.testing.assert_allclose(spatial_part[:, :2], planar_part, atol=1e-15)
    np.testing.assert_allclose(spatial.sample(t)[0][:, 2], 0.7)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(center=(0, 0), normal=(0, 0, 1)), "normal and reference place a circle in 3-D"),
        (dict(center=(0, 0, 0), normal=(0, 0, 0)), "normal must be a nonzero vector"),
        (dict(center=(0, 0, 0), normal=(0, 0, 2), reference=(0, 0, -1)), "parallel to the normal"),
        (dict(center=(0, 0, 0), normal=(1, 0)), "normal must be 3 finite"),
    ],
)
def test_bad_circles(kwargs, message):
    with pytest.raises(FreeswingError, match=message):
        CircleSource(radius=0.5, t_final=5.0, **kwargs)


def test_waypoints_are_reached_at_rest_at_their_times():
    points = np.array([[0.0, 0.0], [0.3, 0.4], [0.3, -0.2], [-0.1, -0.2]])
    source = WaypointsSource(points, 6.0)
    lengths = np.array([0.5, 0.6, 0.4])
    expected_times = np.concatenate([[0.0], np.cumsum(6.0 * lengths / lengths.sum())])
    np.testing.assert_allclose(source.times, expected_times, atol=1e-15)
    assert source.times[-1] == 6.0
    p, v, a = source.sample(source.times)
    np.testing.assert_allclose(p, points, atol=1e-15)
    np.testing.assert_allclose(v, 0.0, atol=1e-14)
    np.testing.assert_allclose(a, 0.0, atol=1e-13)
    # Between waypoints: on the segment, with the quintic time law.
    t = np.linspace(expected_times[1], expected_times[2], 9)
    s, sdot, sddot = quintic_blend(t - expected_times[1], expected_times[2] - expected_times[1])
    p, v, _ = source.sample(t)
    np.testing.assert_allclose(p, points[1] + s[:, None] * (points[2] - points[1]), atol=1e-14)
    np.testing.assert_allclose(v, sdot[:, None] * (points[2] - points[1]), atol=1e-13)
    # Holds the last point.
    p, v, a = source.sample([6.0, 9.0])
    np.testing.assert_array_equal(p, [points[-1]] * 2)
    np.testing.assert_array_equal(v, 0.0)
    # Rates match finite differences across a waypoint.
    inner = np.linspace(0.1, 5.9, 30)
    h = 1e-6
    np.testing.assert_allclose(
        (source.sample(inner + h)[0] - source.sample(inner - h)[0]) / (2 * h),
        source.sample(inner)[1],
        atol=1e-8,
    )


@pytest.mark.parametrize(
    "points, message",
    [
        ([[0.0, 0.0]], r"k >= 2, got shape \(1, 2\)"),
        ([[0.0, 0.0], [1.0, 1.0], [1.0, 1.0]], "waypoints 1 and 2 are the same point"),
        ([[0.0, 0.0], [np.nan, 1.0]], "finite"),
        ([0.0, 1.0], "k x m array"),
    ],
)
def test_bad_waypoints(points, message):
    with pytest.raises(FreeswingError, match=message):
        WaypointsSource(points, 5.0)


def test_waypoints_source_in_3d_ports():
    source = WaypointsSource([[0, 0, 0], [0, 0, 1], [1, 0, 1]], 2.0)
    assert source.m == 3
    context = source.CreateDefaultContext()
    context.SetTime(0.75)
    p, v, a = source.sample([0.75])
    np.testing.assert_array_equal(
        source.GetOutputPort("desired_state").Eval(context), np.concatenate([p[0], v[0]])
    )
    np.testing.assert_array_equal(source.GetOutputPort("desired_acceleration").Eval(context), a[0])


# ---------------------------------------------------------------------------
# Paths with an orientation.
# ---------------------------------------------------------------------------


def _rotation(angle, axis):
    from pydrake.common.eigen_geometry import AngleAxis
    from pydrake.math import RotationMatrix

    return RotationMatrix(AngleAxis(angle, np.asarray(axis, float) / np.linalg.norm(axis)))


def _oriented_sources(R_start, R_end):
    return {
        "line": StraightLineSource(
            (0.1, 0.2, 0.3), (0.4, -0.2, 0.9), 2.0, R_start=R_start, R_end=R_end
        ),
        "circle": CircleSource((0.0, 0.1), 0.3, 2.0, R_start=R_start, R_end=R_end),
        "waypoints": WaypointsSource(
            [[0.0, 0.0, 0.5], [0.2, 0.0, 0.5], [0.2, 0.3, 0.6]], 2.0, R_start=R_start, R_end=R_end
        ),
    }


def _matrices(quaternions):
    from pydrake.common.eigen_geometry import Quaternion
    from pydrake.math import RotationMatrix

    return np.array([RotationMatrix(Quaternion(q)).matrix() for q in quaternions])


R_START = _rotation(0.7, (1.0, 2.0, -0.5))
R_END = _rotation(2.1, (-0.3, 0.4, 1.0)) @ R_START


@pytest.mark.parametrize("name", ["line", "circle", "waypoints"])
def test_an_oriented_path_turns_from_R_start_to_R_end(name):
    source = _oriented_sources(R_START, R_END)[name]
    assert source.has_orientation
    plain = {
        "line": StraightLineSource((0.1, 0.2, 0.3), (0.4, -0.2, 0.9), 2.0),
        "circle": CircleSource((0.0, 0.1), 0.3, 2.0),
        "waypoints": WaypointsSource([[0.0, 0.0, 0.5], [0.2, 0.0, 0.5], [0.2, 0.3, 0.6]], 2.0),
    }[name]
    t = np.linspace(0.0, 2.0, 41)
    sample = source.sample(t)
    # The position part is the position-only source's, number for number.
    for ours, theirs in zip(sample[:3], plain.sample(t)):
        np.testing.assert_array_equal(ours, theirs)
    R = _matrices(sample.quaternion)
    np.testing.assert_allclose(R[0], R_START.matrix(), atol=1e-14)
    np.testing.assert_allclose(R[-1], R_END.matrix(), atol=1e-14)
    np.testing.assert_allclose(source.start_rotation().matrix(), R_START.matrix(), atol=1e-14)
    np.testing.assert_allclose(np.linalg.norm(sample.quaternion, axis=1), 1.0, atol=1e-15)
    # The rotation is exp(s theta k) R_start with the 0 -> 1 quintic s over t_final.
    axis, angle = source.rotation_axis_angle
    s, sdot, sddot = quintic_blend(t, 2.0)
    expected = np.array([(_rotation(x * angle, axis) @ R_START).matrix() for x in s])
    np.testing.assert_allclose(R, expected, atol=1e-14)
    np.testing.assert_allclose(sample.w, sdot[:, None] * angle * axis, atol=1e-14)
    np.testing.assert_allclose(sample.alpha, sddot[:, None] * angle * axis, atol=1e-13)


@pytest.mark.parametrize("name", ["line", "circle", "waypoints"])
def test_oriented_rates_are_the_derivatives_and_the_end_is_held(name):
    """w from dR/dt R^T = [w]x numerically, alpha = dw/dt; after t_final all held."""
    source = _oriented_sources(R_START, R_END)[name]
    t = np.linspace(0.05, 1.95, 20)
    h = 1e-5
    sample, plus, minus = source.sample(t), source.sample(t + h), source.sample(t - h)
    R, R_plus, R_minus = (_matrices(x.quaternion) for x in (sample, plus, minus))
    skew = (R_plus - R_minus) / (2 * h) @ np.transpose(R, (0, 2, 1))
    w = np.stack([skew[:, 2, 1], skew[:, 0, 2], skew[:, 1, 0]], axis=1)
    np.testing.assert_allclose(w, sample.w, atol=1e-8)
    np.testing.assert_allclose((plus.w - minus.w) / (2 * h), sample.alpha, atol=1e-8)
    end = source.sample([2.0, 2.5, 40.0])
    np.testing.assert_array_equal(end.quaternion, np.tile(end.quaternion[0], (3, 1)))
    np.testing.assert_array_equal(end.w, 0.0)
    np.testing.assert_array_equal(end.alpha, 0.0)
    np.testing.assert_allclose(_matrices(end.quaternion)[0], R_END.matrix(), atol=1e-14)


def test_an_orientation_held_constant_and_the_ports_layout():
    line = StraightLineSource((0.1, 0.2, 0.3), (0.4, -0.2, 0.9), 2.0, R_start=R_START.matrix())
    sample = line.sample([0.0, 0.8, 3.0])
    np.testing.assert_allclose(_matrices(sample.quaternion), [R_START.matrix()] * 3, atol=1e-14)
    np.testing.assert_array_equal(sample.w, 0.0)
    np.testing.assert_array_equal(sample.alpha, 0.0)
    # desired_state = [p; quaternion; pdot; w], desired_acceleration = [pddot; alpha]
    source = _oriented_sources(R_START, R_END)["circle"]
    assert source.GetOutputPort("desired_state").size() == 2 * 2 + 7
    assert source.GetOutputPort("desired_acceleration").size() == 2 + 3
    context = source.CreateDefaultContext()
    context.SetTime(0.9)
    s = source.sample([0.9])
    np.testing.assert_array_equal(
        source.GetOutputPort("desired_state").Eval(context),
        np.concatenate([s.p[0], s.quaternion[0], s.pdot[0], s.w[0]]),
    )
    np.testing.assert_array_equal(
        source.GetOutputPort("desired_acceleration").Eval(context),
        np.concatenate([s.pddot[0], s.alpha[0]]),
    )
    # Position-only sources keep the old (p, pdot, pddot) return.
    assert len(paper_line().sample([1.0])) == 3 and not paper_line().has_orientation


def test_waypoints_turn_by_one_quintic_not_per_segment():
    source = _oriented_sources(R_START, R_END)["waypoints"]
    inner = source.times[1]
    sample = source.sample([inner])
    np.testing.assert_allclose(sample.pdot, 0.0, atol=1e-15)  # the point stops there
    assert np.linalg.norm(sample.w) > 0.1  # the rotation does not


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(R_start=np.eye(3) * 2.0), "R_start must be a rotation"),
        (dict(R_start=np.diag([1.0, 1.0, -1.0])), "R_start must be a rotation"),
        (dict(R_start=[0.0, 0.0, 0.0, 0.0]), "R_start must be a rotation"),
        (dict(R_start="up"), "R_start must be finite numbers .* or a RotationMatrix"),
        (dict(R_end=np.eye(3)), "R_end needs R_start"),
        (dict(R_start=np.eye(3), R_end=np.ones((3, 3))), "R_end must be a rotation"),
    ],
)
def test_bad_orientations(kwargs, message):
    with pytest.raises(FreeswingError, match=message):
        StraightLineSource((0.0, 0.0), (1.0, 1.0), 1.0, **kwargs)
