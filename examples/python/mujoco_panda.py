"""fj's Panda controller driving a flexible-joint Panda in MuJoCo.

The MuJoCo model is generated here from fj's own model file
(``models/panda.toml``, read with ``tomllib``): the modified DH table gives
the kinematics, each link's mass, centre of mass and inertia tensor the
rigid-body data, and K, J, B the flexible joints. Spong's model (eqs 1-2
of docs/control-law.md)::

    D(q1) q1'' + C(q1, q1') q1' + g(q1) = K (x1 - q1)     links
    J x1'' + B x1' + K (x1 - q1) = u                      motors

is built as follows:

* **Links**: the DH chain as nested bodies, one hinge per joint about the
  body's z axis, no armature, damping, limits or contacts, so that
  MuJoCo's mass matrix over the link joints is D(q1) and its bias force
  C q1' + g.
* **Motors**: one separate body per joint, hung from the world (not from
  the chain), with a hinge of armature ``J - e`` and damping ``B``; the
  body's own inertia is a tiny ``e`` about its hinge, centred on it, so the
  motor's inertia is exactly J, it feels no gravity torque, and none of it
  enters the link dynamics: Spong's model has the rotor's kinetic energy
  due to its own spin only, which is what fj's D(q1) assumes.
* **Springs**: one fixed tendon per joint, length ``x1 - q1``, stiffness K,
  spring length 0: its passive force is ``-K (x1 - q1)`` on the motor and
  ``+K (x1 - q1)`` on the link. A tendon rather than a torque written into
  ``qfrc_applied`` once per step, because passive forces are evaluated in
  every stage of MuJoCo's RK4, so the spring (by far the stiffest force,
  ~1000 rad/s on the wrist) is integrated as the continuous force it is;
  an applied torque would be held constant over each step.
* **Torque**: u goes into ``qfrc_applied`` on the motor hinges, set once
  per controller sample and held (zero-order hold), as ``fj simulate
  --rate`` does.
* RK4 with a 1e-4 s step, gravity as in the model file, contacts off.

Before it is trusted, :func:`compare_dynamics` checks MuJoCo's mass matrix
(``mj_fullM``) and bias forces against fj's D(q1), C(q1, q1') q1', g(q1)
at seeded configurations.

Run ``python examples/python/mujoco_panda.py [--rate HZ] [--duration S]``
(after installing the ``fj`` wheel, see README "From Python"). It prints
the dynamics check, the tracking error and the agreement with
``fj.simulate`` (same scenario, same rate). The default rate is 1 kHz, at
which the Panda's shipped (``fj tune``) gains hold (``fj check panda
--rate 1000``: spectral radius 0.9468).
"""

from __future__ import annotations

import argparse
import ast
import math
import operator
import pathlib
import sys
import tomllib
import xml.etree.ElementTree as ET

import numpy as np

import fj

try:
    import mujoco
except ImportError:  # the module docstring says how to get it
    mujoco = None

REPO = pathlib.Path(__file__).resolve().parents[2]
PANDA_TOML = REPO / "models" / "panda.toml"

#: MuJoCo's integration step, s.
TIMESTEP = 1e-4
#: The motor bodies' own inertia about every axis, kg m^2 (MuJoCo needs a
#: moving body to have some); subtracted from the armature, so J is exact.
ROTOR_BODY_INERTIA = 1e-6
#: Output samples every this many seconds, as ``fj.simulate``'s default.
OUTPUT_STEP = 0.01

_OPS = {
    ast.Add: operator.add,
    ast.Sub: operator.sub,
    ast.Mult: operator.mul,
    ast.Div: operator.truediv,
    ast.Pow: operator.pow,
}


def number(value) -> float:
    """A model-file number: a float, or a constant expression string such as
    ``"-pi/2"`` (numbers, ``pi``, + - * / ^ and parentheses; a subset of
    fj's expression language, enough for DH tables)."""
    if isinstance(value, (int, float)):
        return float(value)

    def ev(node):
        if isinstance(node, ast.Expression):
            return ev(node.body)
        if isinstance(node, ast.Constant) and isinstance(node.value, (int, float)):
            return float(node.value)
        if isinstance(node, ast.Name) and node.id == "pi":
            return math.pi
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
            v = ev(node.operand)
            return -v if isinstance(node.op, ast.USub) else v
        if isinstance(node, ast.BinOp) and type(node.op) in _OPS:
            return _OPS[type(node.op)](ev(node.left), ev(node.right))
        raise ValueError(f"not a constant expression fj's DH reader would take: {value!r}")

    return ev(ast.parse(str(value).replace("^", "**"), mode="eval"))


def _exact_sin_cos(angle: float) -> tuple[float, float]:
    """sin and cos, exact at multiples of pi/2 (as fj's chain builder)."""
    quarter = angle / (math.pi / 2)
    k = round(quarter)
    if abs(quarter - k) < 1e-12:
        return [(0.0, 1.0), (1.0, 0.0), (0.0, -1.0), (-1.0, 0.0)][k % 4]
    return math.sin(angle), math.cos(angle)


def _f(x: float) -> str:
    return repr(float(x))


def mjcf(model_file: pathlib.Path = PANDA_TOML, timestep: float = TIMESTEP) -> str:
    """The MJCF of a modified-DH chain model file as a flexible-joint arm
    (see the module docstring for the construction)."""
    spec = tomllib.loads(model_file.read_text())
    dyn = spec["dynamics"]
    chain = dyn["chain"]
    if chain.get("convention", "standard") not in ("modified", "modified_dh", "craig"):
        raise ValueError("this generator reads modified (Craig) DH chains only")
    links = chain["links"]
    n = spec["joints"]
    stiffness = [number(v) for v in dyn["stiffness"]]
    inertia = [number(v) for v in dyn["actuator_inertia"]]
    damping = [number(v) for v in dyn["actuator_damping"]]
    gravity = [number(v) for v in chain["gravity"]]

    root = ET.Element("mujoco", model=spec["name"] + "_flexible")
    ET.SubElement(root, "compiler", angle="radian", inertiafromgeom="false", autolimits="true")
    opt = ET.SubElement(
        root, "option", timestep=_f(timestep), integrator="RK4", gravity=" ".join(map(_f, gravity))
    )
    ET.SubElement(opt, "flag", contact="disable")
    world = ET.SubElement(root, "worldbody")
    parent = world
    for i, link in enumerate(links):
        a, d = number(link.get("a", 0.0)), number(link.get("d", 0.0))
        alpha, theta = number(link.get("alpha", 0.0)), number(link.get("theta", 0.0))
        sa, ca = _exact_sin_cos(alpha)
        st, ct = _exact_sin_cos(theta)
        # Frame i = Rx(alpha) Tx(a) Rz(q + theta) Tz(d): the body at
        # Rx(alpha) Tx(a) Rz(theta) Tz(d), its hinge the local z axis
        # (Rz(q) commutes with Rz(theta) Tz(d)).
        pos = (a, -d * sa, d * ca)
        # quat(Rx(alpha)) * quat(Rz(theta)), w x y z
        ha, ht = alpha / 2, theta / 2
        qa = (math.cos(ha), math.sin(ha), 0.0, 0.0)
        qt = (math.cos(ht), 0.0, 0.0, math.sin(ht))
        quat = (
            qa[0] * qt[0] - qa[1] * qt[1] - qa[2] * qt[2] - qa[3] * qt[3],
            qa[0] * qt[1] + qa[1] * qt[0] + qa[2] * qt[3] - qa[3] * qt[2],
            qa[0] * qt[2] - qa[1] * qt[3] + qa[2] * qt[0] + qa[3] * qt[1],
            qa[0] * qt[3] + qa[1] * qt[2] - qa[2] * qt[1] + qa[3] * qt[0],
        )
        body = ET.SubElement(
            parent, "body", name=f"link{i + 1}", pos=" ".join(map(_f, pos)), quat=" ".join(map(_f, quat))
        )
        I = link["inertia"]
        full = [I["xx"], I["yy"], I["zz"], I.get("xy", 0.0), I.get("xz", 0.0), I.get("yz", 0.0)]
        ET.SubElement(
            body,
            "inertial",
            pos=" ".join(_f(number(c)) for c in link["com"]),
            mass=_f(number(link["mass"])),
            fullinertia=" ".join(_f(number(v)) for v in full),
        )
        ET.SubElement(body, "joint", name=f"q{i + 1}", type="hinge", axis="0 0 1", limited="false")
        ET.SubElement(body, "geom", type="sphere", size="0.04", contype="0", conaffinity="0")
        parent = body
    e = ROTOR_BODY_INERTIA
    for i in range(n):
        motor = ET.SubElement(world, "body", name=f"motor{i + 1}", pos=f"{0.3 * (i + 1)!r} -0.5 0")
        ET.SubElement(motor, "inertial", pos="0 0 0", mass="0.001", diaginertia=f"{e!r} {e!r} {e!r}")
        ET.SubElement(
            motor,
            "joint",
            name=f"x{i + 1}",
            type="hinge",
            axis="0 0 1",
            limited="false",
            armature=_f(inertia[i] - e),
            damping=_f(damping[i]),
        )
        ET.SubElement(motor, "geom", type="cylinder", size="0.04 0.02", contype="0", conaffinity="0")
    tendons = ET.SubElement(root, "tendon")
    for i in range(n):
        t = ET.SubElement(
            tendons, "fixed", name=f"spring{i + 1}", stiffness=_f(stiffness[i]), springlength="0 0"
        )
        ET.SubElement(t, "joint", joint=f"x{i + 1}", coef="1")
        ET.SubElement(t, "joint", joint=f"q{i + 1}", coef="-1")
    ET.indent(root)
    return ET.tostring(root, encoding="unicode")


class FlexiblePanda:
    """The generated MuJoCo model with index arrays for the link (q1) and
    motor (x1) joints."""

    def __init__(self, model_file: pathlib.Path = PANDA_TOML, timestep: float = TIMESTEP):
        if mujoco is None:
            raise RuntimeError("this example needs MuJoCo: pip install mujoco")
        self.model = mujoco.MjModel.from_xml_string(mjcf(model_file, timestep))
        self.data = mujoco.MjData(self.model)
        m = self.model
        self.n = m.njnt // 2  # q1, x1 hinges: one of each per joint
        jid = lambda name: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)  # noqa: E731
        self.qi = np.array([m.jnt_qposadr[jid(f"q{i + 1}")] for i in range(self.n)])
        self.xi = np.array([m.jnt_qposadr[jid(f"x{i + 1}")] for i in range(self.n)])
        self.qv = np.array([m.jnt_dofadr[jid(f"q{i + 1}")] for i in range(self.n)])
        self.xv = np.array([m.jnt_dofadr[jid(f"x{i + 1}")] for i in range(self.n)])

    def set_state(self, q1, dq1, x1, x2):
        d = self.data
        d.qpos[self.qi], d.qvel[self.qv] = q1, dq1
        d.qpos[self.xi], d.qvel[self.xv] = x1, x2
        mujoco.mj_forward(self.model, d)

    def full_mass_matrix(self) -> np.ndarray:
        m = self.model
        M = np.zeros((m.nv, m.nv))
        mujoco.mj_fullM(m, self.data, M)
        return M


def compare_dynamics(arm: FlexiblePanda, ctrl: fj.Controller, samples: int = 8, seed: int = 1):
    """Largest relative differences between MuJoCo and fj at `samples`
    seeded configurations within the model's position limits: the link
    block of ``mj_fullM`` against D(q1), the motor block against diag(J)
    (and the link-motor coupling against 0), ``qfrc_bias`` at rest against
    g(q1) and its velocity part against C(q1, q1') q1'."""
    rng = np.random.default_rng(seed)
    limits = ctrl.position_limits
    if limits is None:
        raise ValueError(f"model {ctrl.name!r} has no position limits to sample within")
    lower, upper = limits
    n = ctrl.n
    worst = {"D": 0.0, "J": 0.0, "coupling": 0.0, "g": 0.0, "Cv": 0.0}
    for _ in range(samples):
        q = rng.uniform(lower, upper)
        v = rng.uniform(-1.0, 1.0, n)
        arm.set_state(q, np.zeros(n), q, np.zeros(n))
        M = arm.full_mass_matrix()
        D = ctrl.inertia(q)
        worst["D"] = max(worst["D"], np.abs(M[np.ix_(arm.qv, arm.qv)] - D).max() / np.abs(D).max())
        J = np.diag(ctrl.actuator_inertia)
        worst["J"] = max(worst["J"], np.abs(M[np.ix_(arm.xv, arm.xv)] - J).max() / J.max())
        worst["coupling"] = max(worst["coupling"], np.abs(M[np.ix_(arm.qv, arm.xv)]).max())
        g = ctrl.gravity(q)
        bias0 = arm.data.qfrc_bias[arm.qv].copy()
        worst["g"] = max(worst["g"], np.abs(bias0 - g).max() / np.abs(g).max())
        arm.set_state(q, v, q, np.zeros(n))
        cv = ctrl.coriolis(q, v) @ v
        cv_mj = arm.data.qfrc_bias[arm.qv] - bias0
        worst["Cv"] = max(worst["Cv"], np.abs(cv_mj - cv).max() / max(np.abs(cv).max(), 1e-300))
    return worst


def run_mujoco(rate: float = 1000.0, duration: float | None = None, timestep: float = TIMESTEP):
    """fj's Panda controller at `rate` Hz (zero-order hold) on the MuJoCo
    arm, over the model's scenario (or its first `duration` s). Returns a
    dict like ``fj.simulate``'s: ``t``, ``q1``, ``x1``, ``u``, ``e1`` at
    every OUTPUT_STEP s from 0."""
    ctrl = fj.Controller("panda")
    arm = FlexiblePanda(timestep=timestep)
    sc = ctrl.scenario
    duration = sc["duration"] if duration is None else duration
    per_sample = round(1.0 / (rate * timestep))
    per_output = round(OUTPUT_STEP / timestep)
    if abs(per_sample * rate * timestep - 1.0) > 1e-9 or abs(per_output * timestep - OUTPUT_STEP) > 1e-12:
        raise ValueError(f"the control period 1/{rate} s must be a whole number of {timestep} s steps")
    if per_output % per_sample:
        raise ValueError("the output step must be a whole number of control periods")
    arm.set_state(sc["q1"], sc["dq1"], sc["x1"], sc["x2"])
    d = arm.data
    ctrl.reset(d.qpos[arm.qi], d.qpos[arm.xi], t=0.0)
    outputs = int(round(duration / OUTPUT_STEP))
    t, q1, x1, u_rec, e1 = [], [], [], [], []
    for k in range(outputs + 1):
        # As fj's sampled loop: at an output time that is also a sample
        # time the controller samples first; the row holds the state there
        # and the torque that sample computed.
        time = k * OUTPUT_STEP
        q = d.qpos[arm.qi].copy()
        t.append(time)
        q1.append(q)
        x1.append(d.qpos[arm.xi].copy())
        e1.append(q - ctrl.reference(time)[0])
        for j in range(per_output // per_sample):
            u = ctrl.step(1.0 / rate, d.qpos[arm.qi], d.qpos[arm.xi])
            if j == 0:
                u_rec.append(u)
            if k == outputs:
                break
            d.qfrc_applied[arm.xv] = u
            mujoco.mj_step(arm.model, d, nstep=per_sample)
    return {
        "t": np.array(t),
        "q1": np.array(q1),
        "x1": np.array(x1),
        "u": np.array(u_rec),
        "e1": np.array(e1),
    }


def second_half_max(t: np.ndarray, e1: np.ndarray) -> np.ndarray:
    """Per joint, max |e1_i| over t >= t_end / 2 (as fj's Summary)."""
    return np.abs(e1[t >= 0.5 * t[-1]]).max(axis=0)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--rate", type=float, default=1000.0, help="controller rate, Hz (default 1000)")
    p.add_argument("--duration", type=float, default=None, help="s (default: the scenario's 10 s)")
    args = p.parse_args(argv)
    ctrl = fj.Controller("panda")
    arm = FlexiblePanda()
    worst = compare_dynamics(arm, ctrl)
    print("MuJoCo against fj at 8 seeded configurations (largest relative difference):")
    for k, v in worst.items():
        print(f"  {k:9s} {v:.2e}")
    mj = run_mujoco(args.rate, args.duration)
    duration = mj["t"][-1]
    ref = fj.simulate("panda", rate=args.rate, duration=duration)
    # The same fixed RK4 steps as MuJoCo's: what is left is the models'
    # difference, not the integrators'.
    ref_rk4 = fj.simulate("panda", rate=args.rate, duration=duration, integrator="rk4", dt=TIMESTEP)
    dq = np.abs(mj["q1"] - ref["q1"]).max(axis=0)
    dq_rk4 = np.abs(mj["q1"] - ref_rk4["q1"]).max(axis=0)
    print(f"panda at {args.rate:g} Hz over {duration:g} s (rad)")
    print("         2nd-half max|e1|            max|q1_fj - q1_mujoco|, fj.simulate with")
    print("  joint   MuJoCo   fj.simulate       Dormand-Prince   RK4 dt = 1e-4 s")
    e_mj = second_half_max(mj["t"], mj["e1"])
    e_fj = ref["summary"]["max_e1_second_half_joint"]
    for i in range(ctrl.n):
        print(f"  {i + 1:5d}  {e_mj[i]:9.3e}  {e_fj[i]:9.3e}        {dq[i]:9.3e}        {dq_rk4[i]:9.3e}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
