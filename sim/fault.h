/**
 * @file fault.h
 * @brief The fault model of a scenario: sensor, actuator, plant and transport faults, each
 *        active over [t0, t1) of simulated time, parsed from JSON, applied deterministically
 *        for a seed.
 *
 * Where each class acts (the same in sbms-sil --scenario and sbms-plant --faults):
 *   sensor     on the state message the plant node made, before it is encoded and sent
 *              (what the plant reports): sbms_fault_apply_sensor, the node's state hook;
 *   actuator   on the torque the plant applies in each plant step, after the node's own
 *              saturation at the model's limit (what the actuators give):
 *              sbms_fault_apply_actuator, the node's torque hook;
 *   plant      payload capture: a point mass (and inertia) added to the last link at the
 *              end-effector point at t0, unknown to the controller (sbms_plant_add_tip_mass),
 *              from the torque hook at the first step at or after t0;
 *   transport  one sbms_fault_net_config_t per direction (state: plant -> controller,
 *              command: controller -> plant) and floods of extra packets; used by the
 *              runner that owns the channels (sbms-sil).
 *
 * JSON (an array "faults" of objects; t0 defaults to 0, t1 to forever; "joints": a list of
 * joint indices, default all; a per-joint value is a number or an array of n numbers):
 *   {"type": "sensor.noise",       "q_sigma": R, "qd_sigma": R}      Gaussian, per sample
 *   {"type": "sensor.bias",        "q": R, "qd": R}                  added
 *   {"type": "sensor.quantize",    "counts_per_rev": N}              q to encoder counts (qd kept)
 *   {"type": "sensor.glitch",      "q": R, "qd": R}                  added to one sample (the first at or after t0)
 *   {"type": "sensor.stuck"}                                         q, qd frozen at their first value in the window
 *   {"type": "sensor.twist_noise", "v_sigma": R, "w_sigma": R}       Gaussian on the base twist (m/s, rad/s)
 *   {"type": "actuator.bias",      "tau": R}                         added (N m)
 *   {"type": "actuator.scale",     "scale": R}                       multiplied
 *   {"type": "actuator.saturation","tau_max": R}                     a lower limit |tau| <= tau_max (N m)
 *   {"type": "actuator.dead"}                                        zero torque
 *   {"type": "actuator.lag",       "tau_s": R}                       first order, time constant (s)
 *   {"type": "plant.payload",      "mass": R, "inertia": R|[[3x3]], "com": [3]}  at t0 (kg, kg m^2,
 *                                  m: its centre from the end-effector point, last-link frame; default 0)
 *   {"type": "transport.flood",    "channel": "state"|"command", "rate_hz": R,
 *                                  "kind": "garbage"|"truncated"|"replay"|"mixed"}
 * and an object "transport": {"state": NET, "command": NET}, NET with the fields of
 * sbms_fault_net_config_t, times in seconds: p_drop, ge: {p_good_to_bad, p_bad_to_good,
 * loss_good, loss_bad}, delay_s, jitter_s, jitter ("uniform"|"gaussian"), p_reorder,
 * reorder_s, p_duplicate, p_corrupt, corrupt_bits_max, stalls: [[t0, t1], ...],
 * stall_mode ("hold"|"drop"). Unknown keys are errors (a typo must not disable a fault).
 *
 * Host only (cJSON at parse time); applying allocates nothing.
 */
#ifndef SBMS_SIM_FAULT_H
#define SBMS_SIM_FAULT_H

#include <stddef.h>
#include <stdint.h>

#include <cjson/cJSON.h>

#include "sbms_state_t.h"

#include "fault_net.h"
#include "plant.h"

/** Faults per scenario at most. */
#define SBMS_FAULT_MAX 32

/** Kinds of fault. */
typedef enum {
    SBMS_FAULT_SENSOR_NOISE = 0,
    SBMS_FAULT_SENSOR_BIAS,
    SBMS_FAULT_SENSOR_QUANTIZE,
    SBMS_FAULT_SENSOR_GLITCH,
    SBMS_FAULT_SENSOR_STUCK,
    SBMS_FAULT_SENSOR_TWIST_NOISE,
    SBMS_FAULT_ACT_BIAS,
    SBMS_FAULT_ACT_SCALE,
    SBMS_FAULT_ACT_SATURATION,
    SBMS_FAULT_ACT_DEAD,
    SBMS_FAULT_ACT_LAG,
    SBMS_FAULT_PLANT_PAYLOAD,
    SBMS_FAULT_FLOOD,
    SBMS_FAULT_KINDS
} sbms_fault_kind_t;

/** Flood packet kinds. */
typedef enum {
    SBMS_FAULT_FLOOD_GARBAGE = 0,    /**< random bytes of a random length */
    SBMS_FAULT_FLOOD_TRUNCATED = 1,  /**< a real message cut short */
    SBMS_FAULT_FLOOD_REPLAY = 2,     /**< an old message again (stale seq and time) */
    SBMS_FAULT_FLOOD_MIXED = 3       /**< each of the above in turn, chosen at random */
} sbms_fault_flood_kind_t;

/** One fault. */
typedef struct {
    sbms_fault_kind_t kind;
    double t0_s, t1_s;                 /**< active over [t0, t1) of simulated time (s) */
    unsigned joints;                   /**< bit j: applies to joint j */
    double a[SBMS_MAX_DOF];            /**< first parameter per joint (q_sigma, q bias, tau bias, scale, tau_max, tau_s) */
    double b[SBMS_MAX_DOF];            /**< second parameter per joint (qd_sigma, qd bias) */
    double x;                          /**< scalar parameter (counts_per_rev, v_sigma, mass, rate_hz) */
    double y;                          /**< second scalar (w_sigma) */
    double inertia[9];                 /**< payload inertia about its centre (kg m^2) */
    double com[3];                     /**< payload centre from the end-effector point, last-link frame (m) */
    int channel;                       /**< flood: 0 state, 1 command */
    sbms_fault_flood_kind_t flood;     /**< flood kind */
    /* run state */
    int done;                          /**< glitch applied / payload attached */
    int frozen;                        /**< stuck: values captured */
    double frozen_q[SBMS_MAX_DOF], frozen_qd[SBMS_MAX_DOF];
    double lag_y[SBMS_MAX_DOF];        /**< lag: filter output (N m) */
    int lag_init;
} sbms_fault_t;

/** Counters of what the faults did. */
typedef struct {
    long long states_faulted;          /**< state messages changed by a sensor fault */
    long long steps_faulted;           /**< plant steps whose torque an actuator fault changed */
    long long payloads_attached;       /**< payload captures done */
    long long payload_errors;          /**< payload captures that failed (not positive definite) */
} sbms_fault_counters_t;

/** The faults of a scenario, with their PRNG and run state. Caller-owned. */
typedef struct {
    int n;                                 /**< joints */
    int count;                             /**< faults used */
    sbms_fault_t f[SBMS_FAULT_MAX];
    int have_net[2];                       /**< 1: transport config given for state [0] / command [1] */
    sbms_fault_net_config_t net[2];        /**< transport faults: [0] state, [1] command */
    uint64_t rng_sensor[4];                /**< sensor noise stream */
    uint64_t rng_flood[4];                 /**< flood stream */
    int payload_configured;                /**< 1 if a payload capture is configured (momentum and energy jump then) */
    sbms_fault_counters_t counters;
    sbms_state_t last_true;                /**< the latest state before the sensor faults (for logs) */
    int have_last_true;
} sbms_fault_set_t;

/** Empties a fault set for n joints, seeding its PRNG streams. */
void sbms_fault_set_init(sbms_fault_set_t *fs, int n, uint64_t seed);

/**
 * Parses the faults of a scenario: `faults` (an array, may be NULL) and `transport` (an
 * object, may be NULL) into fs (initialized for n joints). On error returns -1 with one
 * line in err naming the element and field ("faults[2].q_sigma: must be >= 0"); 0 on
 * success.
 */
int sbms_fault_set_parse(sbms_fault_set_t *fs, const cJSON *faults, const cJSON *transport, char *err,
                         size_t err_size);

/**
 * Checks the top-level keys of a scenario file (root, an object) against those of the
 * scenario format (sim/README.md): each reader takes what it needs (the plant `faults`
 * and `seed`, the relay `transport`, sbms-sil all of it, the fault-matrix checker
 * `expect`), so a misspelt key ("fualts") would run another scenario than the file's.
 * Returns 0, or -1 with "<key>: unknown key" in err.
 */
int sbms_fault_scenario_check_keys(const cJSON *root, char *err, size_t err_size);

/**
 * The first key of obj (an object) that is not one of keys (a NULL-terminated list), or
 * NULL if there is none.
 */
const char *sbms_fault_json_unknown_key(const cJSON *obj, const char *const keys[]);

/**
 * Reads one transport direction (NET, see the file comment) into cfg (zeroed first);
 * `where` prefixes the error text. Returns 0 or -1 with err set.
 */
int sbms_fault_net_config_from_json(const cJSON *obj, sbms_fault_net_config_t *cfg, const char *where,
                                    char *err, size_t err_size);

/**
 * Applies the sensor faults active at the message's time (utime) to msg, in the order of
 * the file; keeps a copy of the unchanged message in fs->last_true. O(n x faults).
 */
void sbms_fault_apply_sensor(sbms_fault_set_t *fs, sbms_state_t *msg);

/**
 * Applies the actuator faults active at the plant's time to tau_in (n), writing tau_out;
 * attaches a due payload to the plant first. dt_s is the plant step (for the lag).
 * O(n x faults).
 */
void sbms_fault_apply_actuator(sbms_fault_set_t *fs, sbms_plant_t *plant, double dt_s, const double tau_in[],
                               double tau_out[]);

/** Returns 1 if any fault of the set acts on the plant (actuator or payload). */
int sbms_fault_set_touches_plant(const sbms_fault_set_t *fs);

/** Returns 1 if any sensor fault is configured. */
int sbms_fault_set_has_sensor(const sbms_fault_set_t *fs);

/** Static name of a kind ("sensor.noise", ...). */
const char *sbms_fault_kind_str(sbms_fault_kind_t kind);

#endif /* SBMS_SIM_FAULT_H */
