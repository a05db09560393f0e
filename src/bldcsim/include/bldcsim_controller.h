/*
 * bldcsim_controller.h - the interface of a controller part written in C.
 *
 * A controller part written in C is a shared library, or a C file that bldcsim compiles into
 * one, that defines the entry points below (settings in [control.c]):
 *
 * - a speed law (control.speed_controller = "c"): bldcsim_speed_law_reset and
 *   bldcsim_speed_law_step;
 * - a commutation stage (control.commutation = "c"): bldcsim_commutation_step, called once
 *   every control period; it sets the inverter's legs for the period and where in it they
 *   change (its PWM and its commutation, timed within the period). With
 *   control.position = "c" the stage senses the position itself (from the terminal voltages:
 *   a sensorless drive that starts the motor itself) and reports its estimate, which the
 *   speed loop runs on; with control.position = "sensor" it is given the sensor's.
 *
 * One library may define both (they share [control.c], its parameters included). bldcsim
 * calls bldcsim_init from Python when it builds the drive, once for each part that is in C,
 * on that part's own state (it is not told which part), and the steps from its compiled loop,
 * through function pointers: no Python runs between the loop and the C code.
 *
 * State: each part keeps everything it remembers in the opaque state bldcsim allocates for it
 * (bldcsim_state_size() bytes, 16-byte aligned, zeroed before bldcsim_init); every run starts
 * from a copy of the state bldcsim_init left. It must not keep mutable static variables (two
 * runs in one process would share them), pointers into its own state (the state is copied)
 * nor the config's parameters pointer (it lives for the call of bldcsim_init only).
 *
 * Units: SI throughout, speeds in mechanical rad/s, angles in electrical rad, torques in N*m.
 * Return codes: 0 for success; any other value stops the run with an error naming it.
 */
#ifndef BLDCSIM_CONTROLLER_H
#define BLDCSIM_CONTROLLER_H

#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

/* The version of the structures below; a library built against another one is refused. */
#define BLDCSIM_CONTROLLER_ABI 2

/* BEGIN DECLARATIONS (read by bldcsim as they stand: plain C declarations only) */

/* What the controller is told once, before the run. */
typedef struct {
    double speed_period_s;          /* the speed-loop period */
    double control_period_s;        /* the control period */
    double inertia_kg_m2;           /* the controller's model of the motor: J */
    double damping_nm_s;            /* B, N*m*s/rad */
    double ke_v_s;                  /* phase back-EMF constant, V*s/rad (mechanical) */
    double pair_torque_constant_nm_a; /* the conducting pair's mean torque per ampere over
                                     * six-step's 60-degree sectors, from Ke and the EMF's
                                     * shape: 2 Ke on 120-degree flat tops, 1.654 Ke for a
                                     * sine */
    double resistance_ohm;          /* phase resistance */
    double inductance_h;            /* phase self inductance */
    double pole_pairs;
    double torque_limit_nm;         /* the torque reference's limit */
    double dc_voltage_v;            /* the nominal DC link */
    const double *parameters;       /* [control.c] parameters, in the order given */
    int parameter_count;
} bldcsim_config;

/* What a speed law knows at a speed-loop instant. */
typedef struct {
    double speed_reference_rad_s;
    double speed_estimate_rad_s;    /* the position source's */
    double load_torque_estimate_nm; /* 0 where the drive estimates none */
    double inertia_kg_m2;           /* the drive's J: identified, or the nominal one */
    double damping_nm_s;
    double torque_min_nm;           /* the range the commutation stage can produce */
    double torque_max_nm;
    double period_s;                /* the speed-loop period */
} bldcsim_speed_law_inputs;

/* What a speed law gives back. */
typedef struct {
    double torque_reference_nm;     /* held within [torque_min_nm, torque_max_nm] by bldcsim */
} bldcsim_speed_law_outputs;

/* What a commutation stage knows at a control instant (the measurements are those of the
 * period that ends there). */
typedef struct {
    double angle_e_rad;             /* the position sensor's electrical angle; with
                                     * control.position = "c" the stage's own last estimate */
    double speed_rad_s;             /* its speed, signed; NaN while unknown */
    double currents_a[3];           /* measured phase currents a, b, c (into the motor) */
    double terminal_means_v[3];     /* terminal voltages to the DC negative rail, each the mean
                                     * over the period (as an RC-filtered ADC reads them) */
    double terminal_samples_v[3];   /* the same at the instant itself */
    double dc_voltage_v;            /* measured DC link */
    double torque_reference_nm;     /* the speed law's; 0 until the speed is known */
} bldcsim_commutation_inputs;

/* What a commutation stage gives back for the period ahead. A leg is +1 (upper switch on),
 * -1 (lower switch on) or 0 (both off: the phase floats, or conducts through a diode). */
typedef struct {
    double legs[3];                 /* from the period's start */
    double edge_shares[3];          /* where in the period the legs change, shares of it in
                                     * [0, 1) in increasing order; 1 for an edge not used */
    double later_legs[3][3];        /* the legs from each edge on */
    double torque_estimate_nm;      /* the stage's estimate of the motor's torque (recorded) */
    double angle_e_rad;             /* the stage's own position estimate (control.position =
                                     * "c"); NaN: none yet */
    double speed_rad_s;             /* the stage's own speed estimate, signed; NaN: none yet
                                     * (the speed loop waits for one) */
} bldcsim_commutation_outputs;

/* BLDCSIM_CONTROLLER_ABI, as the library was built (define it with BLDCSIM_EXPORT_ABI). */
int bldcsim_abi_version(void);

/* Bytes of opaque state the controller needs. */
size_t bldcsim_state_size(void);

/* Set up the state for a run. */
int bldcsim_init(void *state, const bldcsim_config *config);

/* The speed loop (re)starts on a known speed (at a hand-over or a restart): a PI empties its
 * integrator here. */
void bldcsim_speed_law_reset(void *state, double speed_rad_s);

/* One speed-loop update. */
int bldcsim_speed_law_step(void *state, const bldcsim_speed_law_inputs *inputs,
                           bldcsim_speed_law_outputs *outputs);

/* Optional: how long the speed law's closed loop takes to settle into tolerance_pct % of a
 * speed step on the shaft (inertia_kg_m2, damping_nm_s), s; the verdict allows that time after
 * each change. Without it, verdict.settling_time must be set. */
double bldcsim_speed_law_settling_time(const void *state, double inertia_kg_m2,
                                       double damping_nm_s, double tolerance_pct);

/* One control period of the commutation stage. */
int bldcsim_commutation_step(void *state, const bldcsim_commutation_inputs *inputs,
                             bldcsim_commutation_outputs *outputs);

/* END DECLARATIONS */

/* Put this once in the controller's source: it defines bldcsim_abi_version. */
#define BLDCSIM_EXPORT_ABI \
    int bldcsim_abi_version(void) { return BLDCSIM_CONTROLLER_ABI; }

#ifdef __cplusplus
}
#endif

#endif /* BLDCSIM_CONTROLLER_H */
