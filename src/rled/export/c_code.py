"""The sampled Proposition 1 as a self-contained C99 module (``rled export``).

The generated ``step`` is the recursion of :class:`rled.control.sampled.SampledProposition1`
term by term, in the same order of operations (Tustin filter and integral, θ̂ = ΓΦᵀz,
u of (8), anti-windup by conditional integration), with every gain and every
Φ(q_d)-derived constant baked in as ``static const`` data.  Φ(q_d) is constant, so the
law is arithmetic only: no libm call, no heap, no recursion, no global state besides
the constant tables.  The output is clipped to ±``motors.voltage_limit`` when the
scenario sets one (what the driver's supply does anyway); a current limit needs the
armature current, which the regulator does not measure, so it stays the driver's.

Besides ``NAME_init``, ``NAME_reset`` and ``NAME_step`` the module exports small
metadata functions (``NAME_state_size``, ``NAME_real_size``, ``NAME_uses_counts``,
``NAME_sample_time``, ``NAME_joints``, ``NAME_scenario_sha256``) so that
:mod:`rled.export.loader` can run any library of this interface, hand-edited or not, in
rled's loop, and tell which scenario it was exported from.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from rled.control.sampled import SampledProposition1
from rled.core.errors import ParameterError
from rled.core.validation import FloatArray, choice

if TYPE_CHECKING:
    from rled.io.scenario import Scenario

#: Floating-point types of the generated code.
PRECISIONS = {"double": "double", "single": "float"}


@dataclass(frozen=True, kw_only=True)
class CModule:
    """The generated files.

    Parameters
    ----------
    prefix : str
        C identifier prefix (``NAME``).
    header, source, readme : str
        Texts of ``NAME.h``, ``NAME.c`` and ``README.txt``.
    """

    prefix: str
    header: str
    source: str
    readme: str

    def files(self) -> dict[str, str]:
        """File name → text."""
        return {
            f"{self.prefix}.h": self.header,
            f"{self.prefix}.c": self.source,
            "README.txt": self.readme,
        }


def _literal(x: float, real: str) -> str:
    """A C literal that round-trips ``x`` (17 significant digits; ``f`` suffix for float)."""
    text = format(float(x), ".17g")
    if "e" not in text and "." not in text and "inf" not in text:
        text += ".0"
    return text + ("f" if real == "float" else "")


def _table(name: str, values: FloatArray, real: str) -> str:
    """``static const`` array definition (1-D or 2-D)."""
    arr = np.asarray(values, dtype=float)
    if arr.ndim == 1:
        body = ", ".join(_literal(v, real) for v in arr)
        return f"static const {real} {name}[{arr.size}] = {{{body}}};"
    rows = ",\n    ".join("{" + ", ".join(_literal(v, real) for v in row) + "}" for row in arr)
    return f"static const {real} {name}[{arr.shape[0]}][{arr.shape[1]}] = {{\n    {rows}}};"


def c_module(
    regulator: SampledProposition1,
    *,
    prefix: str = "rled_controller",
    precision: str = "double",
    resolution: FloatArray | None = None,
    provenance: str = "",
    scenario_sha256: str = "",
) -> CModule:
    """Generate the C99 module of ``regulator`` (module docstring).

    Parameters
    ----------
    regulator : SampledProposition1
        The sampled regulator (its gains, q_d, Φ(q_d), sample time, velocity source,
        voltage limit and anti-windup).
    prefix : str
        C identifier prefix of every exported name (a valid C identifier).
    precision : {"double", "single"}
        Floating-point type throughout (``single``: float, for boards without a double FPU).
    resolution : ndarray, shape (n,), optional
        Link-side encoder resolution [rad per count]: ``step`` then takes encoder counts
        (``int64_t``: a 32-bit encoder behind a 100:1 gear passes 2³¹ counts within
        about 2 rad of the link, so 32-bit counts overflow) instead of positions,
        q = resolution × count.
    provenance : str
        Who generated it from what (scenario name, digest, rled version), for the comment.
    scenario_sha256 : str
        The scenario's digest, returned by ``NAME_scenario_sha256()`` so that a loader can
        tell which scenario the code was generated from ("" where none).
    """
    real = PRECISIONS[choice("--precision", precision, tuple(PRECISIONS))]
    if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", prefix or ""):
        raise ParameterError(f"--prefix must be a C identifier; got {prefix!r}")
    c, T = regulator.regulator, regulator.sample_time
    n, m = c.n, c.m
    counts = resolution is not None
    anti = bool(c.anti_windup and c.voltage_limit is not None)
    P, N = prefix, prefix.upper()
    q_arg = "const int64_t *counts" if counts else f"const {P}_real *q_in"
    header = _header(P, N, n, m, real, q_arg, counts, provenance)
    k = regulator.constants()
    tables = [
        _table("ALPHA", k["alpha"], real),
        _table("BETA", k["beta"], real),
        _table("KP", c.KP, real),
        _table("KD", c.KD, real),
        _table("KV", c.KV, real),
        _table("QD", c.q_desired, real),
        _table("GPHI_T", k["gphi_t"], real),
        _table("PHI", c.phi_desired, real),
        f"static const {real} HALF_EPS_T = {_literal(float(k['half_eps_t']), real)};",
    ]  # fmt: skip
    velocity = {
        "measured": "v[i] = dq[i];",
        "difference": "v[i] = dz[i] / SAMPLE_TIME;",
        "filter": "v[i] = A_OVER_B[i] * s->vartheta[i];",
    }[regulator.velocity]
    if regulator.velocity == "difference":
        tables.append(f"static const {real} SAMPLE_TIME = {_literal(T, real)};")
    if regulator.velocity == "filter":
        tables.append(_table("A_OVER_B", k["a_over_b"], real))
    if c.voltage_limit is not None:
        tables.append(_table("VLIM", c.voltage_limit, real))
    if counts:
        tables.append(_table("RES", np.asarray(resolution, dtype=float), real))
    source = _source(P, real, n, m, tables, velocity, q_arg, counts, anti,
                     c.voltage_limit is not None, regulator.velocity != "measured", T,
                     provenance, scenario_sha256)  # fmt: skip
    readme = _readme(P, real, n, m, T, counts, regulator.velocity, c.voltage_limit, anti,
                     provenance)  # fmt: skip
    return CModule(prefix=P, header=header, source=source, readme=readme)


def _header(
    P: str, N: str, n: int, m: int, real: str, q_arg: str, counts: bool, provenance: str
) -> str:
    inc = "#include <stddef.h>\n" + ("#include <stdint.h>\n" if counts else "")
    return f"""/* {P}.h: Proposition 1 (Hernandez-Guzman, Santibanez, Herrera) as a sampled-data
 * regulator. {provenance}
 * Do not edit by hand unless you re-check it in rled's loop (rled run --controller-lib). */
#ifndef {N}_H
#define {N}_H

{inc}
#ifdef __cplusplus
extern "C" {{ /* C linkage when included from C++ */
#endif

#define {N}_JOINTS {n}
#define {N}_PARAMETERS {m}

typedef {real} {P}_real;

/* The regulator's whole state: no globals, no heap. */
typedef struct {{
    {P}_real q_prev[{n}];   /* last sampled position [rad] */
    {P}_real vartheta[{n}]; /* filter state, eq. (9) [rad] */
    {P}_real e_prev[{n}];   /* last integrand -q~ + vartheta [rad] */
    {P}_real z[{n}];        /* integral of (8) [rad] */
    {P}_real theta[{m}];    /* theta_hat = Gamma Phi^T(q_d) z [V] */
    int first;               /* no sample seen since reset */
}} {P}_state;

void {P}_init({P}_state *s);
void {P}_reset({P}_state *s);
/* One sample: {"encoder counts (q = resolution * count)" if counts else "q [rad]"}, dq [rad/s]
 * (read only with velocity = "measured"); writes u [V], {n} entries. */
void {P}_step({P}_state *s, {q_arg}, const {P}_real *dq, {P}_real *u);

/* What a loader needs to run this library (rled.export.loader). */
size_t {P}_state_size(void);
int {P}_real_size(void);
int {P}_uses_counts(void);
double {P}_sample_time(void);
int {P}_joints(void);
const char *{P}_scenario_sha256(void);

#ifdef __cplusplus
}}
#endif

#endif
"""


def _source(
    P: str, real: str, n: int, m: int, tables: list[str], velocity: str, q_arg: str,
    counts: bool, anti: bool, limited: bool, ignores_dq: bool, T: float, provenance: str,
    digest: str,
) -> str:  # fmt: skip
    absu = "(u[i] < 0 ? -u[i] : u[i])"
    windup = (
        f"""
    /* anti-windup: hold z_j of a joint whose command exceeds its voltage limit */
    saturated = 0;
    for (i = 0; i < {n}; ++i) {{
        if ({absu} > VLIM[i]) {{
            z[i] = s->z[i];
            saturated = 1;
        }}
    }}
    if (saturated) {{
        output(s, q, z, v, u);
    }}"""
        if anti
        else ""
    )
    clip = (
        f"""
    for (i = 0; i < {n}; ++i) {{ /* the driver's supply, motors.voltage_limit */
        u[i] = u[i] > VLIM[i] ? VLIM[i] : (u[i] < -VLIM[i] ? -VLIM[i] : u[i]);
    }}"""
        if limited
        else ""
    )
    read_q = f"RES[i] * ({real})counts[i]" if counts else "q_in[i]"
    unused = "\n    (void)dq;" if ignores_dq else ""
    decl_sat = "\n    int saturated;" if anti else ""
    tables_text = "\n".join(tables)
    return f"""/* {P}.c: generated by rled. {provenance} */
#include "{P}.h"

/* Gains and the constants of Phi(q_d), the Tustin filter and integral (sample time {T:g} s). */
{tables_text}

/* theta_hat = Gamma Phi^T(q_d) z and u of (8) for the integral z. */
static void output({P}_state *s, const {real} *q, const {real} *z, const {real} *v, {real} *u)
{{
    int i, c;
    for (c = 0; c < {m}; ++c) {{
        {real} acc = 0;
        for (i = 0; i < {n}; ++i) {{
            acc += GPHI_T[c][i] * z[i];
        }}
        s->theta[c] = acc;
    }}
    for (i = 0; i < {n}; ++i) {{
        {real} ui = 0;
        for (c = 0; c < {m}; ++c) {{
            ui += PHI[i][c] * s->theta[c];
        }}
        ui -= (q[i] - QD[i]) * KP[i];
        ui -= KD[i] * s->vartheta[i];
        ui -= KV[i] * v[i];
        u[i] = ui;
    }}
}}

void {P}_reset({P}_state *s)
{{
    int i;
    for (i = 0; i < {n}; ++i) {{
        s->q_prev[i] = 0;
        s->vartheta[i] = 0;
        s->e_prev[i] = 0;
        s->z[i] = 0;
    }}
    for (i = 0; i < {m}; ++i) {{
        s->theta[i] = 0;
    }}
    s->first = 1;
}}

void {P}_init({P}_state *s)
{{
    {P}_reset(s);
}}

void {P}_step({P}_state *s, {q_arg}, const {real} *dq, {real} *u)
{{
    {real} q[{n}], dz[{n}], e[{n}], v[{n}], z[{n}];
    int i;
    int first = s->first;{decl_sat}{unused}
    for (i = 0; i < {n}; ++i) {{
        q[i] = {read_q};
    }}
    if (first) {{ /* filter at rest with its input at q_0; the integral starts at z_0 = 0 */
        for (i = 0; i < {n}; ++i) {{
            s->q_prev[i] = q[i];
        }}
        s->first = 0;
    }}
    for (i = 0; i < {n}; ++i) {{
        dz[i] = q[i] - s->q_prev[i];
        s->vartheta[i] = ALPHA[i] * s->vartheta[i] + BETA[i] * dz[i];
        e[i] = (QD[i] - q[i]) + s->vartheta[i];
        {velocity}
        z[i] = first ? s->z[i] : s->z[i] + (HALF_EPS_T * (e[i] + s->e_prev[i]) - dz[i]);
    }}
    output(s, q, z, v, u);{windup}
    for (i = 0; i < {n}; ++i) {{
        s->z[i] = z[i];
        s->q_prev[i] = q[i];
        s->e_prev[i] = e[i];
    }}{clip}
}}

size_t {P}_state_size(void) {{ return sizeof({P}_state); }}
int {P}_real_size(void) {{ return (int)sizeof({real}); }}
int {P}_uses_counts(void) {{ return {int(counts)}; }}
double {P}_sample_time(void) {{ return {format(T, ".17g")}; }}
int {P}_joints(void) {{ return {n}; }}
const char *{P}_scenario_sha256(void) {{ return "{digest}"; }}
"""


def _readme(
    P: str, real: str, n: int, m: int, T: float, counts: bool, velocity: str,
    vlim: FloatArray | None, anti: bool, provenance: str,
) -> str:  # fmt: skip
    q_text = "const int64_t counts[n] (q = resolution * count)" if counts else "const q[n] [rad]"
    limit = (
        f"The output is clipped to +-{np.asarray(vlim).tolist()} V (motors.voltage_limit)."
        if vlim is not None
        else "No voltage limit is set: the output is not clipped."
    )
    return f"""{P}: Proposition 1 as a sampled-data regulator, generated by rled.
{provenance}

Call it every T = {T:g} s:

    #include "{P}.h"
    static {P}_state s;
    {P}_init(&s);                 /* once; {P}_reset(&s) to restart */
    /* every sample: */
    {P}_step(&s, {"counts" if counts else "q"}, dq, u);

  {q_text}, const dq[n] [rad/s], out u[n] [V]; n = {n} joints, {m} adapted
  parameters, {real} throughout.  Velocity source: {velocity!r}
  (dq is read only with "measured").  {limit}
  Anti-windup (conditional integration): {"on" if anti else "off"}.
  A current limit needs the armature current, which this regulator does not measure:
  it is the driver's job.

Build: any C99 compiler, e.g.  cc -std=c99 -O2 -c {P}.c
No heap, no recursion, no libm, no globals besides the constant tables.

Check the code that will run (also after any hand edit) in rled's loop:
    cc -std=c99 -O2 -shared -fPIC -o lib{P}.so {P}.c
    rled run SCENARIO --controller-lib lib{P}.so

The certificate of Proposition 1 is for the continuous-time regulator; it does not
cover this sampled loop.  The documentation's limits-and-sensors page
(``docs/howto/limits-and-sensors.md``) says which sample times the Section 4 example
survives.
"""


def scenario_module(
    sc: Scenario, *, prefix: str = "rled_controller", precision: str = "double"
) -> CModule:
    """:func:`c_module` of a scenario's sampled regulator (its encoder counts, if any).

    Parameters
    ----------
    sc : Scenario
        A scenario with ``controller.kind = "proposition1"`` and ``controller.sample_time``.
    prefix : str
        C identifier prefix.
    precision : {"double", "single"}
        Floating-point type.

    Raises
    ------
    ParameterError
        Another controller kind (only Proposition 1 is exported), or no sample time.
    """
    from importlib.metadata import PackageNotFoundError, version

    if sc.kind != "proposition1":
        raise ParameterError(
            "rled export writes Proposition 1's sampled regulator (controller.kind = "
            f"'proposition1'); the scenario has controller.kind = {sc.kind!r}"
        )
    if sc.sample_time is None:
        raise ParameterError(
            "rled export needs controller.sample_time (the regulator runs at a sample time "
            "on the board); the scenario has none"
        )
    try:
        release = version("rled")
    except PackageNotFoundError:  # pragma: no cover - running from a source tree
        release = "unknown"
    law = SampledProposition1(sc.controller, sc.sample_time, velocity=sc.velocity)
    resolution = None if sc.sensors is None else sc.sensors.resolution
    provenance = f"Scenario {sc.name!r} (sha256 {sc.digest()}), rled {release}."
    return c_module(
        law, prefix=prefix, precision=precision, resolution=resolution, provenance=provenance,
        scenario_sha256=sc.digest(),
    )  # fmt: skip
