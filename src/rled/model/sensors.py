"""Position, velocity and current sensors of a sampled loop: encoder quantization and
noise.

An incremental encoder with c counts per revolution has a resolution of 2π/c rad on
its shaft: 2π/c on the link when it sits on the link, 2π/(c N) when it sits on the
motor (θ = N q).  Noise is Gaussian, seeded, added to the true position before the
encoder quantizes it (so every measured position is a whole multiple of the
resolution) and to the true velocity (a tachometer; irrelevant when the regulator
takes its velocity from differences or from the filter).  Current-sensor noise is
Gaussian and white too, read only by a regulator that measures the currents.
"""

from __future__ import annotations

import numpy as np

from rled.core.errors import ParameterError
from rled.core.validation import FloatArray, scalar, vector

#: Where the encoder can sit.
ENCODER_SIDES = ("motor", "link")


#: The finest encoder accepted: 32 bits a revolution (the exported regulator's int64_t
#: counts then hold ±2³¹ revolutions of a 1000:1 gear).
MAX_COUNTS = 2**32


class Sensors:
    """Measures (q, q̇) for a sampled regulator.

    Parameters
    ----------
    gear_ratio : array_like, shape (n,)
        N of the drives (for a motor-side encoder).
    counts_per_revolution : int, optional
        Encoder counts per shaft revolution (quadrature included); ``None``: no
        quantization.
    encoder_side : {"motor", "link"}
        The shaft the encoder reads.
    noise : float
        Standard deviation of the position noise [rad], ≥ 0.
    velocity_noise : float
        Standard deviation of the velocity noise [rad/s], ≥ 0.
    current_noise : float
        Standard deviation of the current-sensor noise [A], ≥ 0.
    seed : int
        Seed of the noise (``reset`` restarts the same sequence).
    """

    def __init__(
        self,
        gear_ratio: FloatArray,
        *,
        counts_per_revolution: int | None = None,
        encoder_side: str = "motor",
        noise: float = 0.0,
        velocity_noise: float = 0.0,
        current_noise: float = 0.0,
        seed: int = 0,
    ) -> None:
        self.gear_ratio = vector("motors.gear_ratio", gear_ratio)
        if counts_per_revolution is not None and (
            isinstance(counts_per_revolution, bool)
            or not isinstance(counts_per_revolution, int)
            or not 0 < counts_per_revolution <= MAX_COUNTS
        ):
            raise ParameterError(
                f"sensors.counts_per_revolution must be an integer from 1 to 2**32 (a 32-bit "
                f"encoder); got {counts_per_revolution!r}"
            )
        if encoder_side not in ENCODER_SIDES:
            raise ParameterError(
                f"sensors.encoder_side must be one of {', '.join(map(repr, ENCODER_SIDES))}; "
                f"got {encoder_side!r}"
            )
        if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
            raise ParameterError(f"sensors.seed must be a non-negative integer; got {seed!r}")
        self.counts_per_revolution = counts_per_revolution
        self.encoder_side = encoder_side
        self.noise = scalar("sensors.noise", noise, sign="nonnegative")
        self.velocity_noise = scalar("sensors.velocity_noise", velocity_noise, sign="nonnegative")
        self.current_noise = scalar("sensors.current_noise", current_noise, sign="nonnegative")
        self.seed = seed
        self._rng = np.random.default_rng(seed)

    @property
    def resolution(self) -> FloatArray | None:
        """Link-side position resolution per joint [rad], or ``None`` (no encoder model)."""
        if self.counts_per_revolution is None:
            return None
        shaft = 2.0 * np.pi / self.counts_per_revolution
        return (
            shaft / self.gear_ratio
            if self.encoder_side == "motor"
            else np.full_like(self.gear_ratio, shaft)
        )

    def reset(self) -> None:
        """Restart the noise sequence from the seed."""
        self._rng = np.random.default_rng(self.seed)

    def measure(self, q: FloatArray, dq: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Measured (q [rad], q̇ [rad/s]) for the true ones, each shape (n,).

        Parameters
        ----------
        q : ndarray, shape (n,)
            Link positions [rad].
        dq : ndarray, shape (n,)
            Link rates [rad/s].
        """
        q_m = q + self.noise * self._rng.standard_normal(q.size) if self.noise else q
        dq_m = (
            dq + self.velocity_noise * self._rng.standard_normal(dq.size)
            if self.velocity_noise
            else dq
        )
        res = self.resolution
        if res is not None:
            q_m = res * np.round(q_m / res)
        return q_m, dq_m

    def measure_current(self, i: FloatArray) -> FloatArray:
        """Measured armature currents [A] for the true ones, shape (n,).

        Parameters
        ----------
        i : ndarray, shape (n,)
            Armature currents [A].
        """
        if not self.current_noise:
            return i
        return np.asarray(i + self.current_noise * self._rng.standard_normal(i.size))

    def noise_table(self, samples: int, n: int) -> tuple[FloatArray, FloatArray]:
        """The position and velocity noise that :meth:`measure` adds over ``samples``
        successive calls after :meth:`reset`, drawn at once: the same numbers in the same
        order (for a loop that measures no current), for the compiled sampled loop.

        Parameters
        ----------
        samples : int
            Number of calls.
        n : int
            Joints.

        Returns
        -------
        q_noise, dq_noise : ndarray, shape (samples, n)
            [rad] and [rad/s]; zeros where that noise is off.
        """
        rng = np.random.default_rng(self.seed)
        drawn = int(bool(self.noise)) + int(bool(self.velocity_noise))
        draws = rng.standard_normal((samples, drawn, n))
        zeros = np.zeros((samples, n))
        q_noise = np.ascontiguousarray(self.noise * draws[:, 0]) if self.noise else zeros
        dq_noise = (
            np.ascontiguousarray(self.velocity_noise * draws[:, drawn - 1])
            if self.velocity_noise
            else zeros
        )
        return q_noise, dq_noise
