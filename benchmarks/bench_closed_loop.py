"""Speed and joint accuracy of the closed loop, next to a scipy closed-form peer.

For each of the paper's four tracking scenarios (Table I, joint 3 passive; line and
circle, horizontal and vertical plane; 5 s) this prints, in one run:

1. Drake's integrators side by side: derivative evaluations, steps, rejected steps, CPU
   time, real-time ratio, the tip's largest distance from the path and the joints'
   largest difference from a tight reference over the whole run (logged every 10 ms).
   The reference is the closed-form planar model below integrated by scipy's DOP853 at
   rtol = atol = 1e-12, independent of Drake. The best setting per scenario is the one
   with the fewest evaluations that meets both bounds (tip <= 1e-6 m, joints <= 1e-4
   rad), and the best setting for all four at once is what the defaults should be.
2. Rejected steps: the same setting with the plant's caching on and off (Drake 1.51's
   runge_kutta5 retries a rejected step from the rejected attempt's kinematics).
3. The cost of one evaluation of the closed loop from a fresh time and state, next to
   its floor: the plant calls the controller needs plus the plant's own derivatives.
4. The summary table: the defaults of a run (``freeswing.runner.run``, the step
   monitor, guards, torque peak and loggers included: real-time ratio, evaluations, us
   per evaluation next to the bare closed-loop diagram's, tip and joint error), the best
   Drake setting, and the scipy peer (the closed loop written with numpy, integrated by
   DOP853 at the loosest tolerance that meets the same bounds), and what the floor allows.
5. Real arms (the UR5 and the Panda, with the ``robots`` extra): the cost per evaluation
   and its floor where the matrices are larger, and the defaults' run.

Real-time ratios are simulated seconds over process CPU seconds (less sensitive to other
load on a shared machine than wall time); per-call costs are CPU time per call, the best
of many short rounds.

Run: python benchmarks/bench_closed_loop.py [--quick] [--repeats N]
"""

import argparse
import dataclasses
import importlib.metadata
import os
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
    SimulatorSettings,
)
from freeswing.diagrams.stepping import new_simulator
from freeswing.experiments.paper import paper_scenario
from freeswing.runner import run as run_scenario
from freeswing.systems import paper_circle, paper_line
from freeswing.systems.controller import DEFAULT_KD, DEFAULT_KP

DEFAULT_ERROR_CONTROL = SimulatorSettings().use_error_control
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


DEFAULT = Setting(
    DEFAULT_INTEGRATOR,
    DEFAULT_ACCURACY if DEFAULT_ERROR_CONTROL else None,
    DEFAULT_MAX_STEP_SIZE,
    "default",
)
# Candidates for the defaults: Runge-Kutta 5 whose steps the cap sets (no step
# rejected), with and without error control, about the largest cap that meets
# both bounds on all four scenarios (the vertical line is the binding one). The
# loggers' 10 ms samples end steps, so a cap takes ceil(10 ms / cap) steps per
# sample; 2.6 ms takes four where 2.5 ms sometimes took a fifth, a sliver.
CAPPED = [
    *(Setting("runge_kutta5", 1e-5, h) for h in (0.01, 0.005, 1 / 300, 0.003, 0.0026, 0.0025)),
    *(Setting("runge_kutta5", None, h) for h in (1 / 300, 0.003, 0.0025)),
]
EXPLICIT = [
    *(Setting("runge_kutta3", a) for a in (1e-5, 1e-6, 3e-7, 1e-7)),
    *(Setting("bogacki_shampine3", a) for a in (1e-8, 1e-9)),
    *(Setting("runge_kutta5", a) for a in (1e-7, 1e-8, 1e-9, 1e-10)),
    *CAPPED,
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
    Setting("runge_kutta5", 1e-8, 0.0025),
    *CAPPED,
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


def run_drake(scenario, setting: Setting, caching: bool = True) -> Run:
    """The closed loop alone under ``setting``, with the integrator's statistics and a budget.

    ``caching`` False disables the Context's caching: every value is computed afresh
    at every evaluation, so a rejected step cannot be retried from stale values.
    """
    params, source, tracking, q0, times, reference = scenario
    plant = tracking.plant
    simulator = new_simulator(tracking.diagram, plant, q0, None, setting.config())
    context = simulator.get_mutable_context()
    if not caching:
        context.DisableCaching()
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
    state only -- the plant's kinematics, its state output port -- are not
    invalidated. runge_kutta5 ends every attempt by evaluating the derivative
    at the attempt's end (its first-same-as-last stage), so those caches hold
    the rejected end state and the retry's first stage uses them; runge_kutta3
    ends its attempt by marking the state changed, so it is not affected.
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


def law_plant_calls(plant, end_effector):
    """The plant calls the controller's evaluator makes per state, for its task kind.

    A position task: M, the force elements and the inverse dynamics (F), the
    point's translational Jacobian and bias acceleration, and its position. A
    pointing or pose task: M, F, the frame's pose, the spatial Jacobian and bias.
    """
    from pydrake.multibody.tree import MultibodyForces

    forces = MultibodyForces(plant)
    world, kV = plant.world_frame(), JacobianWrtVariable.kV
    zero = np.zeros(plant.num_velocities())
    frame, p_FE = end_effector.frame, end_effector.p_FE

    if getattr(end_effector, "kind", "position") == "position":

        def calls(context):
            plant.CalcMassMatrix(context)
            plant.CalcForceElementsContribution(context, forces)
            plant.CalcInverseDynamics(context, zero, forces)
            plant.CalcJacobianTranslationalVelocity(context, kV, frame, p_FE, world, world)
            plant.CalcBiasTranslationalAcceleration(context, kV, frame, p_FE, world, world)
            plant.CalcPointsPositions(context, frame, p_FE, world)

        return calls

    def calls(context):
        plant.CalcMassMatrix(context)
        plant.CalcForceElementsContribution(context, forces)
        plant.CalcInverseDynamics(context, zero, forces)
        frame.CalcPoseInWorld(context)
        plant.CalcJacobianSpatialVelocity(context, kV, frame, p_FE, world, world)
        plant.CalcBiasSpatialAcceleration(context, kV, frame, p_FE, world, world)

    return calls


def precise_cpu_per_call(function):
    """cpu_per_call with many short rounds: the best round shows the least interference."""
    return cpu_per_call(function, seconds=0.6, rounds=30)


CONTROLLER = "controller actuation (its inputs included)"
ALONE = "controller alone (less its path source)"
PLANT_CALLS = "controller's plant calls (its evaluator's)"
FLOOR = "floor: plant calls + plant derivatives"
LOOP = "closed loop (diagram CalcTimeDerivatives)"


def evaluation_costs(scenario):
    """CPU us per call from a fresh time and state, inside the closed-loop diagram."""
    from freeswing.diagrams.initial import initial_state

    builder = DiagramBuilder()
    loop = add_closed_loop(builder, scenario)
    diagram = builder.Build()
    plant = loop.plant
    controller, source = loop.laws[0], loop.source
    context = diagram.CreateDefaultContext()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    controller_context = controller.GetMyContextFromRoot(context)
    source_context = source.GetMyContextFromRoot(context)
    rotation = source.start_rotation() if hasattr(source, "start_rotation") else None
    q0 = initial_state(
        scenario, loop.model, source.start_point(), None if rotation is None else rotation.matrix()
    )[0]
    nv = plant.num_velocities()
    v = 0.3 * np.cos(np.arange(nv) + 1.0)
    states = [np.concatenate([q0, v]), np.concatenate([q0 + 1e-3, v])]
    times, flip = [1.3, 1.3001], [0]

    def fresh():
        flip[0] ^= 1
        context.SetTime(times[flip[0]])
        plant.SetPositionsAndVelocities(plant_context, states[flip[0]])

    def fresh_time():
        flip[0] ^= 1
        context.SetTime(times[flip[0]])

    derivatives = diagram.AllocateTimeDerivatives()
    actuation = controller.GetOutputPort("actuation")
    desired = source.GetOutputPort("desired_state"), source.GetOutputPort("desired_acceleration")
    base, base_time = precise_cpu_per_call(fresh), precise_cpu_per_call(fresh_time)
    costs = {
        LOOP: precise_cpu_per_call(
            lambda: (fresh(), diagram.CalcTimeDerivatives(context, derivatives))
        )
        - base,
        CONTROLLER: precise_cpu_per_call(lambda: (fresh(), actuation.Eval(controller_context)))
        - base,
        "path source, both ports": precise_cpu_per_call(
            lambda: (fresh_time(), desired[0].Eval(source_context), desired[1].Eval(source_context))
        )
        - base_time,
        "controller at a new time only (monitor, loggers)": precise_cpu_per_call(
            lambda: (fresh_time(), actuation.Eval(controller_context))
        )
        - base_time,
    }
    costs[ALONE] = costs[CONTROLLER] - costs["path source, both ports"]
    # The floor: the plant calls the controller needs, and the plant's own
    # derivatives, each from a fresh state, in a standalone plant context.
    standalone = plant.CreateDefaultContext()
    plant.get_actuation_input_port().FixValue(standalone, np.zeros(plant.num_actuators()))
    calls = law_plant_calls(plant, loop.control.end_effector)

    def fresh_plant():
        flip[0] ^= 1
        plant.SetPositionsAndVelocities(standalone, states[flip[0]])

    base_plant = precise_cpu_per_call(fresh_plant)
    floor_calls = precise_cpu_per_call(lambda: (fresh_plant(), calls(standalone))) - base_plant
    floor_derivatives = (
        precise_cpu_per_call(lambda: (fresh_plant(), plant.EvalTimeDerivatives(standalone)))
        - base_plant
    )
    costs[PLANT_CALLS] = floor_calls
    costs["plant's own time derivatives"] = floor_derivatives
    costs[FLOOR] = floor_calls + floor_derivatives
    return costs


def print_costs(costs: dict):
    """The cost table (one column per scenario) and its ratios."""
    names = list(next(iter(costs.values())))
    print(f"  {'':<50}" + "".join(f"{label:>16}" for label in costs))
    for name in names:
        print(f"  {name:<50}" + "".join(f"{c[name]:>16.1f}" for c in costs.values()))
    for label, c in costs.items():
        print(
            f"  {label}: closed loop / floor {c[LOOP] / c[FLOOR]:.1f}x; controller / its plant "
            f"calls {c[CONTROLLER] / c[PLANT_CALLS]:.2f}x (alone: {c[ALONE] / c[PLANT_CALLS]:.2f}x)"
        )


# ---------------------------------------------------------------------------
# Real arms.
# ---------------------------------------------------------------------------

# The real-arm scenarios of tests/test_robots.py (oriented_scenario), used where
# package/data does not ship them.
_REAL_ARM_YAML = {
    "ur5_pointing": (
        "model: !ModelFile {file: package://example-robot-data/robots/ur_description/urdf/"
        "ur5_robot.urdf, package_map: {example-robot-data: pip:example-robot-data}, "
        "passive_joints: [wrist_3_joint], end_effector_frame: tool0, axes: xyz, task: pointing}\n"
        "path: {start: [0.45, -0.15, 0.35], end: [0.45, 0.15, 0.55], t_final: 4.0, "
        "orientation: {start_rpy_deg: [180, 0, 0]}}\n"
        "initial: {rule: ik, seed: [0.0, -1.57, 1.57, -1.57, -1.57, 0.0]}\n"
    ),
    "panda_pose": (
        "model: !ModelFile {file: package://example-robot-data/robots/panda_description/urdf/"
        "panda.urdf, package_map: {example-robot-data: pip:example-robot-data}, "
        "base_frame: panda_link0, actuators: from_limits, locked_joints: "
        "{panda_finger_joint1: 0.02, panda_finger_joint2: 0.02}, passive_joints: "
        "[panda_joint1], end_effector_frame: panda_hand_tcp, axes: xyz, task: pose}\n"
        "path: {start: [0.30, 0.0, 0.55], end: [0.50, 0.0, 0.40], t_final: 3.0, "
        "orientation: {start_rpy_deg: [180, 0, 0], end_rpy_deg: [180, 0, 25]}}\n"
        "initial: {rule: ik, seed: [0.0, -0.750, 0.0, -2.168, 0.0, 1.418, 0.785]}\n"
    ),
}
REAL_ARMS = ["ur5_line", "ur5_pointing", "panda_pose"]


def real_arm_scenario(name):
    """A shipped scenario by name, else the test's; certification skipped (not timed)."""
    from freeswing.diagrams.scenario import (
        scenario_from_yaml,
        shipped_scenario,
        shipped_scenario_names,
    )

    if name in shipped_scenario_names():
        scenario = shipped_scenario(name)
    else:
        scenario = scenario_from_yaml(f"name: {name}\n{_REAL_ARM_YAML[name]}")
    return dataclasses.replace(scenario, certify="skip")


def robots_installed() -> bool:
    try:
        importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        return False
    return True


def timed_run(scenario):
    """(CPU seconds of runner.run, its summary, the Run)."""
    start = time.process_time()
    result = run_scenario(scenario)
    return time.process_time() - start, result.summary, result


def run_and_bare(scenario, repeats):
    """runner.run and the bare diagram timed in turn, the best of each: (run CPU s, its
    summary with the best simulation_cpu_seconds, the Run, bare CPU s, evaluations)."""
    runs, bares = [], []
    for _ in range(repeats):
        runs.append(timed_run(scenario))
        bares.append(bare_run(scenario))
    simulation = min(r[1]["timings"].get("simulation_cpu_seconds", np.nan) for r in runs)
    summary = dict(runs[-1][1], simulation_cpu_seconds=simulation)
    bare_cpu, evaluations, _ = min(bares)
    return min(r[0] for r in runs), summary, runs[-1][2], bare_cpu, evaluations


def bare_run(scenario):
    """(CPU seconds, evaluations, steps) of the bare closed-loop diagram at the scenario's
    settings: Initialize and one AdvanceTo, no monitor, nothing built or summarized."""
    from freeswing.diagrams.initial import initial_state

    builder = DiagramBuilder()
    loop = add_closed_loop(builder, scenario)
    diagram = builder.Build()
    rotation = loop.source.start_rotation() if hasattr(loop.source, "start_rotation") else None
    q0, v0, _ = initial_state(
        scenario,
        loop.model,
        loop.source.start_point(),
        None if rotation is None else rotation.matrix(),
    )
    simulator = new_simulator(diagram, loop.plant, q0, v0, scenario.simulator.simulator_config())
    start = time.process_time()
    simulator.Initialize()
    simulator.AdvanceTo(scenario.duration)
    cpu = time.process_time() - start
    integrator = simulator.get_integrator()
    return cpu, integrator.get_num_derivative_evaluations(), integrator.get_num_steps_taken()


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
    print(f"load average at the start: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")

    print("\n1. Drake's integrators (CPU time; x real time = 5 s / CPU s)")
    header = (
        f"  {'setting':<40} {'evals':>8} {'steps':>7} {'rej.':>5} {'cpu s':>7} {'x rt':>7} "
        f"{'tip m':>9} {'joints':>9}"
    )
    results, passing_everywhere, scenarios = {}, {}, {}
    for figure, path, plane in SCENARIOS:
        scenario, self_check = make_scenario(path, plane)
        scenarios[figure] = scenario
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
            passing_everywhere.setdefault(run.setting, []).append(run)
        print_run(default_run, "<- default" + (", best" if default_run is best else ""))
        # The default, timed through a whole run (certification left out).
        params, source, _, q0, times, reference = scenario
        skipped = dataclasses.replace(paper_scenario(path, plane), certify="skip")
        run_cpu, summary, result, bare_cpu, _ = run_and_bare(skipped, args.repeats)
        tip, joints = errors(params, source, result.log.times, result.log.q, reference)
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
            default_cpu=run_cpu,
            simulation_cpu=summary.get("simulation_cpu_seconds", np.nan),
            bare_cpu=bare_cpu,
            default_steps=summary.get("integrator_steps"),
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

    # The defaults keep error control (near a singularity or a failure the step must be
    # able to shrink): among the error-controlled settings that meet both bounds on all
    # four, the fewest evaluations (the most of any scenario); ties within 0.2 % go to
    # the smaller joint error.
    everywhere = [
        (max(r.evaluations for r in runs), max(r.joints for r in runs), setting)
        for setting, runs in passing_everywhere.items()
        if len(runs) == len(SCENARIOS) and all(r.ok for r in runs)
    ]
    controlled = [item for item in everywhere if item[2].accuracy is not None]
    if controlled:
        fewest = min(item[0] for item in controlled)
        evaluations, joints, setting = min(
            (item for item in controlled if item[0] <= 1.002 * fewest), key=lambda item: item[1]
        )
        print(
            f"\nThe fewest evaluations that meet both bounds on all four scenarios, error "
            f"control on: {setting.label} ({evaluations:,} at most, joints {joints:.1e} rad); "
            f"the defaults: {DEFAULT.label}"
        )
        for evaluations, joints, setting in sorted(everywhere, key=lambda item: item[:2])[:4]:
            print(f"  {setting.label:<40} {evaluations:>8,} evaluations, joints {joints:.1e} rad")

    print("\n2. Rejected steps, Fig. 9: the same setting with the Context's caching on and off")
    stale = stale_after_restore()
    print(
        "  (a derivative evaluated after Drake's restore of a rejected step is "
        + ("STALE" if stale else "fresh")
        + " in this Drake)"
    )
    print(header)
    for setting in (Setting("runge_kutta5", 1e-8, 0.0025), Setting("runge_kutta3", 1e-7)):
        for caching in (True, False):
            run = run_drake(scenarios["Fig. 9"], setting, caching=caching)
            print_run(run, "caching on" if caching else "caching off")
    print(
        "  runge_kutta5 retries a rejected step from the rejected attempt's kinematics (its\n"
        "  caches, valid at the attempt's end, survive the restore), so its rejections cost\n"
        "  accuracy; with caching off the same setting rejects fewer steps and meets the\n"
        "  bounds. runge_kutta3 is unaffected (identical rows). The defaults avoid it: their\n"
        "  step cap sets every step (no step rejected on these paths), and a run's summary\n"
        "  counts the rejected steps (integrator_rejected_steps) with a note when there are any."
    )

    print("\n3. Cost of one closed-loop evaluation from a fresh time and state (CPU us/call)")
    costs = {
        f"{path}, {plane[:4]}.": evaluation_costs(paper_scenario(path, plane))
        for _, path, plane in SCENARIOS[2:]
    }
    print_costs(costs)

    print("\n4. Summary (the defaults timed through runner.run; CPU time)")
    print(
        f"  {'scenario':<22} {'x rt':>6} {'evals':>6} {'us/eval':>7} {'sim.':>5} {'bare':>5} "
        f"{'sim/bare':>8} {'run/bare':>8} "
        f"{'tip m':>8} {'joints':>8} | {'best Drake':>10} | {'peer rtol':>9} {'evals':>6} "
        f"{'x rt':>6} | {'vs peer':>7} | {'x rt at floor':>13}"
    )
    floor = np.mean([c[FLOOR] for c in costs.values()])
    for figure, r in results.items():
        d = r["default"]
        per_eval = r["default_cpu"] / d.evaluations * 1e6
        bare = r["bare_cpu"] / d.evaluations * 1e6
        simulation = r["simulation_cpu"] / d.evaluations * 1e6
        best = r["best"]
        best_text = f"{best.realtime:.1f}x" if best else "none"
        peer = r["peer"]
        peer_text = (
            f"{peer[0]:>9.0e} {peer[1]:>6,} {T_FINAL / peer[2]:>5.1f}x" if peer else f"{'none':>22}"
        )
        versus = f"{peer[2] / r['default_cpu']:>6.2f}x" if peer else f"{'-':>7}"
        fewest = best.evaluations if best else d.evaluations
        at_floor = T_FINAL / (fewest * floor * 1e-6)
        print(
            f"  {figure + ' ' + r['path'] + ', ' + r['plane'][:4] + '.':<22} "
            f"{T_FINAL / r['default_cpu']:>5.1f}x {d.evaluations:>6,} {per_eval:>7.1f} "
            f"{simulation:>5.1f} {bare:>5.1f} {simulation / bare:>7.2f}x {per_eval / bare:>7.2f}x "
            f"{r['default_tip']:>8.1e} {r['default_joints']:>8.1e} | "
            f"{best_text:>10} | {peer_text} | {versus} | {at_floor:>12.1f}x"
        )
        if r["default_steps"] is not None and r["default_steps"] != d.steps:
            print(f"    (the run took {r['default_steps']:,} steps, the bare diagram {d.steps:,})")
    print(
        "  us/eval: CPU of the whole runner.run per derivative evaluation (building, the initial\n"
        "  state, the step monitor, guards, torque peak, loggers and the summary included);\n"
        "  sim.: its simulation alone (the summary's timings.simulation_cpu_seconds: monitor,\n"
        "  guards, torque peak and loggers included); bare: the same diagram's Initialize and\n"
        "  AdvanceTo with nothing else; vs peer: the peer's CPU\n"
        "  over the run's (>= 1: freeswing ahead); floor: plant calls + plant derivatives per\n"
        "  evaluation; 'x rt at floor': the real-time ratio if the best setting's evaluations\n"
        "  cost only the floor."
    )

    print("\n5. Real arms: cost per evaluation (CPU us/call) and the defaults' run")
    if not robots_installed():
        print("  skipped: example-robot-data is not installed (pip install 'freeswing[robots]')")
        return
    arms = {name: real_arm_scenario(name) for name in REAL_ARMS}
    print_costs({name: evaluation_costs(scenario) for name, scenario in arms.items()})
    print(
        f"\n  {'scenario':<14} {'kind':<9} {'n':>2} {'m':>2} {'r':>2} {'sim s':>5} {'x rt':>6} "
        f"{'evals':>7} {'us/eval':>7} {'sim.':>6} {'bare':>6} {'sim/bare':>8} {'run/bare':>8} "
        f"{'outcome':>10}"
    )
    for name, scenario in arms.items():
        run_cpu, summary, result, bare_cpu, evaluations = run_and_bare(scenario, args.repeats)
        simulation = summary.get("simulation_cpu_seconds", np.nan)
        task = summary.get("task", {"kind": "position", "m": len(summary["controlled_axes"])})
        print(
            f"  {name:<14} {task['kind']:<9} {len(summary['joint_names']):>2} {task['m']:>2} "
            f"{len(summary['actuator_names']):>2} {scenario.duration:>5.1f} "
            f"{scenario.duration / run_cpu:>5.1f}x {evaluations:>7,} "
            f"{run_cpu / evaluations * 1e6:>7.1f} {simulation / evaluations * 1e6:>6.1f} "
            f"{bare_cpu / evaluations * 1e6:>6.1f} {simulation / bare_cpu:>7.2f}x "
            f"{run_cpu / bare_cpu:>7.2f}x {result.outcome:>10}"
        )
    print(f"\nload average at the end: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")


if __name__ == "__main__":
    main()
