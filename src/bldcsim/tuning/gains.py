"""The observer-gain search space and its constraints (Theory, "Choosing the observer gains").

The sliding-mode observer is tuned by its bandwidth ω_o, damping ζ and boundary layer Φ, with
``k1 = 2ζ·ω_o·Φ`` and ``|k3| = ω_o²·L_s·Φ`` (:func:`bldcsim.control.smo.observer_gains`). The
search runs over ``log10`` of the three, within :data:`SEARCH_BOUNDS`. A point is feasible when
every constraint value is ≤ 0 (pymoo's convention), each normalised to be dimensionless:

- reaching condition at rated speed, ``k1 > max|e_αβ|/L_s``: ``1 − k1·L_s/max|e_αβ| ≤ 0``;
- forward-Euler stability of the current error, ``k1·Tc/Φ < 1``: ``k1·Tc/Φ − 1 ≤ 0``;
- the EMF gain below the current gain, ``|k3|·Tc < k1·L_s``: ``|k3|·Tc/(k1·L_s) − 1 ≤ 0``.
"""

import math
from dataclasses import dataclass

import numpy as np

from bldcsim.config import Settings
from bldcsim.control.motor_model import inductance_s, rated_emf
from bldcsim.control.smo import observer_gains
from bldcsim.control.smo_source import K1_LIMIT, build_smo, discrete_limit_terms

SEARCH_BOUNDS = {
    "bandwidth": (2e3, 2e4),  # ω_o [rad/s]
    "damping": (0.5, 2.0),  # ζ [-]
    "boundary_layer": (0.05, 2.0),  # Φ [A]
}
"""Range of each tuned ``[observer]`` setting; searched on a log scale."""

LOG_LOWER = np.log10([low for low, _ in SEARCH_BOUNDS.values()])
LOG_UPPER = np.log10([high for _, high in SEARCH_BOUNDS.values()])

CONSTRAINT_NAMES = ("g_reaching", "g_discrete", "g_gain_ratio")
"""Names of the constraint values, in the order of :meth:`SlidingConditions.constraints`."""


@dataclass(frozen=True)
class ObserverGains:
    """One point of the search: the ``[observer]`` settings ``bandwidth``, ``damping`` and
    ``boundary_layer``.

    Attributes
    ----------
    bandwidth : float
        Observer bandwidth ω_o, rad/s.
    damping : float
        Observer damping ζ.
    boundary_layer : float
        Boundary layer Φ of the saturation, A.
    """

    bandwidth: float
    damping: float
    boundary_layer: float

    @classmethod
    def from_log(cls, x: np.ndarray) -> "ObserverGains":
        """The gains at the search variables ``x = log10([ω_o, ζ, Φ])``."""
        bandwidth, damping, boundary_layer = (float(v) for v in 10.0 ** np.asarray(x))
        return cls(bandwidth, damping, boundary_layer)

    def log(self) -> list[float]:
        """The search variables of these gains, ``log10([ω_o, ζ, Φ])``."""
        return np.log10([self.bandwidth, self.damping, self.boundary_layer]).tolist()

    def settings(self) -> dict[str, float | None]:
        """The dotted settings that select these gains (``k1``, ``k3`` cleared)."""
        return {"observer.bandwidth": self.bandwidth, "observer.damping": self.damping,
                "observer.boundary_layer": self.boundary_layer,
                "observer.k1": None, "observer.k3": None}


@dataclass(frozen=True)
class SlidingConditions:
    """What the constraints depend on, from the controller's model of the motor.

    Attributes
    ----------
    inductance_s : float
        ``L_s = L − M``, H.
    control_period : float
        Tc, s.
    emf_peak : float
        Peak ``|e_αβ|`` at rated speed, V (:func:`bldcsim.control.motor_model.rated_emf`).
    """

    inductance_s: float
    control_period: float
    emf_peak: float

    @classmethod
    def of(cls, settings: Settings) -> "SlidingConditions":
        """The conditions of a scenario's controller."""
        nominal = settings.control.motor.resolve(settings.motor)
        return cls(inductance_s(nominal), settings.control.control_period, rated_emf(nominal))

    def gains(self, point: ObserverGains) -> tuple[float, float]:
        """``(k1 [A/s], k3 [V/s])`` of ``point``; ``k3 < 0``."""
        return observer_gains(point.bandwidth, point.damping, point.boundary_layer,
                              self.inductance_s)

    def constraints(self, point: ObserverGains) -> tuple[float, float, float]:
        """The constraint values of ``point`` (≤ 0: satisfied), see the module docstring."""
        k1, k3 = self.gains(point)
        k1_term, k3_term = discrete_limit_terms(k1, k3, point.boundary_layer, self.inductance_s,
                                                self.control_period)
        return (1.0 - k1 * self.inductance_s / self.emf_peak, k1_term / K1_LIMIT - 1.0,
                k3_term / k1_term - 1.0)


def scenario_gains(settings: Settings) -> ObserverGains:
    """The gains a scenario runs with: its own or, left out, those derived from the motor.

    ω_o and ζ are recovered from the scenario's ``k1``, ``k3`` and Φ, so this also holds for a
    scenario that gives ``k1`` and ``k3`` directly.
    """
    nominal = settings.control.motor.resolve(settings.motor)
    params = build_smo(settings, nominal)
    phi = params.boundary_layer
    bandwidth = math.sqrt(abs(params.k3) / (params.inductance_s * phi))
    return ObserverGains(bandwidth, params.k1 / (2.0 * bandwidth * phi), phi)
