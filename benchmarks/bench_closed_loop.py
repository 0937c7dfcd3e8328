"""Speed and joint accuracy of the closed loop, next to a scipy closed-form peer.

For each of the paper's four tracking scenarios (Table I, joint 3 passive; line and
circle, horizontal and vertical plane; 5 s) this prints, in one run:

1. Drake's integrators side by side: derivative evaluations, steps, CPU time, real-time
   ratio, the tip's largest distance from the path and the joints' largest difference
   from a tight reference over the whole run (logged every 10 ms). The reference is the
   closed-form planar model below integrated by scipy's DOP853 at rtol = atol = 1e-12,
   independent of Drake. The best setting per scenario is the one with the fewest
   evaluations that meets both bounds (tip <= 1e-6 m, joints <= 1e-4 rad).
2. The cost of one evaluation of the closed loop from a fresh time and state, next to
   its floor: the plant calls the controller needs plus the plant's own derivatives.
3. The summary table: the defaults of a run (``freeswing.runner.run``: real-time ratio,
   evaluations, us per evaluation, tip and joint error), the best Drake setting, and the
   scipy peer (the
   closed loop written with numpy, integrated by DOP853 at the loosest tolerance that
   meets the same bounds), and what the floor allows.

Real-time ratios are simulated seconds over process CPU seconds (less sensitive to other
load on a shared machine than wall time); per-call costs are CPU time per call.

Run: python benchmarks/bench_closed_loop.py [--quick] [--repeats N]
"""

import argparse
import dataclasses
import importlib.metadata
import platform
import time
from dataclasses import dataclass

import numpy as np
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.analysis import SimulatorConfig
from pydrake.systems.framework import DiagramBuilder
from scipy.integrate import solve_ivp

from freeswing.diagrams.arm import forward_kinematics, hanging_configuration, preset
from freeswing.diagrams.closed_loop import add_closed_loop
from freeswing.diagrams.scenario import (
    DEFAULT_ACCURACY,
    DEFAULT_INTEGRATOR,
    DEFAULT_MAX_STEP_SIZE,
)
from freeswing.diagrams.stepping import new_simulator
from freeswing.experiments.paper import paper_scenario
from freeswing.runner import run as run_scenario
from freeswing.systems import DecouplingEvaluator, paper_circle, paper_line
from freeswing.systems.controller import DEFAULT_KD, DEFAULT_KP

T_FINAL = 5.0
TIP_BOUND = 1e-6
JOINT_BOUND = 1e-4
REFERENCE_RTOL = 1e-12
SCENARIOS = [
    ("Fig. 7", "line", "horizontal"),
    ("Fig. 8", "circle", "horizontal"),
    ("Fig. 9", "line", "vertical"),
    ("Fig. 10", "circle", "vertical"),
]
SOURCES = {"line": paper_line, "circle": paper_circle}
PEER_TOLERANCES = [1e-5, 3e-6, 1e-6, 3e-7, 1e-7, 3e-8, 1e-8]
RUN_BUDGET_CPU_S = 20.0  # a setting that needs more is cut off and reported so


@dataclass(frozen=True)
class Setting:
    """One integrator configuration of Drake's Simulator."""

    scheme: str
    accuracy: float | None = None  # None: fixed steps (no error control)
    max_step: float = 0.1  # SimulatorConfig's default
    note: str = ""

    @property
    def label(self) -> str:
        if self.accuracy is None:
            return f"{self.scheme} fixed h {self.max_step * 1e3:g} ms"
        cap = f", h <= {self.max_step * 1e3:g} ms" if self.max_step < 0.1 else ""
        return f"{self.scheme} acc {self.accuracy:.0e}{cap}"

    def config(self) -> SimulatorConfig:
        if self.accuracy is None:
            return SimulatorConfig(
                integration_scheme=self.scheme, max_step_size=self.max_step, use_error_control=False
            )
        return SimulatorConfig(
            integration_scheme=self.scheme, accuracy=self.accuracy, max_step_size=self.max_step
        )


DEFAULT = Setting(DEFAULT_INTEGRATOR, DEFAULT_ACCURACY, DEFAULT_MAX_STEP_SIZE, "default")
EXPLICIT = [
    *(Setting("runge_kutta3", a) for a in (1e-5, 1e-6, 3e-7, 1e-7)),
    *(Setting("bogacki_shampine3", a) for a in (1e-8, 1e-9)),
    *(Setting("runge_kutta5", a) for a in (1e-7, 1e-8, 1e-9, 1e-10)),
    *(Setting("runge_kutta5", 1e-5, h) for h in (0.01, 0.005, 1 / 300, 0.0025, 0.002)),
    *(Setting("runge_kutta5", a, 0.0025) for a in (1e-7, 1e-8)),
]
# Implicit and first-order methods, tried on the easiest scenario only: they
# do not fit a smooth, non-stiff closed loop (many more evaluations, or the
# bounds missed) -- shown once, with the numbers that say so.
OTHERS = [
    Setting("radau3", 1e-6),
    Setting("implicit_euler", 1e-5),
    Setting("velocity_implicit_euler", 1e-5),
    Setting("semi_explicit_euler", None, 1e-4),
]
QUICK = [
    Setting("runge_kutta3", 1e-7),
    Setting("runge_kutta5", 1e-10),
    Setting("runge_kutta5", 1e-5, 0.01),
    Setting("runge_kutta5", 1e-5, 0.005),
    Setting("runge_kutta5", 1e-8, 0.0025),
]


def cpu_per_call(function, seconds=0.4, rounds=5):
    """Best-of-rounds process CPU time per call (us)."""
    best = np.inf
    for _ in range(rounds):
        count, start = 0, time.process_time()
        while time.process_time() - start < seconds / rounds:
            for _ in range(50):
                function()
            count += 50
        best = min(best, (time.process_time() - start) / count)
    return best * 1e6


# ---------------------------------------------------------------------------
# The peer: the closed loop of the planar thin-rod arm with numpy, scipy DOP853.
# ---------------------------------------------------------------------------


def quintic(t, t_final):
    tau = min(max(t, 0.0), t_final) / t_final
    return (
        tau**3 * (10 - 15 * tau + 6 * tau**2),
        30 * tau**2 * (1 - tau) ** 2 / t_final,
        60 * tau * (1 - tau) * (1 - 2 * tau) / t_final**2,
    )


def peer_path(name):
    """The paper's line or circle, written from its formulas."""
    if name == "line":
        start, delta = np.array([0.5, -0.5]), np.array([-1.0, 1.0])

        def line(t):
            s, sdot, sddot = quintic(t, T_FINAL)
            return start + s * delta, sdot * delta, sddot * delta

        return line

    def circle(t):
        s, sdot, sddot = quintic(t, T_FINAL)
        theta, w, a = 2 * np.pi * s, 2 * np.pi * sdot, 2 * np.pi * sddot
        radial, tangent = (
            np.array([np.cos(theta), np.sin(theta)]),
            np.array([-np.sin(theta), np.cos(theta)]),
        )
        return 0.5 * radial, 0.5 * w * tangent, 0.5 * (a * tangent - w * w * radial)

    return circle


class PeerClosedLoop:
    """x_dot = f(t, x) of the thin-rod chain under the paper's controller, closed form.

    Absolute angles phi = T q: M_phi = H o cos(phi_j - phi_k) + diag(I),
    bias (H o sin(phi_j - phi_k)) phi_dot^2, gravity -gamma_j g . (-sin, cos)(phi_j);
    M = T^T M_phi T. Then tau_a = D^-1 (v - b), D = J M^-1 B (r = m).
    """

    def __init__(self, params, path):
        L, m, n = np.array(params.lengths), np.array(params.masses), params.n
        lever = np.zeros((n, n))  # lever[i, j]: a_ij, centre of link i on link j's angle
        for i in range(n):
            lever[i, :i] = L[:i]
            lever[i, i] = L[i] / 2
        self.n, self.L = n, L
        self.H = (lever * m[:, None]).T @ lever
        self.gamma = m @ lever
        self.inertia = np.diag(m * L**2 / 12)
        self.T = np.tril(np.ones((n, n)))
        self.B = np.eye(n)[:, [j - 1 for j in params.active]]
        self.g = params.gravity_vector[:2]
        self.damping = np.array(params.damping)
        self.path = path
        self.evaluations = 0

    def __call__(self, t, x):
        self.evaluations += 1
        n, T, L = self.n, self.T, self.L
        q, v = x[:n], x[n:]
        phi, w = np.cumsum(q), np.cumsum(v)
        C, S = np.cos(phi), np.sin(phi)
        diff = phi[:, None] - phi[None, :]
        M = T.T @ (self.H * np.cos(diff) + self.inertia) @ T
        w2 = w * w
        F = T.T @ ((self.H * np.sin(diff)) @ w2 - self.gamma * (self.g[1] * C - self.g[0] * S))
        F += self.damping * v
        LC, LS = L * C, L * S
        J = np.vstack([-LS, LC]) @ T
        p_d, pdot_d, pddot_d = self.path(t)
        e = np.array([LC.sum(), LS.sum()]) - p_d
        v_cmd = pddot_d - DEFAULT_KD * (J @ v - pdot_d) - DEFAULT_KP * e
        X = np.linalg.solve(M, np.column_stack([self.B, F]))
        JX = J @ X
        b = -np.array([LC @ w2, LS @ w2]) - JX[:, -1]
        tau = np.linalg.solve(JX[:, :-1], v_cmd - b)
        return np.concatenate([v, X[:, :-1] @ tau - X[:, -1]])


def run_peer(params, path_name, q0, times, tolerance):
    loop = PeerClosedLoop(params, peer_path(path_name))
    start = time.process_time()
    solution = solve_ivp(
        loop,
        (0.0, T_FINAL),
        np.concatenate([q0, np.zeros(params.n)]),
        method="DOP853",
        rtol=tolerance,
        atol=tolerance,
        t_eval=times,
    )
    return solution.y[: params.n].T, loop.evaluations, time.process_time() - start


# ---------------------------------------------------------------------------
# Drake runs.
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class Built:
    """A closed loop built for timing: the diagram and its handles."""

    diagram: object
    loop: object

    @property
    def plant(self):
        return self.loop.plant


def build(path: str, plane: str) -> Built:
    builder = DiagramBuilder()
    loop = add_closed_loop(builder, paper_scenario(path, plane))
    return Built(builder.Build(), loop)


@dataclass
class Run:
    setting: Setting
    evaluations: int
    steps: int
    rejected: int
    cpu: float
    tip: float
    joints: float
    finished: bool = True

    @property
    def ok(self) -> bool:
        return self.finished and self.tip <= TIP_BOUND and self.joints <= JOINT_BOUND

    @property
    def realtime(self) -> float:
        return T_FINAL / self.cpu


def errors(params, source, times, q, reference):
    tip = forward_kinematics(params, q)[:, -1]
    tip_error = float(np.linalg.norm(tip - source.sample(times)[0], axis=1).max())
    joint_error = float(np.abs(np.angle(np.exp(1j * (q - reference)))).max())
    return tip_error, joint_error


def run_drake(scenario, setting: Setting) -> Run:
    """The closed loop alone under ``setting``, with the integrator's statistics and a budget."""
    params, source, tracking, q0, times, reference = scenario
    plant = tracking.plant
    simulator = new_simulator(tracking.diagram, plant, q0, None, setting.config())
    context = simulator.get_mutable_context()
    start = time.process_time()
    simulator.Initialize()
    finished = True
    for t in np.arange(0.25, T_FINAL + 1e-9, 0.25):
        simulator.AdvanceTo(min(t, T_FINAL))
        if time.process_time() - start > RUN_BUDGET_CPU_S:
            finished = False
            break
    cpu = time.process_time() - start
    integrator = simulator.get_integrator()
    log = tracking.loop.loggers["state"].FindLog(context)
    q = log.data()[: plant.num_positions()].T
    k = q.shape[0]
    tip_error, joint_error = errors(params, source, times[:k], q, reference[:k])
    return Run(
        setting,
        integrator.get_num_derivative_evaluations(),
        integrator.get_num_steps_taken(),
        integrator.get_num_step_shrinkages_from_error_control(),
        cpu,
        tip_error,
        joint_error,
        finished,
    )


def make_scenario(path, plane):
    params = preset("I", 3, plane)
    source = SOURCES[path]()
    q0 = hanging_configuration(params, source.start_point())
    tracking = build(path, plane)
    times = np.arange(int(round(T_FINAL / 0.01)) + 1) * 0.01
    reference, _, _ = run_peer(params, path, q0, times, REFERENCE_RTOL)
    looser, _, _ = run_peer(params, path, q0, times, 10 * REFERENCE_RTOL)
    self_check = float(np.abs(looser - reference).max())
    return (params, source, tracking, q0, times, reference), self_check


def print_run(run: Run, mark=""):
    flag = "ok" if run.ok else ("cut" if not run.finished else "--")
    print(
        f"  {run.setting.label:<40} {run.evaluations:>8,} {run.steps:>7,} {run.rejected:>5,} "
        f"{run.cpu:>7.2f} "
        f"{run.realtime:>6.1f}x {run.tip:>9.1e} {run.joints:>9.1e}  {flag} {mark}"
    )


def stale_after_restore() -> bool:
    """Drake 1.51's error control restores a rejected step's state without notice.

    IntegratorBase::StepOnceErrorControlledAtMost keeps a reference to the
    continuous state, and after a rejected step writes the saved state back
    through it (SetTime, then xc.SetFromVector): caches that depend on the
    state only -- the plant's kinematics -- are not invalidated, so the
    retried step's first derivative uses the rejected attempt's kinematics.
    Returns True when the derivative after such a restore is stale.
    """
    plant = build("line", "vertical").plant
    context = plant.CreateDefaultContext()
    plant.get_actuation_input_port().FixValue(context, np.zeros(plant.num_actuators()))
    x0 = np.array([0.3, 0.5, -0.4, 0.0, 0.0, 0.0])
    x1 = np.array([0.35, 0.45, -0.3, 0.1, 0.2, 0.3])
    state = context.get_mutable_continuous_state_vector()
    state.SetFromVector(x0)
    fresh = plant.EvalTimeDerivatives(context).CopyToVector()
    context.SetTimeAndContinuousState(0.01, x1)  # the attempt
    plant.EvalTimeDerivatives(context)
    context.SetTime(0.0)  # the restore
    state.SetFromVector(x0)
    return not np.allclose(plant.EvalTimeDerivatives(context).CopyToVector(), fresh)


# ---------------------------------------------------------------------------
# Cost per evaluation.
# ---------------------------------------------------------------------------


def evaluation_costs(path, plane):
    """CPU us per call from a fresh time and state, inside the closed-loop diagram."""
    params = preset("I", 3, plane)
    tracking = build(path, plane)
    diagram, plant = tracking.diagram, tracking.plant
    controller, source = tracking.loop.laws[0], tracking.loop.source
    context = diagram.CreateDefaultContext()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    controller_context = controller.GetMyContextFromRoot(context)
    source_context = source.GetMyContextFromRoot(context)
    q0 = hanging_configuration(params, source.start_point())
    states = [np.concatenate([q0, [0.4, -0.3, 0.8]]), np.concatenate([q0 + 1e-3, [0.4, -0.3, 0.8]])]
    times, flip = [1.3, 1.3001], [0]

    def fresh():
        flip[0] ^= 1
        context.SetTime(times[flip[0]])
        plant.SetPositionsAndVelocities(plant_context, states[flip[0]])

    derivatives = diagram.AllocateTimeDerivatives()
    actuation = controller.GetOutputPort("actuation")
    desired = source.GetOutputPort("desired_state"), source.GetOutputPort("desired_acceleration")
    base = cpu_per_call(fresh)
    costs = {
        "closed loop (diagram CalcTimeDerivatives)": cpu_per_call(
            lambda: (fresh(), diagram.CalcTimeDerivatives(context, derivatives))
        )
        - base,
        "controller actuation (its inputs included)": cpu_per_call(
            lambda: (fresh(), actuation.Eval(controller_context))
        )
        - base,
        "path source, both ports": cpu_per_call(
            lambda: (fresh(), desired[0].Eval(source_context), desired[1].Eval(source_context))
        )
        - base,
    }
    # The floor: the plant calls the controller needs, and the plant's own
    # derivatives, each from a fresh state, in a standalone plant context.
    standalone = plant.CreateDefaultContext()
    plant.get_actuation_input_port().FixValue(standalone, np.zeros(plant.num_actuators()))
    ee = tracking.loop.model.end_effector
    evaluator = DecouplingEvaluator(plant, ee)
    forces = evaluator.make_forces()
    world, kV = plant.world_frame(), JacobianWrtVariable.kV
    zero = np.zeros(plant.num_velocities())

    def fresh_plant():
        flip[0] ^= 1
        plant.SetPositionsAndVelocities(standalone, states[flip[0]])

    def plant_calls():
        plant.CalcMassMatrix(standalone)
        plant.CalcForceElementsContribution(standalone, forces)
        plant.CalcInverseDynamics(standalone, zero, forces)
        plant.CalcJacobianTranslationalVelocity(standalone, kV, ee.frame, ee.p_FE, world, world)
        plant.CalcBiasTranslationalAcceleration(standalone, kV, ee.frame, ee.p_FE, world, world)
        plant.CalcPointsPositions(standalone, ee.frame, ee.p_FE, world)

    base_plant = cpu_per_call(fresh_plant)
    floor_calls = cpu_per_call(lambda: (fresh_plant(), plant_calls())) - base_plant
    floor_derivatives = (
        cpu_per_call(lambda: (fresh_plant(), plant.EvalTimeDerivatives(standalone))) - base_plant
    )
    costs["controller's plant calls (M, F, J, Jdot v, p)"] = floor_calls
    costs["plant's own time derivatives"] = floor_derivatives
    costs["floor: plant calls + plant derivatives"] = floor_calls + floor_derivatives
    return costs


# ---------------------------------------------------------------------------


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="a few settings only")
    parser.add_argument("--repeats", type=int, default=3, help="timed runs of the defaults")
    args = parser.parse_args()
    settings = QUICK if args.quick else EXPLICIT
    print(
        f"drake {importlib.metadata.version('drake')}, python "
        f"{platform.python_version()}; 5 s per scenario; bounds: tip <= {TIP_BOUND:g} m, "
        f"joints <= {JOINT_BOUND:g} rad (max over the run, logged every 10 ms)"
    )
    print(
        f"defaults of a run: {DEFAULT.label}. Reference: closed-form planar model, "
        f"scipy DOP853 at rtol = atol = {REFERENCE_RTOL:g}."
    )

    if stale_after_restore():
        print(
            "Note: in this Drake a rejected step is retried from stale kinematics (the state\n"
            "is restored without invalidating state-only caches), so settings whose error\n"
            "control rejects steps ('rej.') can lose accuracy as the accuracy is tightened;\n"
            "the defaults reject none on these paths."
        )
    print("\n1. Drake's integrators (CPU time; x real time = 5 s / CPU s)")
    header = (
        f"  {'setting':<40} {'evals':>8} {'steps':>7} {'rej.':>5} {'cpu s':>7} {'x rt':>7} "
        f"{'tip m':>9} {'joints':>9}"
    )
    results = {}
    for figure, path, plane in SCENARIOS:
        scenario, self_check = make_scenario(path, plane)
        print(
            f"\n{figure}: {path}, {plane} plane "
            f"(reference vs itself at rtol {10 * REFERENCE_RTOL:g}: {self_check:.1e} rad)"
        )
        print(header)
        runs = [run_drake(scenario, s) for s in settings]
        if not args.quick and (path, plane) == ("line", "horizontal"):
            runs += [run_drake(scenario, s) for s in OTHERS]
        default_run = run_drake(scenario, DEFAULT)
        passing = [r for r in runs + [default_run] if r.ok]
        best = min(passing, key=lambda r: (r.evaluations, r.cpu)) if passing else None
        for run in runs:
            print_run(run, "<- best" if run is best else "")
        print_run(default_run, "<- default" + (", best" if default_run is best else ""))
        # The default, timed through a whole run (certification left out).
        cpu = []
        params, source, _, q0, times, reference = scenario
        for _ in range(args.repeats):
            skipped = dataclasses.replace(paper_scenario(path, plane), certify="skip")
            start = time.process_time()
            log = run_scenario(skipped).log
            cpu.append(time.process_time() - start)
        tip, joints = errors(params, source, log.times, log.q, reference)
        peer = None
        for tolerance in PEER_TOLERANCES:
            q_peer, evaluations, _ = run_peer(params, path, q0, times, tolerance)
            peer_tip = forward_kinematics(params, q_peer)[:, -1]
            peer_tip_error = np.linalg.norm(peer_tip - source.sample(times)[0], axis=1).max()
            peer_joints = float(np.abs(np.angle(np.exp(1j * (q_peer - reference)))).max())
            if peer_tip_error <= TIP_BOUND and peer_joints <= JOINT_BOUND:
                peer_cpu = min(
                    run_peer(params, path, q0, times, tolerance)[2] for _ in range(args.repeats)
                )
                peer = (tolerance, evaluations, peer_cpu, peer_tip_error, peer_joints)
                break
        results[figure] = dict(
            path=path,
            plane=plane,
            default=default_run,
            default_cpu=min(cpu),
            default_tip=tip,
            default_joints=joints,
            best=best,
            peer=peer,
        )
        if best is not None:
            why = "the fewest evaluations that meet both bounds (an evaluation costs the same in "
            why += "every explicit method)"
            if best.setting.max_step < 0.1 and best.rejected == 0:
                why += ";\n  the step cap, not the error control, sets the steps: no step is "
                why += "rejected, and 5th order pays off"
            print(f"  best: {best.setting.label}, {best.evaluations:,} evaluations: {why}")

    print("\n2. Cost of one closed-loop evaluation from a fresh time and state (CPU us/call)")
    costs = {(path, plane): evaluation_costs(path, plane) for _, path, plane in SCENARIOS[2:]}
    names = list(next(iter(costs.values())))
    print(f"  {'':<48}" + "".join(f"{p + ', ' + pl[:4] + '.':>16}" for p, pl in costs))
    for name in names:
        print(f"  {name:<48}" + "".join(f"{c[name]:>16.1f}" for c in costs.values()))
    for key, c in costs.items():
        ratio = (
            c["closed loop (diagram CalcTimeDerivatives)"]
            / c["floor: plant calls + plant derivatives"]
        )
        controller_ratio = (
            c["controller actuation (its inputs included)"]
            / c["controller's plant calls (M, F, J, Jdot v, p)"]
        )
        print(
            f"  {key[0]}, {key[1]}: closed loop / floor {ratio:.1f}x; controller / its plant "
            f"calls {controller_ratio:.1f}x"
        )

    print("\n3. Summary (the defaults timed through runner.run; CPU time)")
    print(
        f"  {'scenario':<24} {'x real time':>11} {'evals':>7} {'us/eval':>8} {'floor':>6} "
        f"{'tip m':>8} {'joints':>8} | {'best Drake':>10} | {'peer rtol':>9} {'evals':>6} "
        f"{'x rt':>6} | {'x rt at floor':>13}"
    )
    floor = np.mean([c["floor: plant calls + plant derivatives"] for c in costs.values()])
    for figure, r in results.items():
        d = r["default"]
        per_eval = r["default_cpu"] / d.evaluations * 1e6
        best = r["best"]
        best_text = f"{best.realtime:.1f}x" if best else "none"
        peer = r["peer"]
        peer_text = (
            f"{peer[0]:>9.0e} {peer[1]:>6,} {T_FINAL / peer[2]:>5.1f}x" if peer else f"{'none':>22}"
        )
        fewest = best.evaluations if best else d.evaluations
        at_floor = T_FINAL / (fewest * floor * 1e-6)
        print(
            f"  {figure + ' ' + r['path'] + ', ' + r['plane'][:4] + '.':<24} "
            f"{T_FINAL / r['default_cpu']:>10.1f}x {d.evaluations:>7,} {per_eval:>8.1f} "
            f"{floor:>6.1f} {r['default_tip']:>8.1e} {r['default_joints']:>8.1e} | "
            f"{best_text:>10} | {peer_text} | {at_floor:>12.1f}x"
        )
    print(
        "  us/eval: CPU of the whole run per derivative evaluation (integrator, logging and\n"
        "  publishing included); floor: plant calls + plant derivatives per evaluation;\n"
        "  'x rt at floor': the real-time ratio if the best setting's evaluations cost only\n"
        "  the floor -- no Python controller over pydrake can beat it with these integrators."
    )


if __name__ == "__main__":
    main()
