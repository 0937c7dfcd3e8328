"""Every number the README states about a figure or a study, read from the committed data.

Each claim is a README fragment written from ``figures/`` (summary.json, data.csv,
results.csv): the test formats it from the data and finds it in the README, so a number
that drifts (new integrator defaults, a regenerated figure) fails here, naming the text
the README should say. The figure sections are then checked to hold no number that no
claim accounts for. The hold's periods are checked against the pendulum's closed form
from the committed CSV, the rest phase against its bound.
"""

import csv
import json
import math
import re
import subprocess
from pathlib import Path

import pytest
from pendulum_reference import pendulum_period

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()
FIGURES = ROOT / "figures"
PATHS = {
    7: "line, horizontal",
    8: "circle, horizontal",
    9: "line, vertical",
    10: "circle, vertical",
}


def summary(folder: str) -> dict:
    return json.loads((FIGURES / folder / "summary.json").read_text())


def rows(folder: str, name: str = "data.csv") -> list[dict]:
    with open(FIGURES / folder / name, newline="") as stream:
        return list(csv.DictReader(stream))


def number(row: dict, key: str) -> float:
    return float(row[key]) if row[key] not in ("", None) else math.nan


def section(title: str) -> str:
    start = README.index(title)
    end = README.find("\n### ", start + 1)
    stop = README.find("\n## ", start + 1)
    ends = [e for e in (end, stop) if e > 0]
    return README[start : min(ends) if ends else None]


def tracking_claims():
    for n, name in PATHS.items():
        s = summary(f"figure{n}")
        yield (
            f"| Fig. {n}, {name} | {s['max_tracking_error_m']:.1e} m | "
            f"{s['max_abs_torque_Nm']:.1f} N m | {s['q1_max_travel_turns']:.2f} turns |"
        ).replace("e-0", "e-")
    log = rows("figure9")
    peak = max(
        log, key=lambda r: max(abs(number(r, "tau_motor1_Nm")), abs(number(r, "tau_motor2_Nm")))
    )
    logged = max(abs(number(peak, "tau_motor1_Nm")), abs(number(peak, "tau_motor2_Nm")))
    yield (f"Figure 9: {logged:.1f} N m in the log, at t = {number(peak, 't_s'):.2f} s")
    yield f"q2 = {number(peak, 'q_joint2_rad'):.2f} rad"
    start = rows("study_start_pose", "results.csv")
    up = next(
        r
        for r in start
        if float(r["initial.passive_angle_deg"]) == 90.0
        and r["model.plane"] == "vertical"
        and "Line" in r["path"]
    )
    s9, s8 = summary("figure9"), summary("figure8")
    yield (
        f"the vertical line needs {float(up['max_abs_torque_Nm']):.1f} N m and turns the first "
        f"joint\n{float(up['q1_max_travel_turns']):.2f} times, against "
        f"{s9['max_abs_torque_Nm']:.1f} N m and {s9['q1_max_travel_turns']:.2f} turns hanging"
    )
    yield (
        f"turns the first joint {s8['q1_max_travel_turns']:.2f} times around, with peaks of "
        f"{s8['max_abs_torque_Nm']:.1f} N m"
    )


def _limit_text(entry) -> str:
    stop = re.search(r"(torque|joint-rate) bound at t = ([0-9.]+) s", entry["message"])
    return f"limit at {float(stop.group(2)):.2f} s (the {stop.group(1)} bound)"


def failure_claims():
    names = {
        "no_failure": "(i) no failure",
        "no_switch": "(ii) no switch",
        "brake": "(iii) brake",
        "switch": "(iv) detect, switch",
        "switch_plain": "(v) switch, K = 0 before",
    }
    for folder in ("failure_line", "failure_circle"):
        s = summary(folder)
        for variant, label in names.items():
            v = s["variants"][variant]
            if v["outcome"] == "limit":
                outcome = _limit_text(v)
            elif v["outcome"] == "tracking_lost":
                outcome = (
                    f"tracking_lost: a {v['max_tracking_error_m']:.1e} m transient, then converges"
                )
            else:
                outcome = v["outcome"]
            torque = v["max_abs_torque_Nm"]
            torque_text = f"{torque:.1e}" if torque >= 1e5 else f"{torque:.1f}"
            yield (
                f"| {label} | {outcome} | {v['max_tracking_error_m']:.1e} m | "
                f"{v['final_tracking_error_m']:.1e} m | {torque_text} N m |"
            )
        assert s["variants"]["switch"]["max_error_from_0_5_s_after_switch_m"] < 1e-5
    line, circle = summary("failure_line"), summary("failure_circle")
    yield (
        f"{1e3 * line['detection_delay_s']:.1f} ms (line) and "
        f"{1e3 * circle['detection_delay_s']:.1f} ms (circle) after it (threshold\n"
        f"{line['residual_threshold_Nm']:g} N m)"
    )
    yield f"with K = {line['null_space_damping_Nms_per_rad']:g} N m s/rad"
    plain, damped = line["variants"]["switch_plain"], line["variants"]["switch"]
    yield (
        f"joint 1 has turned to {plain['q1_at_failure_rad']:.2f} rad by the failure "
        f"({damped['q1_at_failure_rad']:.2f} rad with it), and the\nswitched run then peaks at "
        f"{plain['max_abs_torque_Nm']:.1f} N m"
    )


def hold_claims():
    hold, rest = summary("hold"), summary("rest")
    yield f"for {hold['hold_seconds']:g} s, the internal"
    yield f"Over the same {rest['hold_seconds']:g} s:"
    for n, name in PATHS.items():
        h = hold["runs"][f"figure{n}_hold"]
        yield (
            f"| Fig. {n} ({name}) | {h['peak_abs_torque_Nm']:.1f} N m | {h['period_s']:.3f} s | "
            f"{h['q1_travel_turns']:.2f} turns | {h['kinetic_energy_max_J']:.1f} J | "
            f"{h['peak_torque_growth']:.4f} |"
        )
        r = rest["runs"][f"figure{n}_rest"]
        yield (
            f"| Fig. {n} ({name}) | {r['time_to_rest_s']:.2f} s | "
            f"{r['passive_rate_at_end_rad_per_s']:.1e} rad/s | {r['max_tip_excursion_m']:.4f} m | "
            f"{r['peak_abs_torque_Nm']:.1f} N m ({h['peak_abs_torque_Nm']:.1f}) |"
        ).replace("e-0", "e-")
        assert r["max_tip_excursion_m"] <= r["max_tip_excursion_bound_m"]
        assert r["passive_rate_at_end_rad_per_s"] <= r["rest_tolerance_rad_per_s"]
    bound = rest["runs"]["figure9_rest"]["max_tip_excursion_bound_m"]
    yield f"(`hold.max_tip_excursion_m`, {bound:g} m)"
    yield f"excursion (bound {bound:g} m)"
    yield f"<= {rest['runs']['figure9_rest']['rest_tolerance_rad_per_s']:g} rad/s"
    # Figure 9's swing: its energy relative to going over the top, from the committed log.
    log = [r for r in rows("hold") if r["run"] == "figure9_hold" and r["link_rate_rad_per_s"]]
    theta, rate = number(log[0], "link_angle_rad"), number(log[0], "link_rate_rad_per_s")
    k = 3 * 9.81 / 1.0
    share = (0.5 * rate**2 - k * math.sin(theta) + k) / (2 * k)
    yield f"at {share:.3f} of the energy it needs to go over"


def beyond_claims():
    e = summary("error_dynamics")
    yield (f"the tip ({e['initial_error_m'][0]:g}, {e['initial_error_m'][1]:g}) m off the path")
    yield (
        f"to {e['max_deviation_from_exact_m']:.1e} m\n(accuracy 1e-8), "
        f"{e['error_at_0_5_s_m']:.1e} m at 0.5 s, at a cost of up to "
        f"{e['max_abs_torque_Nm']:.1f} N m"
    ).replace("e-0", "e-0")
    reach = summary("reach")
    f = reach["figures"]
    yield f"disc (r <= {reach['nonsingular_radius_m']:.3f} m, Figure 2)"
    yield (
        f"{f['figure7']['smallest_reach_m']:.3f}-{f['figure7']['largest_reach_m']:.3f} m on the\n"
        f"line (Figs. 7 and 9, which start at "
        f"{math.hypot(*f['figure7']['start_point_m']):.2f} m from the base), "
        f"{f['figure8']['smallest_reach_m']:.3f}-{f['figure8']['largest_reach_m']:.3f} m on the "
        "circle"
    )
    assert f["figure9"]["smallest_reach_m"] == f["figure7"]["smallest_reach_m"]
    inside = [r for r in rows("reach") if float(r["factor"]) == reach["inside_factor"]]
    beyond = [r for r in rows("reach") if float(r["factor"]) == reach["beyond_factor"]]
    per = ", ".join(
        str(sum(float(r["converged"]) == 1 for r in inside if int(float(r["figure"])) == n))
        for n in PATHS
    )
    yield (
        f"Simulated in {reach['directions']} directions at {reach['inside_factor']:g} of that "
        f"reach, every run converges\nwith the tip inside the disc (Figs. 7-10: {per} of "
        f"{reach['directions']})"
    )
    assert all(f[k]["inside_all_converged_in_disc"] for k in f)
    refused = {f[k]["beyond_outcomes"].get("refused", 0) for k in f}
    converged = {f[k]["beyond_converged"] for k in f}
    assert len(refused) == len(converged) == 1
    yield (
        f"At {reach['beyond_factor']:g} times it the tip\nleaves the certified disc: "
        f"{refused.pop()} of the {reach['directions']} starts cannot be reached at all and the "
        f"other {converged.pop()}\nstill converge"
    )
    torque = max(number(r, "max_abs_torque_Nm") for r in beyond if r["max_abs_torque_Nm"])
    yield f"at up to {torque:.0f} N m"
    off = summary("off_region")["radii"]
    a, b = off["1.2"], off["1.5"]
    yield f"circles of R = {list(off)[0]} m and {list(off)[1]} m"
    yield (f"at t = {a['exact_stop']['time_s']:.3f} s and {b['exact_stop']['time_s']:.3f} s")
    yield (
        f"torque passes {a['exact_max_abs_torque_Nm']:.1e} N m and "
        f"{b['exact_max_abs_torque_Nm']:.1e} N m between integrator steps (the 10 ms log shows\n"
        f"{a['exact_max_abs_logged_torque_Nm']:.0f} N m and "
        f"{b['exact_max_abs_logged_torque_Nm']:.0f} N m)"
    )
    yield (
        f"limited to {summary('off_region')['torque_limit_Nm']:g} N m it completes, bounded, "
        f"but loses the path by {a['damped_max_tracking_error_m']:.1f} m and\n"
        f"{b['damped_max_tracking_error_m']:.1f} m, mostly because its motors are saturated "
        f"{100 * a['damped_saturated_share']:.0f} % and {100 * b['damped_saturated_share']:.0f} "
        "% of the time"
    )


def region_claims():
    table = {
        2: "Fig. 2, Case 1 (joint 3 passive), Table I",
        3: "Fig. 3, Case 1, Table II",
        5: "Fig. 5, Case 2 (joint 2 passive), Table I",
        6: "Fig. 6, Case 3 (joint 1 passive), Table I",
    }
    for n, label in table.items():
        (lo, hi), *_ = summary(f"figure{n}")["nonsingular_radius_intervals"]
        yield f"| {label} | [{lo:.3f}, {hi:.3f}]" if lo else f"| {label} | [0, {hi:.3f}]"
    assert summary("figure4")["nonsingular_radius_intervals"] == []


def study_claims():
    start = rows("study_start_pose", "results.csv")

    def torque(plane, path, angle=None):
        return [
            float(r["max_abs_torque_Nm"])
            for r in start
            if r["model.plane"] == plane
            and path in r["path"]
            and (angle is None or float(r["initial.passive_angle_deg"]) == angle)
        ]

    up, down = torque("vertical", "Line", 90)[0], torque("vertical", "Line", 270)[0]
    yield (
        f"runs from {up:.1f} N m with the passive\nlink held up (90 deg) to {down:.1f} N m with "
        f"it hanging (270 deg): {down / up:.0f} times"
    )
    horizontal, vertical = torque("horizontal", "Circle"), torque("vertical", "Circle")
    yield (
        f"the circle needs {min(horizontal):.1f}-{max(horizontal):.1f} N m (horizontal) and "
        f"{min(vertical):.1f}-{max(vertical):.1f} N m\n(vertical)"
    )
    turns = [float(r["q1_max_travel_turns"]) for r in start]
    measure = [float(r["min_singularity_measure"]) for r in start]
    yield f"The first joint turns {min(turns):.2f} to {max(turns):.2f} times"
    yield f"(min det(D D^T) {min(measure):.3f}-{max(measure):.3f})"


def _joint(joint: str) -> str:
    return joint.removeprefix("panda_").removesuffix("_joint")


def real_arm_claims():
    p = summary("panda_pose")
    yield (
        f"position error {p['max_tracking_error_m']:.1e} m, orientation error "
        f"{p['max_orientation_error_rad']:.1e} rad"
    ).replace("e-0", "e-")
    ratios = p["torque_to_rating_per_actuator"]
    k = max(range(len(ratios)), key=lambda i: ratios[i])
    yield (
        f"largest |tau| / rating {p['max_torque_to_rating']:.3f} ({p['actuator_names'][k]}, "
        f"{p['max_abs_torque_per_actuator_Nm'][k]:.1f} of {p['torque_ratings_Nm'][k]:g} N m)"
    )
    yield f"every joint at least {p['min_joint_limit_margin_rad']:.2f} rad inside its URDF limits"
    study = summary("passive_joints")["studies"]
    j1 = study["panda_pose"]["rows"]["panda_joint1"]
    yield (
        f"smallest det(D D^T) {j1['min_singularity_measure']:.2e} "
        f"({j1['min_measure_to_start']:.2f} of its start)"
    )
    for name in ("panda_pose", "ur5_pointing"):
        for joint, r in study[name]["rows"].items():
            singular_start = r["start_singularity_measure"] <= 1e-7
            rel = "singular at the start" if singular_start else f"{r['min_measure_to_start']:.2g}"
            yield (
                f"| {_joint(joint)} | {r['outcome']} | {r['reached_s']:.2f} s | "
                f"{r['min_singularity_measure']:.1e} | {rel} | {r['max_torque_to_rating']:.2g} |"
            ).replace("e-0", "e-")
    u = summary("ur5_pointing")
    yield (
        f"position error {u['max_tracking_error_m']:.1e} m (the start's inverse kinematics; it\n"
        f"decays at once), pointing error {u['max_orientation_error_rad']:.1e} rad"
    ).replace("e-0", "e-")
    yield f"largest |tau| / rating {u['max_torque_to_rating']:.3f}"
    cases = summary("posture")["cases"]
    for case, laws in cases.items():
        before, now = laws.values()
        b_joint, n_joint = (
            _joint(before["largest_travel_joint"]),
            _joint(now["largest_travel_joint"]),
        )
        yield (
            f"| {case} | {before['largest_travel_rad']:.2f} rad ({b_joint}), "
            f"{before['max_tracking_error_m']:.1e} m, {before['max_torque_to_rating']:.2f} | "
            f"{now['largest_travel_rad']:.2f} rad ({n_joint}), "
            f"{now['max_tracking_error_m']:.1e} m, {now['max_torque_to_rating']:.2f} |"
        ).replace("e-0", "e-")
    healthy = cases["ur5_line, all six motors"]["null-space damping 5 N m s/rad (before)"]
    yield f"turned its wrist_1 by {healthy['largest_travel_rad']:.1f} rad on the 15 cm line"

    # The path each figure ran, from its committed scenario.
    panda = summary("panda_pose")["path_parameters"]
    length = math.dist(panda["start"], panda["end"])
    turn = panda["orientation"]["end_rpy_deg"][2] - panda["orientation"]["start_rpy_deg"][2]
    yield (
        f"moves {length:.2f} m along a line in the x-z plane and the hand turns {turn:g} degrees\n"
        f"about the vertical, in {panda['t_final']:g} s"
    )
    ur5 = summary("ur5_pointing")["path_parameters"]
    yield f"keep tool0 on a {math.dist(ur5['start'], ur5['end']):.2f} m line"
    yield f"(m = r = 5), in {ur5['t_final']:g} s"
    line = summary("ur5_line")["path_parameters"]
    yield f"on the {100 * math.dist(line['start'], line['end']):.0f} cm line"
    # The start's inverse kinematics is the largest error: it is the first sample's.
    for folder in ("panda_pose", "ur5_pointing"):
        first = rows(folder)[0]
        largest = summary(folder)["max_tracking_error_m"]
        assert float(first["tracking_error_m"]) == pytest.approx(largest, rel=1e-9)
    tail = [r for r in rows("panda_pose") if float(r["tracking_error_m"]) > 1e-12]
    yield f"gone within {math.ceil(10 * float(tail[-1]['t_s'])) / 10:g} s"
    from freeswing.diagrams.scenario import load_scenario

    study_base = load_scenario(FIGURES / "passive_joints" / "scenario_panda_pose.yaml")
    yield f"to the guard's bound ({study_base.guard.max_abs_torque_Nm:.0e} N m)".replace("e+0", "e")
    before = load_scenario(FIGURES / "posture" / "scenario_ur5_line_healthy_damping.yaml")
    yield f"the scenarios had ({before.controller.null_space_damping:g} N m s/rad)"
    posture = summary("posture")["cases"]
    healthy_now = [law for case, laws in posture.items() for name, law in laws.items()]
    assert all(law["max_tracking_error_m"] < 1e-6 for law in healthy_now[1::2])
    yield "every joint stays within 1 rad of its start"
    yield "the healthy arm tracks to better than 1e-6 m"
    assert all(law["max_torque_to_rating"] < 1 for law in healthy_now[1::2])
    assert all(
        law["largest_travel_rad"] < 1.0
        for case in posture.values()
        for name, law in case.items()
        if "posture" in name
    )


REAL_ARMS = {"panda_failure": ("Panda", "1 kHz"), "ur5_failure": ("UR5", "500 Hz")}
VARIANT_LABELS = {
    "no_failure": "(i) no failure",
    "no_switch": "(ii) no switch",
    "brake": "(iii) brake",
    "switch": "(iv) detect, switch",
}


def _e(x: float) -> str:
    """1.4e-03 -> 1.4e-3: the README's short scientific form."""
    return f"{x:.1e}".replace("e-0", "e-").replace("e+0", "e+")


def _stop_text(entry) -> str:
    """A motor_choice entry's outcome: completed (with its torque/rating) or where it stopped."""
    if entry["outcome"] == "completed":
        return f"completed, max tau/rating {entry['max_torque_to_rating_after_failure']:.2f}"
    return f"{entry['outcome']} at {entry['stop_time_s']:.3f} s"


def scenario_file(folder: str) -> dict:
    """A figure's committed scenario.yaml, as plain data."""
    from freeswing.diagrams.scenario import parse_yaml

    return parse_yaml((FIGURES / folder / "scenario.yaml").read_text())


def _short(x: float) -> str:
    """5e-4 and 1e-5 as the README writes them; 0.25 as it is."""
    return f"{x:.0e}".replace("e-0", "e-") if 0 < abs(x) < 0.01 else f"{x:g}"


def _rate(period: float) -> str:
    """0.001 -> "1 kHz", 0.002 -> "500 Hz"."""
    rate = 1.0 / period
    return f"{rate / 1000:g} kHz" if rate >= 1000 else f"{rate:g} Hz"


def real_failure_claims():
    """The failure on a real arm: README, "A motor fails on a real arm"."""
    for folder, (robot, rate) in REAL_ARMS.items():
        s = summary(folder)
        for actuator, entry in s["motor_choice"].items():
            yield (
                f"| {robot} | `{actuator}` | {abs(entry['torque_at_failure_Nm']):.2f} N m | "
                f"{_stop_text(entry)} |"
            )
        for variant, label in VARIANT_LABELS.items():
            v = s["variants"][variant]
            yield (
                f"| {robot}, {rate} | {label} | {v['outcome']} | "
                f"{_e(v['max_tracking_error_m'])} / {_e(v['final_tracking_error_m'])} m | "
                f"{_e(v['max_orientation_error_rad'])} / "
                f"{_e(v['final_orientation_error_rad'])} rad | {v['max_torque_to_rating']:.2f} |"
            )
        healthy = s["residual_peak_fraction_of_threshold_without_failure"]
        errors = [e["residual_peak_fraction_of_threshold"] for e in s["model_errors"].values()]
        assert list(s["model_errors"]) == ["masses x 0.95", "masses x 1.05"]
        yield f"| {robot} | {healthy:.2f} | {errors[0]:.2f} | {errors[1]:.2f} | no |"
        assert s["false_alarm"] is False and s["false_alarm_with_model_error"] is False
        assert not any(e["false_alarm"] for e in s["model_errors"].values())
        cells = []
        for label in ("continuous", "1 kHz", "500 Hz"):
            r = s["rates"][label]
            cells.append(
                f"{_e(r['max_tracking_error_m'])} / {_e(r['final_tracking_error_m'])} m, "
                f"{_e(r['final_orientation_error_rad'])} rad, {1e3 * r['detection_delay_s']:.1f} ms"
            )
            assert r["detected_actuator"] == s["failed_actuator"] and r["false_alarm"] is False
        yield f"| {robot} | " + " | ".join(cells) + " |"
    panda, ur5 = summary("panda_failure"), summary("ur5_failure")
    yield (
        f"a Franka Panda's {_rate(panda['controller_period_s'])}, a UR e-series arm's "
        f"{_rate(ur5['controller_period_s'])})"
    )
    panda_yaml, ur5_yaml = scenario_file("panda_failure"), scenario_file("ur5_failure")
    sensing = panda_yaml["sensing"]
    assert sensing["position_std"] == ur5_yaml["sensing"]["position_std"]
    assert sensing["velocity_std"] == ur5_yaml["sensing"]["velocity_std"]
    yield (
        f"(`sensing`: {_short(sensing['position_std'][0])} rad and "
        f"{_short(sensing['velocity_std'][0])} rad/s"
    )
    turn = panda_yaml["path"]["orientation"]
    yield f"turns {turn['end_rpy_deg'][2] - turn['start_rpy_deg'][2]:g} degrees about the vertical"
    tool = ur5_yaml["model"]["payload"]
    offset = math.hypot(*tool["center_of_mass"][:2])  # from the wrist_3 (tool0 z) axis
    yield (
        f"carries a {tool['mass']:g} kg tool whose\n  centre of mass sits {100 * offset:g} cm "
        "off the wrist_3 axis"
    )
    f = panda_yaml["failure"]
    assert all(ur5_yaml["failure"][k] == v for k, v in f.items() if k.startswith("threshold_"))
    yield (
        f"{_short(f['threshold_rating_fraction'])} x its rating + "
        f"{_short(f['threshold_load_fraction'])} x "
        f"|its commanded torque| (through the residual's lag) + {f['threshold_noise_sigmas']:g} "
        "x the"
    )
    scales = [e["mass_scale"] for e in panda["model_errors"].values()]
    assert scales == [1 - (scales[1] - 1), scales[1]]
    yield f"or every mass and inertia {100 * (scales[1] - 1):g} % off"
    yield (f"| arm | exact model | masses x {scales[0]:g} | masses x {scales[1]:g} | false alarm |")
    yield (
        f"names `{panda['detected_actuator']}` {1e3 * panda['detection_delay_s']:.1f} ms after "
        f"the failure and `{ur5['detected_actuator']}` {1e3 * ur5['detection_delay_s']:.1f} ms "
        "after it"
    )
    torque = panda["motor_choice"][panda["failed_actuator"]]["torque_at_failure_Nm"]
    yield f"brakes that turn with {abs(torque):.2f} N m"
    tool = ur5["motor_choice"][ur5["failed_actuator"]]["torque_at_failure_Nm"]
    yield f"its weight, {tool:.2f} N m, until"


CLAIMS = [
    *[("studies", c) for c in study_claims()],
    *[("tracking", c) for c in tracking_claims()],
    *[("failure", c) for c in failure_claims()],
    *[("hold", c) for c in hold_claims()],
    *[("beyond", c) for c in beyond_claims()],
    *[("regions", c) for c in region_claims()],
    *[("real_arms", c) for c in real_arm_claims()],
    *[("real_arms", c) for c in real_failure_claims()],
]


@pytest.mark.parametrize(
    "claim", [c for _, c in CLAIMS], ids=[f"{g}{i}" for i, (g, _) in enumerate(CLAIMS)]
)
def test_the_readme_states_what_the_committed_data_says(claim):
    assert claim in README, f"the README should say: {claim!r}"


# Numbers that are not results: figure and table names, the parameters a sentence sets.
STRUCTURE = [
    r"sqrt\(2 \+ 2 cos q3\)",
    r"theta3'' = 3 g cos\(theta3\) / L3 \(0 in",
    r"\(1 \+ sqrt\(Kp\) t\)",
    r"reaches 0,",
    r"!\[[^\]]*\]\([^)]*\)",
    r"`[^`]*`",
    r"Fig(ure)?s?\.? \d+(-\d+)?( and \d+)?",
    r"Table I+",
    r"\bjoint \d\b",
    r"\bjoints? \d( and \d)?",
    r"Case[- ]\d",
    r"Theorem 1",
    r"\(i+v?\)|\(iv\)|\(v\)",
    r"\bq\d\b|theta\d|L\d|\bm = \d|\br = \d|motor\d|1/2|D D\^T|2 pi|G = 0|e0|sqrt\(Kp\)",
    r"\b(\d+|one|two)-link\b|3-link|2-link",
    r"Property 1",
    r"0 and 180 deg|q2 = 0",
    r"45 degrees",
    r"1e-4 rad|1e-3 s|1e-5 m|1e-8\)|1e-3 rad/s|1e-8",
    r"t = 2 s|at 2 s|2 \+ 2 cos q3|sqrt\(2 \+ 2 cos q3\)|10 ms|0\.5 s|K = 0|r <= 0\.978",
    r"Property|RK4",
    r"\bUR5('s)?\b|panda_joint\d|\(?wrist_\d('s)?|tool0|M\^-1|\bJoint \d\b",
    # The failure on a real arm: names with digits, the rates' names, parameters of a sentence.
    r"more than 20 times the trapezoid's at 500 Hz",
    r"\bUR5('s)?\b|tool0|wrist_\d|6-D|6-joint|panda_joint\d",
    r"\b1 kHz\b|\b500 Hz\b|from 2 s on|away from 0|issue 17",
]


def _unclaimed(text: str) -> list[str]:
    for _, claim in CLAIMS:
        text = text.replace(claim, " ")
    for pattern in STRUCTURE:
        text = re.sub(pattern, " ", text)
    return re.findall(r"[^\s]*\d[^\s]*", text)


@pytest.mark.parametrize(
    "title",
    [
        "### Figures 7-10",
        "### Beyond the paper",
        "### Real arms: the Panda and the UR5",
        "### A motor fails on a real arm",
    ],
)
def test_no_number_in_the_figure_sections_is_left_unchecked(title):
    assert _unclaimed(section(title)) == []


def test_the_hold_periods_match_the_pendulums_closed_form_from_the_committed_log():
    log = rows("hold")
    hold = summary("hold")
    for name, entry in hold["runs"].items():
        samples = [r for r in log if r["run"] == name and r["link_rate_rad_per_s"]]
        plane = summary(f"{name.removesuffix('_hold')}")["plane"]
        g = 9.81 if plane == "vertical" else 0.0
        theta, rate = (
            number(samples[0], "link_angle_rad"),
            number(samples[0], "link_rate_rad_per_s"),
        )
        assert entry["period_s"] == pytest.approx(pendulum_period(theta, rate, g, 1.0), abs=1e-3)


def test_the_rest_phase_stays_within_its_bound_in_the_committed_log():
    rest = summary("rest")
    log = rows("rest")
    for name, entry in rest["runs"].items():
        samples = [r for r in log if r["run"] == name]
        end = samples[[number(r, "t_s") for r in samples].index(5.0)]
        after = [r for r in samples if number(r, "t_s") > 5.0]
        distance = [
            math.hypot(
                number(r, "tip_x_m") - number(end, "tip_x_m"),
                number(r, "tip_y_m") - number(end, "tip_y_m"),
            )
            for r in after
        ]
        assert max(distance) <= entry["max_tip_excursion_bound_m"] + 1e-9
        assert abs(number(after[-1], "link_rate_rad_per_s")) <= 1e-3


def test_every_figure_folder_has_its_data_and_the_folder_stays_small():
    for folder in sorted(p for p in FIGURES.iterdir() if p.is_dir()):
        names = {p.name for p in folder.iterdir()}
        assert {"summary.json", "figure.png"} <= names, folder.name
        assert names & {"data.csv", "results.csv"}, folder.name
        assert any(n.startswith("scenario") and n.endswith(".yaml") for n in names), folder.name
    tracked = subprocess.run(
        ["git", "ls-files", "-z", "figures"], cwd=ROOT, capture_output=True, check=False
    )
    files = [f for f in tracked.stdout.decode().split("\0") if f] if tracked.returncode == 0 else []
    if not files:
        pytest.skip("not a git checkout")
    size = sum((ROOT / f).stat().st_size for f in files if (ROOT / f).exists())
    assert size < 20e6
