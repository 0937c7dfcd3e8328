"""Cartesian regions, path certification and the `regions` command."""

import json

import numpy as np
import pytest
from cli_helpers import assert_one_sentence, freeswing

from freeswing.analysis import certify_path, certify_source, region_map_for_arm
from freeswing.analysis.regions import RegionCache, merge_intervals, planar_chain_workspace
from freeswing.diagrams.arm import TABLES, ArmParameters, preset
from freeswing.systems.dynamics import FreeswingError
from freeswing.systems.trajectories import StraightLineSource, paper_circle, paper_line


def case1_closed_form(lengths):
    """Semi-singular radii of Case 1 (joint 3 passive) for thin rods, by hand.

    The passive rod's equation gives its angular acceleration from the
    acceleration a of its pivot: alpha = -(m3 Lc3 / I3) n.a = -3/(2 L3) n.a,
    so the tip accelerates by a - 3/2 (n.a) n, an invertible map of a. D is
    singular exactly when a is, i.e. at the kinematic singularities of
    links 1-2: sin q2 = 0. There the pivot is at L1 + L2 or |L1 - L2| from
    the base and the tip anywhere on a circle of radius L3 about it.
    """
    L1, L2, L3 = lengths
    bands = [(abs(d - L3), d + L3) for d in (L1 + L2, abs(L1 - L2))]
    return merge_intervals(*np.array(bands).T)


@pytest.mark.parametrize("table", ["I", "II", "III"])
def test_case1_regions_match_closed_form(table):
    region_map = region_map_for_arm(preset(table, 3))
    expected = case1_closed_form(TABLES[table][0])
    # A flagged cell reaches one step beyond the singular set (2 paddings of
    # tip motion) and is widened by one more padding.
    tol = 3 * region_map.radius_padding + 1e-9
    assert len(region_map.semi_singular) == len(expected)
    for (lo, hi), (lo_ref, hi_ref) in zip(region_map.semi_singular, expected, strict=True):
        # Conservative (never smaller than the truth), and no wider than the padding.
        assert lo_ref - tol <= lo <= lo_ref + 1e-12 or lo == region_map.workspace_radius[0]
        assert hi_ref - 1e-12 <= hi <= hi_ref + tol or hi == region_map.workspace_radius[1]


def test_case1_singular_set_is_independent_of_masses():
    params = ArmParameters(lengths=(1.2, 0.7, 0.9), masses=(2.0, 0.5, 1.5), passive=(3,))
    smap = region_map_for_arm(params, resolution_deg=2.0).singularity_map
    q2 = smap.joints[0].values
    rows = np.flatnonzero(smap.below_threshold.any(axis=1))
    np.testing.assert_allclose(np.abs(np.sin(q2[rows])), 0.0, atol=1e-12)
    # The sign changes are those across q2 = 0 and pi, nothing else.
    assert not (smap.singular_cells & ~smap.threshold_cells).any()
    assert np.all(smap.below_threshold[rows])


def test_table_iii_case1_has_no_nonsingular_region():
    region_map = region_map_for_arm(preset("III", 3))
    assert region_map.nonsingular == ()
    assert region_map.semi_singular == ((0.0, 3.0),)


def test_regions_differ_between_tables_and_cases():
    maps = {
        ("I", 3): region_map_for_arm(preset("I", 3)),
        ("II", 3): region_map_for_arm(preset("II", 3)),
        ("III", 3): region_map_for_arm(preset("III", 3)),
        ("I", 2): region_map_for_arm(preset("I", 2)),
        ("I", 1): region_map_for_arm(preset("I", 1)),
    }
    keys = list(maps)
    for i, a in enumerate(keys):
        for b in keys[i + 1 :]:
            na, nb = maps[a].nonsingular, maps[b].nonsingular
            differ = len(na) != len(nb) or not np.allclose(na, nb, atol=0.02)
            assert differ, (a, b, na, nb)


def test_equal_unit_links_have_a_nonsingular_disc_holding_both_paths():
    region_map = region_map_for_arm(preset("I", 3))
    ((lo, hi),) = region_map.nonsingular
    assert lo == 0.0 and 0.95 <= hi < 1.0  # closed form: [0, 1)
    for source in (paper_line(), paper_circle()):
        certificate = certify_source(region_map, source)
        assert certificate.certified, certificate.message
        assert certificate.nonsingular_interval == (lo, hi)
    line = certify_source(region_map, paper_line())
    assert line.radius_range[0] == pytest.approx(0.0, abs=1e-12)
    assert line.radius_range[1] == pytest.approx(np.sqrt(0.5))


def test_path_through_the_semi_singular_region_is_refused():
    region_map = region_map_for_arm(preset("I", 3))
    hi = region_map.nonsingular[0][1]
    source = StraightLineSource(start=(0.5, 0.0), end=(2.0, 0.5), t_final=5.0)
    certificate = certify_source(region_map, source, num_samples=2001)
    assert not certificate.certified
    # Independent reference: bisection for the time the radius reaches hi.
    t_lo, t_hi = 0.0, 5.0
    for _ in range(60):
        t_mid = 0.5 * (t_lo + t_hi)
        if np.linalg.norm(source.sample([t_mid])[0][0]) < hi:
            t_lo = t_mid
        else:
            t_hi = t_mid
    assert certificate.first_violation_time == pytest.approx(t_hi, abs=5.0 / 2000)
    assert certificate.first_violation_radius == pytest.approx(hi, abs=1e-3)
    assert certificate.first_violation_region == "semi-singular"
    x, y = certificate.first_violation_point
    assert f"t = {certificate.first_violation_time:.3f} s" in certificate.message
    assert f"({x:.3f}, {y:.3f}) m" in certificate.message
    assert certificate.message.count(". ") == 0  # one sentence


def test_segment_between_samples_is_checked():
    region_map = region_map_for_arm(preset("II", 3))
    ((lo, hi),) = region_map.nonsingular
    # Both samples are nonsingular, but the segment between passes the base.
    certificate = certify_path(region_map, [[1.5, 0.0], [-1.5, 0.0]], [0.0, 1.0])
    assert not certificate.certified
    assert certificate.first_violation_radius == pytest.approx(lo, abs=1e-6)
    assert certificate.first_violation_time == pytest.approx((1.5 - lo) / 3.0, abs=1e-6)


def test_chords_keep_a_margin_for_the_curve_between_samples():
    """A circle hugging the nonsingular bound: its samples are inside, but the
    curve between them may stray by the tolerance, which must then fit too."""
    from freeswing.systems.trajectories import CircleSource

    region_map = region_map_for_arm(preset("I", passive=3))
    bound = region_map.nonsingular[0][1]
    circle = CircleSource(center=(0.0, 0.0), radius=bound - 0.004, t_final=5.0)
    times = np.linspace(0, 5, 201)
    points = circle.sample(times)[0]
    assert certify_path(region_map, points, times).certified
    refused = certify_path(region_map, points, times, tolerance=0.01)
    assert not refused.certified
    assert refused.first_violation_index == 0
    # certify_source bounds the bulge by max|pddot| dt^2 / 8: tiny for 1001 samples
    assert certify_source(region_map, circle).certified
    with pytest.raises(FreeswingError, match="tolerance must be a length >= 0"):
        certify_path(region_map, points, times, tolerance=-1.0)


def test_unreachable_and_table_iii_paths_are_refused():
    certificate = certify_path(region_map_for_arm(preset("I", 3)), [[0.1, 0.0], [3.5, 0.0]])
    assert not certificate.certified
    cert3 = certify_source(region_map_for_arm(preset("III", 3)), paper_circle())
    assert not cert3.certified and cert3.first_violation_index == 0
    assert "no nonsingular region" in cert3.message


def test_certify_path_bad_input():
    region_map = region_map_for_arm(preset("I", 3))
    with pytest.raises(FreeswingError, match="shape"):
        certify_path(region_map, np.zeros((3, 3)))
    with pytest.raises(FreeswingError, match="finite"):
        certify_path(region_map, [[0.0, np.nan]])
    with pytest.raises(FreeswingError, match="2 points but 3 times"):
        certify_path(region_map, np.zeros((2, 2)), [0.0, 1.0, 2.0])


def test_region_map_cache_is_per_arm():
    cache = RegionCache()
    a = region_map_for_arm(preset("I", 3), cache=cache)
    assert region_map_for_arm(preset("I", 3, "vertical"), cache=cache) is a  # D has no gravity.
    assert region_map_for_arm(preset("I", 3), resolution_deg=2.0, cache=cache) is not a
    assert region_map_for_arm(preset("I", 3)) is not a  # no cache: no module-global one
    b = region_map_for_arm(preset("I", 3, lengths=(1.0, 1.0, 0.5)), cache=cache)
    assert b.nonsingular != a.nonsingular
    assert b.workspace_radius == planar_chain_workspace((1.0, 1.0, 0.5)) == (0.0, 2.5)
    assert planar_chain_workspace((0.5, 2.0, 0.5)) == (1.0, 3.0)


@pytest.mark.parametrize(
    "params, match",
    [
        (ArmParameters(lengths=(1, 1, 1), masses=(1, 1, 1), passive=()), "no passive joint"),
        (ArmParameters(lengths=(1, 1, 1), masses=(1, 1, 1), passive=(2, 3)), "r = 1"),
    ],
)
def test_region_map_bad_arm(params, match):
    with pytest.raises(FreeswingError, match=match):
        region_map_for_arm(params)


@pytest.mark.parametrize(
    "resolution, eps", [(0.0, 1e-7), (-2.0, 1e-7), (float("nan"), 1e-7), (1.0, -1.0)]
)
def test_region_map_bad_numbers(resolution, eps):
    with pytest.raises(FreeswingError):
        region_map_for_arm(preset("I", 3), resolution_deg=resolution, eps=eps)


@pytest.mark.parametrize(
    "argv, named",
    [
        (["--resolution", "0"], "0"),
        (["--resolution", "-3"], "-3"),
        (["--resolution", "nan"], "nan"),
        (["--resolution", "1e-6"], "max_samples"),
        (["--eps", "0"], "0"),
        (["--eps=-1e-7"], "-1e-07"),
        (["--lengths", "1", "1", "--masses", "1", "1", "--passive", "2"], "r = 1"),
        (["--passive", "4"], "4"),
    ],
)
def test_cli_bad_input(argv, named, tmp_path):
    out = tmp_path / "out"
    assert_one_sentence(freeswing("regions", *argv, "--out", out), named)
    assert not out.exists()


def test_cli_writes_figure_data_and_summary(tmp_path):
    out = tmp_path / "table2"
    result = freeswing(
        "regions", "--table", "II", "--resolution", "2", "--paths", "--out", out, "--quiet"
    )
    assert result.code == 0 and result.err == ""
    assert sorted(p.name for p in out.iterdir()) == [
        "data.csv",
        "data.npz",
        "figure.png",
        "figure.svg",
        "summary.json",
    ]
    summary = json.loads((out / "summary.json").read_text())
    expected = region_map_for_arm(preset("II", 3), resolution_deg=2.0)
    assert summary["nonsingular_radius_intervals"] == [list(x) for x in expected.nonsingular]
    assert summary["semi_singular_radius_intervals"] == [list(x) for x in expected.semi_singular]
    assert summary["workspace_radius"] == [0.0, 3.0]
    assert summary["sampled_joints"] == ["joint2", "joint3"]
    assert summary["samples"] == 180 * 180 and summary["resolution_deg"] == 2.0
    assert summary["eps"] == 1e-7 and summary["wall_seconds"] > 0
    assert summary["paths"]["circle"]["certified"] is False  # r = 0.5 is semi-singular.
    data = np.load(out / "data.npz")
    assert data["measure"].shape == (180, 180)
    np.testing.assert_array_equal(data["singular_cells"], expected.singularity_map.singular_cells)


def test_cli_reports_progress_unless_quiet(tmp_path):
    loud = freeswing("regions", "--resolution", "3.7", "--out", tmp_path / "a")
    assert loud.code == 0 and "regions: singularity map" in loud.err and "100%" in loud.err
    quiet = freeswing("regions", "--resolution", "3.9", "--quiet", "--out", tmp_path / "b")
    assert quiet.code == 0 and quiet.err == ""


def test_a_welded_urdf_arm_has_the_presets_regions(tmp_path):
    """The usual URDF pattern: a base link welded to the world, then the joints.

    The base joint sits on a body welded to the world, not on the world
    itself; it is still found invariant, and the regions equal the preset's.
    """
    from pydrake.multibody.parsing import Parser
    from pydrake.multibody.plant import MultibodyPlant

    from freeswing.analysis.regions import region_map_for_plant
    from freeswing.systems.dynamics import EndEffector

    (tmp_path / "arm.urdf").write_text(THREE_LINK_URDF)
    plant = MultibodyPlant(time_step=0.0)
    Parser(plant).AddModels(str(tmp_path / "arm.urdf"))
    plant.Finalize()
    ee = EndEffector(plant.GetFrameByName("link3"), [1.0, 0.0, 0.0], (0, 1))
    from_urdf = region_map_for_plant(plant, ee, resolution_deg=2.0)
    preset_map = region_map_for_arm(preset("I", 3), resolution_deg=2.0)
    assert [j.name for j in from_urdf.singularity_map.joints] == ["joint2", "joint3"]
    assert from_urdf.singularity_map.invariant_joints[0].name == "joint1"
    np.testing.assert_allclose(from_urdf.nonsingular, preset_map.nonsingular, atol=1e-9)


def _rod(name: str) -> str:
    # A uniform thin rod of 1 kg and 1 m along its link's x axis.
    return f"""
  <link name="{name}">
    <inertial>
      <origin xyz="0.5 0 0"/>
      <mass value="1"/>
      <inertia ixx="0" ixy="0" ixz="0" iyy="0.0833333333333333" iyz="0"
               izz="0.0833333333333333"/>
    </inertial>
  </link>"""


def _revolute(name: str, parent: str, child: str, x: float, actuated: bool) -> str:
    joint = f"""
  <joint name="{name}" type="continuous">
    <parent link="{parent}"/>
    <child link="{child}"/>
    <origin xyz="{x} 0 0"/>
    <axis xyz="0 0 1"/>
  </joint>"""
    if actuated:  # joint3 has no transmission: it is passive
        joint += f"""
  <transmission type="SimpleTransmission" name="{name}_trans">
    <actuator name="motor_{name}"/>
    <joint name="{name}"/>
    <mechanicalReduction>1</mechanicalReduction>
  </transmission>"""
    return joint


THREE_LINK_URDF = (
    '<?xml version="1.0"?>\n<robot name="three_link">\n  <link name="base_link"/>'
    + _rod("link1")
    + _rod("link2")
    + _rod("link3")
    + """
  <joint name="base_weld" type="fixed">
    <parent link="world"/>
    <child link="base_link"/>
  </joint>"""
    + _revolute("joint1", "base_link", "link1", 0.0, True)
    + _revolute("joint2", "link1", "link2", 1.0, True)
    + _revolute("joint3", "link2", "link3", 1.0, False)
    + "\n</robot>\n"
)
