"""The coefficients of the compiled path's Rosenbrock methods (:mod:`rled.sim.rosenbrock`
gives the form they are written in and integrates with them).

* **RODAS5P** (the default): G. Steinebach, "Construction of Rosenbrock-Wanner method
  Rodas5P and numerical benchmarks within the Julia Differential Equations package",
  *BIT Numerical Mathematics* 63, 27 (2023): γ = 0.21193756319429014, eight stages,
  order 5 with an embedded order 4, L-stable, a dense output of order 4.  The
  coefficients are those the paper publishes with the Julia package it describes
  (OrdinaryDiffEq.jl, ``Rodas5PTableau``: a, c and the dense output's h).
* **RODAS**: E. Hairer and G. Wanner, *Solving Ordinary Differential Equations II:
  Stiff and Differential-Algebraic Problems*, 2nd ed., Springer (1996), Section VI.4
  (the RODAS code, version of 28 October 1996, coefficient set METH = 1 of its
  subroutine ROCOE): γ = 1/4, six stages, order 4(3), L-stable, a dense output of
  order 3.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rled.core.validation import FloatArray, immutable

#: Stages of the longest method.
MAX_STAGES = 8


@dataclass(frozen=True, kw_only=True, eq=False)
class Tableau:
    """The coefficients of an s-stage stiffly accurate Rosenbrock method (module
    docstring's form).

    Parameters
    ----------
    name : str
        The method's name (``SolverOptions.method``).
    source : str
        Where the coefficients come from.
    gamma : float
        γ, the diagonal of the method.
    a : ndarray, shape (s, s)
        a_ij, strictly lower triangular; row s is the last stage's argument, the
        embedded solution.
    c : ndarray, shape (s, s)
        c_ij, strictly lower triangular.
    dense : ndarray, shape (3, s)
        h_rj of the dense output's K_r.
    order, embedded : int
        The solution's order and the embedded solution's (the step-size controller's
        exponent is 1/(embedded + 1)).
    """

    name: str
    source: str
    gamma: float
    a: FloatArray
    c: FloatArray
    dense: FloatArray
    order: int
    embedded: int

    def __post_init__(self) -> None:
        s = self.a.shape[0]
        if not (self.a.shape == self.c.shape == (s, s) and self.dense.shape == (3, s)
                and 2 <= s <= MAX_STAGES):  # fmt: skip
            raise ValueError(f"{self.name}: coefficient shapes {self.a.shape}, "
                             f"{self.c.shape}, {self.dense.shape}")  # fmt: skip
        for key in ("a", "c", "dense"):
            object.__setattr__(self, key, immutable(np.asarray(getattr(self, key), float)))

    @property
    def stages(self) -> int:
        """s."""
        return int(self.a.shape[0])

    @property
    def index(self) -> int:
        """Its position in :data:`TABLEAUS`: the compiled integrator's stages are
        written out, its a, c and dense coefficients in them, for each method there
        (:func:`rled.sim.rosenbrock.stage_source`), and picked by it."""
        if TABLEAUS.get(self.name) is not self:
            raise ValueError(f"{self.name} is not one of rled's methods ({', '.join(TABLEAUS)})")
        return list(TABLEAUS).index(self.name)

    @property
    def constants(self) -> FloatArray:
        """What the compiled integrator reads at run time, shape (4,): γ, the step
        controller's exponent 1/(embedded + 1), :attr:`index` and s."""
        return np.array([self.gamma, 1.0 / (self.embedded + 1), self.index, self.stages])

    def describe(self) -> str:
        """One line: the method, its order and its source."""
        return f"{self.name} ({self.source}, order {self.order}({self.embedded}), numba, compiled)"


def _lower(rows: list[list[float]]) -> FloatArray:
    """A strictly lower triangular (s, s) matrix from its rows 2…s (row i: i − 1 values)."""
    s = len(rows) + 1
    out = np.zeros((s, s))
    for i, row in enumerate(rows, start=1):
        out[i, : len(row)] = row
    return out


# Hairer & Wanner (1996), RODAS, ROCOE with METH = 1.  The sixth a-row is the fifth plus
# k₅ (stage 6's argument is stage 5's plus k₅).
_RODAS_A5 = [1.221224509226641, 6.019134481288629, 12.53708332932087, -0.687886036105895]
RODAS = Tableau(
    name="RODAS", source="Hairer-Wanner 1996", gamma=0.25, order=4, embedded=3,
    a=_lower([
        [1.544],
        [0.9466785280815826, 0.2557011698983284],
        [3.314825187068521, 2.896124015972201, 0.9986419139977817],
        _RODAS_A5,
        [*_RODAS_A5, 1.0],
    ]),
    c=_lower([
        [-5.6688],
        [-2.430093356833875, -0.2063599157091915],
        [-0.1073529058151375, -9.594562251023355, -20.47028614809616],
        [7.496443313967647, -10.24680431464352, -33.99990352819905, 11.7089089320616],
        [8.083246795921522, -7.981132988064893, -31.52159432874371, 16.31930543123136,
         -6.058818238834054],
    ]),
    dense=np.array([
        [10.12623508344586, -7.487995877610167, -34.80091861555747, -7.992771707568823,
         1.025137723295662, 0.0],
        [-0.6762803392801253, 6.087714651680015, 16.43084320892478, 24.76722511418386,
         -6.594389125716872, 0.0],
        [0.0] * 6,
    ]),
)  # fmt: skip

# Steinebach (2023), Rodas5P.  The seventh a-row is the sixth plus k₆, the eighth the
# seventh plus k₇.
_RODAS5P_A6 = [-7.502846399306121, 2.561846144803919, -11.627539656261098,
               -0.18268767659942256, 0.030198172008377946]  # fmt: skip
RODAS5P = Tableau(
    name="RODAS5P", source="Steinebach 2023", gamma=0.21193756319429014, order=5, embedded=4,
    a=_lower([
        [3.0],
        [2.849394379747939, 0.45842242204463923],
        [-6.954028509809101, 2.489845061869568, -10.358996098473584],
        [2.8029986275628964, 0.5072464736228206, -0.3988312541770524, -0.04721187230404641],
        _RODAS5P_A6,
        [*_RODAS5P_A6, 1.0],
        [*_RODAS5P_A6, 1.0, 1.0],
    ]),
    c=_lower([
        [-14.155112264123755],
        [-17.97296035885952, -2.859693295451294],
        [147.12150275711716, -1.41221402718213, 71.68940251302358],
        [165.43517024871676, -0.4592823456491126, 42.90938336958603, -5.961986721573306],
        [24.854864614690072, -3.0009227002832186, 47.4931110020768, 5.5814197821558125,
         -0.6610691825249471],
        [30.91273214028599, -3.1208243349937974, 77.79954646070892, 34.28646028294783,
         -19.097331116725623, -28.087943162872662],
        [37.80277123390563, -3.2571969029072276, 112.26918849496327, 66.9347231244047,
         -40.06618937091002, -54.66780262877968, -9.48861652309627],
    ]),
    dense=np.array([
        [25.948786856663858, -2.5579724845846235, 10.433815404888879, -2.3679251022685204,
         0.524948541321073, 1.1241088310450404, 0.4272876194431874, -0.17202221070155493],
        [-9.91568850695171, -0.9689944594115154, 3.0438037242978453, -24.495224566215796,
         20.176138334709044, 15.98066361424651, -6.789040303419874, -6.710236069923372],
        [11.419903575922262, 2.8879645146136994, 72.92137995996029, 80.12511834622643,
         -52.072871366152654, -59.78993625266729, -0.15582684282751913, 4.883087185713722],
    ]),
)  # fmt: skip

#: The methods by name, the default first.
TABLEAUS = {t.name: t for t in (RODAS5P, RODAS)}
