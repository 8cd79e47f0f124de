"""The terms of its robot model a law's compiled kernels read, and their Python values.

A law that models the robot (its nominal one) does not evaluate the model itself: the
loop hands its kernels one buffer, ``model``, with the terms the law declares it uses
(:attr:`rled.control.protocol.CompiledLaw.uses`), at the current (q, q̇).  In order, for
n joints and a regressor of p columns (p = 0 for a law without one):

================  ==========  ===========================================================
term              shape       what
================  ==========  ===========================================================
ĝ(q)              (n,)        gravity, eq. (2) [N m]
Y(q)              (n, p)      its regressor, ĝ = Y π (Assumption 1's parameterisation)
Ẏ(q, q̇)           (n, p)      dY/dt along the motion, Σ_k ∂Y/∂q_k q̇_k
M̂(q)              (n, n)      the links' inertia, without the rotors (N J N is the law's)
Ĉ(q, q̇)q̇          (n,)        Coriolis and centrifugal torques
P(q, q̇)           (n, n)      Ṁ + ∂(Ĉq̇)/∂q̇
r(q, q̇)           (n,)        (∂(Ĉq̇)/∂q + ∂ĝ/∂q) q̇
================  ==========  ===========================================================

so that the rate of the inverse dynamics τ_id(q, q̇, a) = M̂ a + Ĉq̇ + ĝ along the
motion, at a = q̈ held, is P q̈ + r (what Tarn's law differentiates).  Matrices are
row-major; a term the law does not use is zeros.  The compiled loop computes them
exactly from the trigonometric form of the model (:mod:`rled.model.rigid_body`);
:func:`evaluate` computes them with the robot's own methods (closed form or Pinocchio)
and central differences for the rates, for the reference path.
"""

from __future__ import annotations

import numpy as np

from rled.core.validation import FloatArray
from rled.model.robots.protocol import Robot

#: The terms, in the order of the buffer (module docstring).
MODEL_TERMS = ("gravity", "regressor", "regressor_rate", "dynamics", "dynamics_rate")

#: Relative step of the central differences of the rates along q̇ (:func:`evaluate`).
STEP = 1e-6


def model_offsets(n: int, size: int) -> tuple[int, int, int, int, int, int, int]:
    """Kernel: the columns p of the regressor and the offsets of Y, Ẏ, M̂, Ĉq̇, P and r in
    a model buffer of ``size`` entries for n joints (ĝ is at 0)."""
    p = (size - 2 * n * n - 3 * n) // (2 * n)
    y = n
    dy = y + n * p
    m = dy + n * p
    c = m + n * n
    return p, y, dy, m, c, c + n, c + n + n * n


def model_size(n: int, p: int) -> int:
    """Kernel: length of the model buffer, n + 2np + 2n² + 2n."""
    return n + 2 * n * p + 2 * n * n + 2 * n


def law_work_size(n: int, p: int) -> int:
    """Kernel: the scratch a law's kernels get, 8n + 3np + 2n² (what the laws need: a
    copy of the inertia to factor, a few n-vectors and n × p blocks)."""
    return 8 * n + 3 * n * p + 2 * n * n


def scratch(n: int, model: FloatArray) -> FloatArray:
    """The scratch (:func:`law_work_size`) the compiled loop gives a law kernel of n joints
    with this model buffer, for calling the kernel from Python."""
    return np.empty(law_work_size(n, model_offsets(n, model.size)[0]))


def evaluate(
    robot: Robot | None, uses: tuple[str, ...], q: FloatArray, dq: FloatArray
) -> FloatArray:
    """The model buffer (module docstring) of ``robot`` at (q, q̇), the terms in ``uses``
    filled, by the robot's own methods; the rates by central differences along the motion
    (relative step :data:`STEP`), and ∂(Ĉq̇)/∂q̇ by central differences in q̇, exact for
    a quadratic form.

    Parameters
    ----------
    robot : Robot, optional
        The law's model of the robot; ``None``: a law without one (all zeros, p = 0).
    uses : tuple of str
        The terms (of :data:`MODEL_TERMS`) to fill.
    q, dq : ndarray, shape (n,)
        Link positions [rad] and rates [rad/s].

    Returns
    -------
    ndarray, shape (n + 2np + 2n² + 2n,)
    """
    n = q.shape[0]
    regressed = "regressor" in uses or "regressor_rate" in uses
    p = int(robot.gravity_parameters.size) if robot is not None and regressed else 0
    out = np.zeros(model_size(n, p))
    if robot is None:
        return out
    _, oy, ody, om, oc, op, orr = model_offsets(n, out.size)
    h = STEP * max(1.0, float(np.abs(q).max()))
    ahead, behind = q + h * dq, q - h * dq

    def coriolis(x: FloatArray, v: FloatArray) -> FloatArray:
        return np.asarray(robot.coriolis_matrix(x, v) @ v, dtype=float)

    if "gravity" in uses:
        out[:n] = robot.gravity(q)
    if "regressor" in uses:
        out[oy:ody] = np.ravel(robot.gravity_regressor(q))
    if "regressor_rate" in uses:
        rate = (robot.gravity_regressor(ahead) - robot.gravity_regressor(behind)) / (2 * h)
        out[ody:om] = np.ravel(rate)
    if "dynamics" in uses:
        out[om:oc] = np.ravel(robot.mass_matrix(q))
        out[oc:op] = coriolis(q, dq)
    if "dynamics_rate" in uses:
        mass_rate = (robot.mass_matrix(ahead) - robot.mass_matrix(behind)) / (2 * h)
        k = max(1.0, float(np.abs(dq).max()))
        columns = [(coriolis(q, dq + k * e) - coriolis(q, dq - k * e)) / (2 * k) for e in np.eye(n)]
        out[op:orr] = np.ravel(mass_rate + np.column_stack(columns))
        out[orr:] = (
            coriolis(ahead, dq)
            + robot.gravity(ahead)
            - coriolis(behind, dq)
            - robot.gravity(behind)
        ) / (2 * h)
    return out
