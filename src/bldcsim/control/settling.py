"""How long a speed law's closed loop takes to settle: the design rule the verdict uses."""

import math


def second_order_settling_time(natural_frequency: float, zeta: float,
                               tolerance_pct: float) -> float:
    """Time in which ``ω_n²/(s² + 2ζω_n·s + ω_n²)`` settles into ``tolerance_pct`` of a step, s.

    The envelope ``exp(−σt)`` of the slowest mode (σ = ζω_n underdamped, ω_n(ζ − √(ζ² − 1))
    overdamped) falls to the tolerance, with 2/σ more for the critically damped ``(1 + σt)``.
    """
    z, wn = zeta, natural_frequency
    sigma = z * wn if z <= 1.0 else wn * (z - math.sqrt(z**2 - 1.0))
    return (math.log(100.0 / tolerance_pct) + 2.0) / sigma
