"""Where this implementation departs from the printed paper, and why (Theory, "Where the printed
paper is corrected")."""

DEPARTURES = (
    "Eq. (3): the shaft is J·dω/dt = Te − T_L − B·ω; as printed, load torque and damping aid "
    "the motion and the model diverges.",
    "Eq. (2), (26): torque is computed in the shape-function form Te = Ke·Σ f_x(θ_e)·i_x with "
    "all three currents, regular at standstill; the printed forms divide by ω.",
    "Eq. (1): the 13 mH of Table 2 is taken as L_s = L − M; terminal voltages are taken against "
    "the neutral, v_xn = v_xN − v_nN, with the floating phase modelled explicitly.",
    "Table 2: Ke = 0.4 V·s/rad is the phase back-EMF flat top per mechanical rad/s, so the torque "
    "constant with two phases on is 2·Ke = 0.8 N·m/A.",
    "Table I: the 6-bit codes are read in the order (Sa+, Sa−, Sb+, Sb−, Sc+, Sc−); read in the "
    "classical S1…S6 numbering V2 would short leg b. Sector Θ1 is θ_e ∈ [150°, 210°).",
    "Eq. (18): with −α₂·x̂₃ in the model the EMF gains must be negative (k3 < 0), and sat() has a "
    "boundary layer Φ; gains are derived from the motor and the control period.",
    "'One measurement of stator current' does not suffice: the observer uses the three phase "
    "currents and the measured terminal voltages; rebuilt from the switch states, the floating "
    "phase's EMF is lost (observer.voltage_source = \"switch_states\" shows it).",
    "Eq. (27): the position is not integrated from the speed; it is the EMF vector's angle, "
    "mapped through the trapezoid's ψ(θ) to remove the hexagon's 1.12° ripple, and the sign of "
    "the rotation is applied (turning backwards the EMF vector points the other way).",
    "Fig. 6: speed and load torque come from a closed-loop observer driven by the EMF angle "
    "with the torque estimate fed forward; open-loop integration of eq. (3) drifts by ΔT/B. The "
    "weighting factor K scales its angle-correction gain.",
    "Eq. (22)–(25): the regressor is φ = [−ω, Te, −1] for θ = [B/J, 1/J, T_L/J] (the printed φ "
    "is a product), the gain is K = P·φ/(λ + φᵀ·P·φ), and J, B freeze once the speed settles.",
    "Eq. (5): behind the DTC torque loop the speed loop sees ω = (T* − T_L)/(J·s + B); the "
    "reference model's ω_n is chosen so that it never asks for more than 70 % of the torque "
    "limit.",
    "Eq. (14)–(15): the MIT-rule laws lack the factor e and have inverted signs; implemented "
    "as dθ₁/dt = −γ₁·e·u_f/(1 + u_f²) and dθ₂/dt = +γ₂·e·G_f[e], frozen while T* saturates.",
    "The start-up from standstill (two-step alignment, then go, then hand-over) is not in the "
    "paper; it takes about 0.35 s on Table 2, so the load step is at 1.0 s.",
    "The paper's shorter MMRAS rise time is not possible under the same torque limit; its real "
    "advantage is no overshoot and insensitivity to J.",
)
