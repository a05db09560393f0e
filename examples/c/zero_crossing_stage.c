/*
 * zero_crossing_stage.c - a sensorless six-step drive written as ESC firmware writes it, for
 * bldcsim's C commutation stage (control.commutation = "c", control.position = "c").
 *
 * Once every PWM period (the control period) it reads the three terminal voltages, averaged
 * over the period, and the phase currents, and sets the legs for the next period:
 *
 * - zero-crossing detection: the floating terminal against the virtual neutral (the mean of
 *   the three), blanked after each commutation until the outgoing phase's diode no longer
 *   clamps it to a rail, two samples past zero confirming a crossing, its instant
 *   interpolated between the samples on each side;
 * - commutation by a timer: 30 electrical degrees after the crossing at the speed and
 *   acceleration of the last two crossing-to-crossing intervals, at that instant within the
 *   PWM period (an edge of its own);
 * - a current PI on the conducting pair, the torque reference over the pair's torque
 *   constant (from Ke and the EMF's shape) its reference, its output the duty of a
 *   centre-aligned complementary PWM;
 * - its own start: the rotor parked at sector 3's middle by phase b against a and c at a
 *   fixed duty (every phase connected, which damps its swing), for four time constants of
 *   the parked rotor's slowest mode and until the current its swing drives between a and c
 *   shows it still; then driven from rest by the pair whose crossing lies 60 degrees ahead,
 *   commutated at that first crossing, and timed from the crossing intervals after it; after
 *   START_CROSSINGS good crossings in a row it reports its speed, and the speed loop runs on
 *   it. DESYNC_CROSSINGS bad crossings in a row (or no crossing within START_TIMEOUT_S of a
 *   start) open every leg for COAST_S and start again.
 *
 * Time is an unsigned 32-bit count of ticks of about TIMER_HZ (exactly a whole number of
 * them to the PWM period), as a firmware timer keeps it: intervals are differences of counts,
 * which wrap around without harm.
 *
 * Parameters ([control.c] parameters, all optional, in this order):
 *   0: the sense of rotation, +1 or -1 (default +1);
 *   1: the start's current, a share of the current of the torque limit (default 0.5);
 *   2: the alignment's current, a share of it too (default 0.5).
 */
#include <math.h>
#include <stdint.h>

#include "bldcsim_controller.h"

BLDCSIM_EXPORT_ABI

#define TIMER_HZ 10000000.0     /* 0.1 us ticks, rounded to a whole number in a PWM period */
#define STILL_FILTER_S 1e-3     /* the low-pass of the current that shows the swing */
#define CONFIRM_SAMPLES 2
#define START_CROSSINGS 6       /* good crossings in a row before the speed is reported */
#define DESYNC_CROSSINGS 6      /* bad ones in a row: stop and start again */
#define CLAMP_SHARE 0.02        /* a terminal within 2 % of the link of a rail is clamped */
#define ZERO_BAND 1e-6          /* an EMF within this share of the link is not past zero */
#define START_TIMEOUT_S 1.0     /* no crossing this long after the start: start again */
#define BANDWIDTH_PWM_SHARE (1.0 / 20.0)
#define ACCELERATION_LIMIT 0.5  /* |acceleration| * interval at most this share of its speed */
#define ALIGN_TIME_CONSTANTS 4.0
#define ALIGN_TIME_MAX_S 0.5
#define STILL_SWING_RAD 0.05    /* parked: the swing's speed below this share of its frequency */
#define STILL_WAIT_MAX_S 2.0    /* go after this long parked, still or not */
#define COAST_S 0.05            /* legs off before a restart */
#define PI_ 3.14159265358979323846
#define PARKED_SECTOR 3         /* the alignment parks the rotor at this sector's middle */

enum mode { ALIGNING, STARTING, RUNNING, COASTING };

/* The pair that motors forward in each of bldcsim's sectors 1..6 (sector k spans
 * [150 + 60 (k - 1), 210 + 60 (k - 1)) electrical degrees): +1 upper, -1 lower, 0 floating;
 * backward the signs swap. The floating phase, and the sign of its EMF's slope through the
 * sector's middle turning forward. */
static const int PAIR[7][3] = {{0, 0, 0}, {0, 1, -1}, {-1, 1, 0}, {-1, 0, 1},
                               {0, -1, 1}, {1, -1, 0}, {1, 0, -1}};
static const int FLOATING[7] = {0, 0, 2, 1, 0, 2, 1};
static const int SLOPE[7] = {0, -1, 1, -1, 1, -1, 1};

typedef struct {
    /* settings, from bldcsim_init */
    int sense;                  /* +1 forward, -1 backward */
    uint32_t period_ticks;
    double period_s, resistance, kp, ki, pole_pairs, dc_voltage, torque_per_amp;
    double start_current, align_duty;
    double still_emf;           /* V: the EMF between a and c of a rotor still enough */
    double tick_hz;             /* the timer's ticks per second */
    double still_weight;        /* the swing current's low-pass, per period */
    double swing_current;       /* A, i_a - i_c low-passed */
    uint32_t align_ticks, still_ticks, still_wait_ticks, coast_ticks;
    uint32_t still_since;
    /* the drive */
    enum mode mode;
    uint32_t now;               /* the timer at the control instant */
    uint32_t mode_since;
    int sector;                 /* 1..6, the one whose pair is driven */
    double integral;            /* the current PI's, V */
    /* the detector */
    int crossed;                /* the present sector's crossing has been seen */
    int clamp_over;             /* the floating terminal has left the rails since the
                                 * commutation */
    uint32_t commutated_at, blank_ticks;
    int seen_before, after_count;
    uint32_t before_at, after_at;
    double before_value, after_value;
    uint32_t crossing_at;
    uint32_t interval;          /* 60 degrees at the speed of the last crossing */
    uint32_t commute_delay;     /* from the crossing to its commutation */
    double mean_speed_e;        /* rad/s, over the last crossing-to-crossing interval */
    double mean_interval_s;     /* that interval (0: after the first crossing from rest) */
    double crossing_middle;     /* rad, where the last crossing was seen: its sector's middle */
    int have_interval, from_rest;
    int good_streak, bad_streak;
} drive;

size_t bldcsim_state_size(void) { return sizeof(drive); }

static int next_sector(int sector, int sense)
{
    return sense > 0 ? sector % 6 + 1 : (sector + 4) % 6 + 1;
}

static double parameter(const bldcsim_config *config, int k, double otherwise)
{
    return config->parameter_count > k ? config->parameters[k] : otherwise;
}

static void enter(drive *d, enum mode mode)
{
    d->mode = mode;
    d->mode_since = d->now;
}

/* Drive the pair of `sector` from `at` on: blank, then look for its crossing afresh. */
static void enter_sector(drive *d, int sector, uint32_t at)
{
    d->sector = sector;
    d->commutated_at = at;
    d->crossed = 0;
    d->clamp_over = 0;
    d->seen_before = 0;
    d->after_count = 0;
}

static double sector_middle_rad(int sector)
{
    return (180.0 + 60.0 * (sector - 1)) * PI_ / 180.0;
}

static void restart(drive *d)
{
    enter(d, COASTING);
    d->good_streak = d->bad_streak = 0;
    d->have_interval = 0;
    d->integral = 0.0;
}

int bldcsim_init(void *state, const bldcsim_config *config)
{
    drive *d = state;
    double current_of_limit = config->torque_limit_nm / config->pair_torque_constant_nm_a;
    double bandwidth = BANDWIDTH_PWM_SHARE * 2.0 * PI_ / config->control_period_s;
    double align_current, stiffness, damping, inertia, slowest, disc;
    d->sense = parameter(config, 0, 1.0) < 0.0 ? -1 : 1;
    d->period_s = config->control_period_s;
    d->period_ticks = (uint32_t)(config->control_period_s * TIMER_HZ + 0.5);
    d->tick_hz = d->period_ticks / config->control_period_s;
    d->still_weight = fmin(config->control_period_s / STILL_FILTER_S, 1.0);
    d->resistance = config->resistance_ohm;
    d->kp = 2.0 * config->inductance_h * bandwidth;
    d->ki = 2.0 * config->resistance_ohm * bandwidth;
    d->pole_pairs = config->pole_pairs;
    d->dc_voltage = config->dc_voltage_v;
    d->torque_per_amp = config->pair_torque_constant_nm_a;
    d->start_current = parameter(config, 1, 0.5) * current_of_limit;
    align_current = parameter(config, 2, 0.5) * current_of_limit;
    if (d->period_ticks == 0 || d->start_current <= 0.0 || align_current <= 0.0)
        return 1;
    /* b against a and c in parallel: 1.5 R */
    d->align_duty = fmin(align_current * 1.5 * config->resistance_ohm / config->dc_voltage_v,
                         1.0);
    /* The parked rotor's swing, J s^2 + (B + (2 Ke)^2 / (2 R)) s + K, its stiffness and
     * electrical damping taken as a pair's at its 120-degree trapezoid's ramp (about those of
     * the three-phase park); park for four time constants of its slowest root. */
    inertia = config->inertia_kg_m2;
    stiffness = config->pole_pairs * config->ke_v_s * align_current * 6.0 / PI_;
    damping = config->damping_nm_s + 4.0 * config->ke_v_s * config->ke_v_s
        / (2.0 * config->resistance_ohm);
    disc = damping * damping - 4.0 * inertia * stiffness;
    slowest = disc > 0.0 ? (damping - sqrt(disc)) / (2.0 * inertia) : damping / (2.0 * inertia);
    d->align_ticks = (uint32_t)(fmin(ALIGN_TIME_CONSTANTS / slowest, ALIGN_TIME_MAX_S)
                                * d->tick_hz);
    /* Then wait until the parked rotor's swing has died out: the EMF between a and c (their
     * shapes part by about 2 at the parking angle) below that of a swing of STILL_SWING_RAD at
     * its frequency, for half a swing. */
    d->still_emf = 2.0 * config->ke_v_s * STILL_SWING_RAD * sqrt(stiffness / inertia)
        / config->pole_pairs;
    d->still_ticks = (uint32_t)(PI_ / sqrt(stiffness / inertia) * d->tick_hz);
    d->still_wait_ticks = (uint32_t)(STILL_WAIT_MAX_S * d->tick_hz);
    d->coast_ticks = (uint32_t)(COAST_S * d->tick_hz);
    d->now = 0;
    enter(d, ALIGNING);
    d->sector = PARKED_SECTOR;
    return 0;
}

/* The pair of the sector, on or off (complementary: the upper switch's leg low in the
 * off-time, the pair then shorted through the lower switches). */
static void pair_legs(const drive *d, int sector, int on, double legs[3])
{
    for (int x = 0; x < 3; x++) {
        int leg = d->sense * PAIR[sector][x];
        legs[x] = leg > 0 && !on ? -1.0 : (double)leg;
    }
}

/* Parking: phase b from the upper rail at the duty, a and c on the lower one (and b too in
 * the off-time). The current along b's axis parks the rotor at sector 3's middle, 300
 * electrical degrees; with every phase connected throughout, any motion drives currents
 * through them that damp it (a pair alone does not where its two EMFs are equal, at its
 * parking angle). */
static void align_period(double duty, bldcsim_commutation_outputs *out)
{
    static const double on[3] = {-1.0, 1.0, -1.0};
    for (int x = 0; x < 3; x++)
        out->legs[x] = duty > 0.0 ? on[x] : -1.0;
    for (int j = 0; j < 3; j++)
        out->edge_shares[j] = 1.0;
    if (duty > 0.0 && duty < 1.0) {
        out->edge_shares[0] = 0.5 * duty;
        out->edge_shares[1] = 1.0 - 0.5 * duty;
        for (int x = 0; x < 3; x++) {
            out->later_legs[0][x] = -1.0;
            out->later_legs[1][x] = on[x];
        }
    }
}

/* The parked rotor is still: the current its EMF drives between phases a and c, whose EMFs
 * move apart as it turns, low-passed (a noisy reading averages out, a swing does not), below
 * that of a still rotor's EMF. */
static int still(drive *d, const bldcsim_commutation_inputs *in)
{
    d->swing_current += d->still_weight
        * (in->currents_a[0] - in->currents_a[2] - d->swing_current);
    return fabs(d->swing_current) * d->resistance < d->still_emf;
}

/* The timer's delay from a crossing at the electrical speed `speed` (rad/s) and the
 * acceleration `acceleration` (rad/s^2) to the angle 30 degrees on; the interval of 60
 * degrees at that speed, for the blanking and the timeout. */
static void time_to_commutation(drive *d, double speed, double acceleration)
{
    double angle = PI_ / 6.0, tau;
    if (fabs(acceleration) * angle < 1e-6 * speed * speed)
        tau = angle / speed;
    else
        tau = (sqrt(fmax(speed * speed + 2.0 * acceleration * angle, 0.0)) - speed)
            / acceleration;
    d->commute_delay = (uint32_t)(tau * d->tick_hz + 0.5);
    d->interval = (uint32_t)(PI_ / 3.0 / speed * d->tick_hz + 0.5);
}

/* The detector over the period that ended: a crossing found, confirmed or not. */
static void detect(drive *d, const bldcsim_commutation_inputs *in)
{
    const double *v = in->terminal_means_v;
    int floating = FLOATING[d->sector];
    double v_floating = v[floating];
    double seen = 1.5 * (v_floating - (v[0] + v[1] + v[2]) / 3.0);
    double oriented = seen * SLOPE[d->sector];   /* past zero: > 0, in either sense (the
                                                   * EMF's sign turns with the speed's) */
    uint32_t sample_at = d->now - d->period_ticks / 2;   /* the period's middle */
    int off_rails = v_floating > CLAMP_SHARE * in->dc_voltage_v
        && v_floating < (1.0 - CLAMP_SHARE) * in->dc_voltage_v;
    if (d->crossed)
        return;
    if ((int32_t)(d->now - d->period_ticks - d->commutated_at) < (int32_t)d->blank_ticks)
        return;                                  /* blanked: the whole period after it */
    if (!d->clamp_over) {
        /* The outgoing phase's diode still clamps, or did in part of this period. */
        d->clamp_over = off_rails;
        return;
    }
    if (oriented <= ZERO_BAND * in->dc_voltage_v) {
        d->seen_before = 1;
        d->before_at = sample_at;
        d->before_value = oriented;
        d->after_count = 0;
        return;
    }
    if (d->from_rest && !d->seen_before)
        return;                                  /* (a parked rotor still swinging back) */
    if (d->after_count++ == 0) {
        d->after_at = sample_at;
        d->after_value = oriented;
    }
    if (d->after_count < CONFIRM_SAMPLES)
        return;
    d->crossed = 1;
    if (d->seen_before) {
        double share = fmin(fmax(-d->before_value / (d->after_value - d->before_value), 0.0),
                            1.0);
        double speed, acceleration, limit, mean, interval;
        uint32_t crossing = d->before_at
            + (uint32_t)(share * (double)(uint32_t)(d->after_at - d->before_at) + 0.5);
        d->good_streak++;
        d->bad_streak = 0;
        if (d->from_rest) {
            /* 60 degrees from rest: the speed at the crossing, were the acceleration uniform,
             * is twice the mean. It is not (the pair's torque grows as the rotor turns into
             * its sector), so the 30 degrees on cannot be timed from it: commutate now, 30
             * degrees early, and time the next from the next interval. */
            double rise = (double)(uint32_t)(crossing - d->mode_since) / d->tick_hz;
            d->mean_speed_e = 2.0 * (PI_ / 3.0) / rise;
            d->mean_interval_s = 0.0;
            d->from_rest = 0;
            d->commute_delay = 0;
            d->interval = (uint32_t)(rise / 2.0 * d->tick_hz + 0.5);
        } else {
            interval = (double)(uint32_t)(crossing - d->crossing_at) / d->tick_hz;
            mean = PI_ / 3.0 / interval;
            limit = ACCELERATION_LIMIT * mean / interval;
            acceleration = (mean - d->mean_speed_e) / (0.5 * (interval + d->mean_interval_s));
            acceleration = fmin(fmax(acceleration, -limit), limit);
            speed = mean + 0.5 * acceleration * interval;
            d->mean_speed_e = mean;
            d->mean_interval_s = interval;
            time_to_commutation(d, speed, acceleration);
        }
        d->have_interval = 1;
        d->crossing_at = crossing;
    } else {                                     /* past zero at once: a clamp, or late */
        d->good_streak = 0;
        d->bad_streak++;
        d->crossing_at = d->after_at;
        d->commute_delay = d->have_interval ? d->interval / 2 : 0;
    }
    d->crossing_middle = sector_middle_rad(d->sector);
}

/* The centre-aligned period of the duty on the sector's pair, commutated at the share
 * `commutation` of the period (1: not in it), into the outputs. */
static void period(drive *d, double duty, double commutation, bldcsim_commutation_outputs *out)
{
    double shares[3] = {1.0, 1.0, 1.0};
    int kinds[3] = {0, 0, 0};                    /* 1: PWM off, 2: PWM on, 3: commutate */
    int n = 0, on = duty > 0.0, sector = d->sector;
    if (duty > 0.0 && duty < 1.0) {
        shares[n] = 0.5 * duty; kinds[n++] = 1;
        shares[n] = 1.0 - 0.5 * duty; kinds[n++] = 2;
    }
    if (commutation < 1.0) {
        int at = n;
        while (at > 0 && shares[at - 1] > commutation) {
            shares[at] = shares[at - 1];
            kinds[at] = kinds[at - 1];
            at--;
        }
        shares[at] = commutation;
        kinds[at] = 3;
        n++;
    }
    pair_legs(d, sector, on, out->legs);
    for (int j = 0; j < 3; j++) {
        out->edge_shares[j] = j < n ? shares[j] : 1.0;
        if (j >= n)
            continue;
        if (kinds[j] == 3)
            sector = next_sector(sector, d->sense);
        else
            on = kinds[j] == 2;
        pair_legs(d, sector, on, out->later_legs[j]);
    }
}

/* The conducting pair's current, (i_up - i_down)/2: positive motoring in the sense. */
static double pair_current(const drive *d, const bldcsim_commutation_inputs *in)
{
    int up = 0, down = 0;
    for (int x = 0; x < 3; x++) {
        int leg = d->sense * PAIR[d->sector][x];
        if (leg > 0) up = x;
        if (leg < 0) down = x;
    }
    return 0.5 * (in->currents_a[up] - in->currents_a[down]);
}

static double current_pi(drive *d, double reference, double current)
{
    double error = reference - current;
    double duty = (d->kp * error + d->integral) / d->dc_voltage;
    if ((duty < 1.0 || error < 0.0) && (duty > 0.0 || error > 0.0))
        d->integral += d->ki * error * d->period_s;
    return fmin(fmax(duty, 0.0), 1.0);
}

int bldcsim_commutation_step(void *state, const bldcsim_commutation_inputs *in,
                             bldcsim_commutation_outputs *out)
{
    drive *d = state;
    double commutation = 1.0, duty = 0.0, current;
    d->now += d->period_ticks;
    current = pair_current(d, in);
    out->torque_estimate_nm = d->sense * d->torque_per_amp * current;
    out->angle_e_rad = NAN;
    out->speed_rad_s = NAN;
    switch (d->mode) {
    case COASTING:
        for (int x = 0; x < 3; x++)
            out->legs[x] = 0.0;
        for (int j = 0; j < 3; j++)
            out->edge_shares[j] = 1.0;
        if ((uint32_t)(d->now - d->mode_since) >= d->coast_ticks) {
            enter(d, ALIGNING);
            d->swing_current = 0.0;
        }
        return 0;
    case ALIGNING:
        align_period(d->align_duty, out);
        if (!still(d, in))
            d->still_since = d->now;
        if ((uint32_t)(d->now - d->mode_since) >= d->align_ticks
                && ((uint32_t)(d->now - d->still_since) >= d->still_ticks
                    || (uint32_t)(d->now - d->mode_since) >= d->still_wait_ticks)) {
            /* From sector 3's middle the next sector's crossing lies 60 degrees ahead. */
            enter_sector(d, next_sector(PARKED_SECTOR, d->sense), d->now);
            d->blank_ticks = 0;
            d->from_rest = 1;
            d->integral = 0.0;
            enter(d, STARTING);
        }
        return 0;
    default:
        break;
    }
    detect(d, in);
    if (d->bad_streak >= DESYNC_CROSSINGS || (d->mode == STARTING && !d->have_interval
            && (uint32_t)(d->now - d->mode_since) > (uint32_t)(START_TIMEOUT_S * d->tick_hz))) {
        restart(d);
        for (int x = 0; x < 3; x++)
            out->legs[x] = 0.0;
        for (int j = 0; j < 3; j++)
            out->edge_shares[j] = 1.0;
        return 0;
    }
    if (d->mode == STARTING && d->good_streak >= START_CROSSINGS)
        enter(d, RUNNING);
    if (d->have_interval) {
        double omega_e = d->mean_speed_e;
        uint32_t since_crossing = d->now - d->crossing_at;
        if (d->mode == RUNNING) {
            out->speed_rad_s = d->sense * omega_e / d->pole_pairs;
            out->angle_e_rad = d->crossing_middle
                + d->sense * fmin(omega_e * since_crossing / d->tick_hz, PI_ / 3.0);
        }
        /* No crossing for two intervals: take one now, a bad one. */
        if (!d->crossed && d->interval > 0
                && (uint32_t)(d->now - d->crossing_at) > 2u * d->interval) {
            d->crossed = 1;
            d->crossing_at = d->now;
            d->commute_delay = 0;
            d->good_streak = 0;
            d->bad_streak++;
        }
    }
    if (d->crossed) {
        /* The timer: due at the crossing plus the delay, now or within the period ahead. */
        uint32_t due = d->crossing_at + d->commute_delay;
        int32_t ahead = (int32_t)(due - d->now);
        if (ahead <= 0) {
            enter_sector(d, next_sector(d->sector, d->sense), d->now);
            d->blank_ticks = d->interval / 4;    /* 15 degrees */
            current = pair_current(d, in);
        } else if ((uint32_t)ahead < d->period_ticks) {
            commutation = (double)ahead / d->period_ticks;
        }
    }
    if (d->mode == RUNNING)
        duty = current_pi(d, d->sense * in->torque_reference_nm / d->torque_per_amp, current);
    else
        duty = current_pi(d, d->start_current, current);
    period(d, duty, commutation, out);
    if (commutation < 1.0) {
        enter_sector(d, next_sector(d->sector, d->sense),
                     d->now + (uint32_t)(commutation * d->period_ticks));
        d->blank_ticks = d->interval / 4;        /* 15 degrees */
    }
    return 0;
}
