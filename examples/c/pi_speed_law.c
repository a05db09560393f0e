/*
 * The PI speed law in C, as firmware would write it: gains placed on the controller's model
 * of the shaft at init, conditional-integration anti-windup, the state in one struct.
 *
 * Parameters ([control.c] parameters, all optional, in this order):
 *   0  bandwidth_rad_s  closed-loop natural frequency w_n (default 50 rad/s)
 *   1  damping_ratio    closed-loop damping ratio zeta (default 1)
 *   2  anti_windup      1 to freeze the integrator while saturated (default 1), 0 not to
 * Gains: Kp = max(2*zeta*w_n*J - B, 0), Ki = w_n^2*J (both poles at -w_n for zeta = 1).
 *
 * Build and run it through bldcsim:
 *   [control]   speed_controller = "c"
 *   [control.c] source = "examples/c/pi_speed_law.c"
 */
#include <math.h>

#include "bldcsim_controller.h"

BLDCSIM_EXPORT_ABI

typedef struct {
    double kp;        /* N*m*s/rad */
    double ki;        /* N*m/rad */
    double integral;  /* N*m */
    int anti_windup;
} pi_state;

size_t bldcsim_state_size(void) { return sizeof(pi_state); }

int bldcsim_init(void *state, const bldcsim_config *config)
{
    pi_state *pi = (pi_state *)state;
    const double *p = config->parameters;
    int n = config->parameter_count;
    double bandwidth = n > 0 ? p[0] : 50.0;
    double zeta = n > 1 ? p[1] : 1.0;
    if (n > 3 || bandwidth <= 0.0 || zeta <= 0.0) {
        return 1; /* refused: wrong parameters */
    }
    pi->kp = 2.0 * zeta * bandwidth * config->inertia_kg_m2 - config->damping_nm_s;
    if (pi->kp < 0.0) {
        pi->kp = 0.0;
    }
    pi->ki = bandwidth * bandwidth * config->inertia_kg_m2;
    pi->integral = 0.0;
    pi->anti_windup = n > 2 ? p[2] != 0.0 : 1;
    return 0;
}

void bldcsim_speed_law_reset(void *state, double speed_rad_s)
{
    (void)speed_rad_s;
    ((pi_state *)state)->integral = 0.0;
}

int bldcsim_speed_law_step(void *state, const bldcsim_speed_law_inputs *in,
                           bldcsim_speed_law_outputs *out)
{
    pi_state *pi = (pi_state *)state;
    double error = in->speed_reference_rad_s - in->speed_estimate_rad_s;
    double unsaturated = pi->kp * error + pi->integral;
    int saturated = (unsaturated > in->torque_max_nm && error > 0.0)
                    || (unsaturated < in->torque_min_nm && error < 0.0);
    double torque;
    if (!pi->anti_windup || !saturated) {
        pi->integral += pi->ki * error * in->period_s;
    }
    torque = pi->kp * error + pi->integral;
    if (torque > in->torque_max_nm) {
        torque = in->torque_max_nm;
    }
    if (torque < in->torque_min_nm) {
        torque = in->torque_min_nm;
    }
    out->torque_reference_nm = torque;
    return 0;
}

/* The verdict's allowance: the slowest mode of the closed loop w_n^2/(s^2 + 2*zeta*w_n*s + w_n^2)
 * with the gains above on the drive's shaft, its envelope fallen to the tolerance (+2/sigma for
 * the critically damped (1 + sigma*t)). */
double bldcsim_speed_law_settling_time(const void *state, double inertia_kg_m2,
                                       double damping_nm_s, double tolerance_pct)
{
    const pi_state *pi = (const pi_state *)state;
    double natural, zeta, sigma;
    if (pi->ki <= 0.0) {
        return log(100.0 / tolerance_pct) * inertia_kg_m2 / (pi->kp + damping_nm_s);
    }
    natural = sqrt(pi->ki / inertia_kg_m2);
    zeta = (pi->kp + damping_nm_s) / (2.0 * natural * inertia_kg_m2);
    sigma = zeta <= 1.0 ? zeta * natural : natural * (zeta - sqrt(zeta * zeta - 1.0));
    return (log(100.0 / tolerance_pct) + 2.0) / sigma;
}
