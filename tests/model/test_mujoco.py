"""The whole motor-and-arm plant against MuJoCo's ``dcmotor`` actuator, open loop.

MuJoCo (≥ 4.0) models a DC motor with armature inductance as an actuator whose
activation is the current: L di/dt = u − R i − K_e ω, τ = K_t i at the rotor, with
``gear`` N between rotor and joint (ω = N q̇, joint torque N τ) and ``armature`` the
reflected rotor inertia N J N.  That is eq. (1)-(2) exactly, computed by an independent
code.  The arm is the Reyes & Kelly (2001) two-link arm with the paper's motors, written
as MJCF from the same parameter objects rled uses (q = 0 hangs down, axes +y).

MuJoCo steps with a fixed time step and holds ``ctrl`` over each step, so it converges
to rled's trajectory at first order: the measured error is about 5 dt rad for q (over a
2 s run in which the arm swings through about 8 rad) and about 7 dt A for i.
"""

from __future__ import annotations

import numpy as np
import pytest

import rled
from rled.control.open_loop import OpenLoop

mujoco = pytest.importorskip("mujoco")

DURATION = 2.0
EVERY = 0.01


def profile(t: float) -> rled.core.validation.FloatArray:
    """An open-loop voltage profile that swings both links [V]."""
    return np.array([30.0 + 20.0 * np.sin(2.0 * t), 8.0 * np.cos(3.0 * t)])


def mjcf(sc: rled.Scenario, dt: float) -> str:
    r, d = sc.plant.robot, sc.plant.drives
    assert isinstance(r, rled.PlanarTwoLink)
    (m1, m2), (lc1, lc2), (i1, i2), l1 = r.masses, r.com, r.inertias, r.lengths[0]
    motors = "".join(
        f'<dcmotor joint="j{j + 1}" motorconst="{d.torque_constant[j]}" '
        f'resistance="{d.resistance[j]}" inductance="{d.inductance[j]}" '
        f'gear="{d.gear_ratio[j]}"/>'
        for j in range(2)
    )
    # only I_yy matters for motion about y; the others satisfy the triangle inequality
    return f"""
<mujoco>
  <option timestep="{dt}" gravity="0 0 -{r.gravity_acceleration}" integrator="Euler"/>
  <worldbody>
    <body name="link1">
      <joint name="j1" type="hinge" axis="0 1 0" armature="{d.reflected_inertia[0]}"/>
      <inertial pos="0 0 -{lc1}" mass="{m1}" diaginertia="{i1} {i1} 1e-3"/>
      <body name="link2" pos="0 0 -{l1}">
        <joint name="j2" type="hinge" axis="0 1 0" armature="{d.reflected_inertia[1]}"/>
        <inertial pos="0 0 -{lc2}" mass="{m2}" diaginertia="{i2} {i2} 1e-4"/>
      </body>
    </body>
  </worldbody>
  <actuator>{motors}</actuator>
</mujoco>"""


def mujoco_run(sc: rled.Scenario, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """q and i every EVERY s from MuJoCo with time step dt (ctrl = u(t) at each step)."""
    model = mujoco.MjModel.from_xml_string(mjcf(sc, dt))
    data = mujoco.MjData(model)
    assert model.na == 2  # one activation, the current, per motor
    q, i = [data.qpos.copy()], [data.act.copy()]
    for _ in range(round(DURATION / EVERY)):
        for _ in range(round(EVERY / dt)):
            data.ctrl[:] = profile(data.time)
            mujoco.mj_step(model, data)
        q.append(data.qpos.copy())
        i.append(data.act.copy())
    return np.array(q), np.array(i)


def test_mujoco_dcmotor_converges_to_rled(paper: rled.Scenario) -> None:
    ref = rled.simulate(
        paper.plant,
        OpenLoop(2, profile),
        np.zeros(6),
        duration=DURATION,
        output_interval=EVERY,
        solver=rled.SolverOptions(solver="reference", rtol=1e-11, atol=1e-13),
    )
    assert np.abs(ref.q).max() > 5.0  # the links really move
    errors = {}
    for dt in (1e-3, 1e-4):
        q, i = mujoco_run(paper, dt)
        errors[dt] = (np.abs(q - ref.q).max(), np.abs(i - ref.current).max())
    q_fine, i_fine = errors[1e-4]
    assert q_fine < 1e-3 and i_fine < 2e-3  # 5.2e-4 rad and 7.1e-4 A measured
    # first-order convergence to rled's solution: ten times smaller step, ~ten times closer
    ratio = errors[1e-3][0] / q_fine
    assert 8.0 < ratio < 12.0
