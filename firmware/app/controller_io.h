/**
 * @file controller_io.h
 * @brief The controller's side of the LCM interface, shared by the controller node and
 *        the in-process SIL runner: message <-> controller conversions, one controller
 *        cycle over LCM messages with static encode buffers, and loop timing statistics.
 *
 * Host only. Nothing here allocates: messages are decoded into and encoded from buffers
 * inside sbms_ctlio_t, which the caller owns (normally a static object).
 */
#ifndef SBMS_APP_CONTROLLER_IO_H
#define SBMS_APP_CONTROLLER_IO_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#include <lcm/lcm.h>

#include "sbms_command_t.h"
#include "sbms_ee_goal_t.h"
#include "sbms_goal_t.h"
#include "sbms_health_t.h"
#include "sbms_state_t.h"
#include "sbms_telemetry_t.h"

#include "controller.h"
#include "goal_auth.h"
#include "sbms_logq.h"
#include "sbms_ratelog.h"

/** Counters in the controller's health message (sbms_ctlio_health). */
#define SBMS_CTLIO_HEALTH_MAX 48

/** Default period of the health message (us, on the controller's clock). */
#define SBMS_CTLIO_HEALTH_PERIOD_US 1000000

/* ---- timing statistics -------------------------------------------------------------- */

/** Bins of the log-spaced histogram: 1 % wide, from 0.01 us to about 10 s. */
#define SBMS_STATS_BINS 2100

/**
 * Fixed-size statistics of a non-negative quantity (a time in microseconds): count, sum,
 * exact max, and percentiles from a histogram with 1 % relative resolution.
 */
typedef struct {
    int64_t count;                      /**< samples added */
    double sum;                         /**< their sum (us) */
    double max;                         /**< the largest (us), exact */
    int64_t zeros;                      /**< samples below the first bin (<= 0.01 us) */
    int64_t bins[SBMS_STATS_BINS];      /**< counts per log bin (64 bits: no wrap in any run) */
} sbms_stats_t;

/** Empties a statistics object. */
void sbms_stats_reset(sbms_stats_t *s);

/** Adds one sample (us); negative values count as zero, NaN is ignored. O(1). */
void sbms_stats_add(sbms_stats_t *s, double value_us);

/**
 * Returns the p-quantile (0 <= p <= 1) to within 1 % (the upper edge of its bin, never
 * above the max); 0 for no samples. O(bins).
 */
double sbms_stats_quantile(const sbms_stats_t *s, double p);

/** Writes {"p50":..,"p90":..,"p99":..,"p999":..,"max":..,"mean":..,"n":..} (no newline);
 * returns as snprintf. */
int sbms_stats_json(const sbms_stats_t *s, char *buf, size_t len);

/** Upper edges (us) of the lateness histogram in the summary (sbms_stats_hist_json). */
#define SBMS_STATS_HIST_EDGES {1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0, 200.0, 500.0, 1000.0}

/**
 * Counts per range of a histogram with nedges ascending edges e (us): counts[0] below e[0],
 * counts[i] in [e[i-1], e[i]), counts[nedges] at or above the last; each sample is placed
 * by its 1 % bin (the lower edge of the bin), so a value within 1 % of an edge may be
 * counted in the range below it. Writes {"edges_us":[..],"counts":[..]} (no newline).
 * @return as snprintf; -1 if nedges is not in 1..32.
 */
int sbms_stats_hist_json(const sbms_stats_t *s, const double *edges, int nedges, char *buf, size_t len);

/* ---- conversions -------------------------------------------------------------------- */

/** Fills a controller measurement from a state message received at rx_utime (us). O(n). */
void sbms_ctlio_meas_from_state(const sbms_state_t *msg, int64_t rx_utime, sbms_controller_meas_t *meas);

/** Fills a controller goal from a goal message that arrived at wall time now_wall_us
 * (CLOCK_REALTIME, as LCM's utime); age_us = now_wall_us - msg->utime, saturated. O(n). */
void sbms_ctlio_goal_from_msg(const sbms_goal_t *msg, int64_t now_wall_us, sbms_controller_goal_t *goal);

/** An end-effector goal message as the controller takes it (age from utime as for goals). */
void sbms_ctlio_ee_goal_from_msg(const sbms_ee_goal_t *msg, int64_t now_wall_us, sbms_controller_ee_goal_t *goal);

/** Fills a command message from a cycle's output; extra_faults are ORed in. O(n). */
void sbms_ctlio_command_from_output(const sbms_controller_output_t *out, unsigned extra_faults,
                                    sbms_command_t *msg);

/* ---- one controller over LCM -------------------------------------------------------- */

/** Channel names, decode/encode buffers and counters of one controller on LCM. */
typedef struct {
    lcm_t *lcm;                          /**< transport, not owned; NULL: encode only (no publish) */
    lcm_t *lcm_telemetry;                /**< where telemetry goes (not owned; default: lcm), see sbms_ctlio_set_telemetry_lcm */
    sbms_controller_t *ctl;              /**< the controller, not owned */
    char ch_state[96];                   /**< <prefix>SBMS_STATE */
    char ch_command[96];                 /**< <prefix>SBMS_COMMAND */
    char ch_goal[96];                    /**< <prefix>SBMS_GOAL */
    char ch_telemetry[96];               /**< <prefix>SBMS_TELEMETRY */
    char ch_health[96];                  /**< <prefix>SBMS_HEALTH */
    char ch_ee_goal[96];                 /**< <prefix>SBMS_EE_GOAL */
    lcm_subscription_t *sub_state;       /**< state subscription (NULL if not subscribed) */
    lcm_subscription_t *sub_goal;        /**< goal subscription */
    lcm_subscription_t *sub_ee_goal;     /**< end-effector goal subscription */
    sbms_goal_auth_t *auth;              /**< goal authentication (not owned); NULL: goals are not authenticated */

    /* latest inputs */
    sbms_state_t state_rx;               /**< decode buffer of the state handler */
    int state_unused;                    /**< 1 while a state taken has not been used by a cycle */
    sbms_goal_t goal_msg;                /**< decode buffer of the latest goal */
    sbms_ee_goal_t ee_goal_msg;          /**< decode buffer of the latest end-effector goal */
    int have_state;                      /**< 1 once a message of the stream was taken (for the loss count) */
    int64_t last_rx_seq;                 /**< seq of the stream's latest message (for the loss count) */
    int plant_done;                      /**< 1 once a state with the plant's FINAL flag arrived */
    int64_t first_rx_mono_us;            /**< CLOCK_MONOTONIC time the first state arrived (us; 0: none) */
    int64_t last_rx_mono_us;             /**< ... and the latest one (exchange rate = states / span) */

    /* outputs of the last cycle */
    sbms_controller_output_t out;        /**< the controller's output */
    sbms_command_t cmd_msg;              /**< the command message */
    sbms_telemetry_t tel_msg;            /**< the telemetry message */
    uint8_t cmd_buf[512];                /**< encoded command */
    uint8_t tel_buf[2048];               /**< encoded telemetry */
    int cmd_len;                         /**< bytes in cmd_buf */
    int tel_len;                         /**< bytes in tel_buf */

    /* counters (monotonic) */
    int64_t states_received;             /**< state messages decoded */
    int64_t states_undecodable;          /**< state messages that failed to decode (or were not exactly one message) */
    int64_t states_superseded;           /**< realtime: states overwritten before a cycle used them */
    int64_t states_lost;                 /**< gaps in the seq of the stream's messages (lost in transport; rejected states do not count, nor jumps above 1000) */
    int64_t goals_received;              /**< goal messages decoded */
    int64_t goals_undecodable;           /**< goal messages that failed to decode (or were not exactly one message) */
    int64_t messages_wrong_length;       /**< state or goal messages with bytes after a valid encoding (also counted undecodable) */
    int64_t goals_auth_rejected;         /**< goals refused by authentication (unsigned, bad tag, replayed, ...) */
    int64_t commands_sent;               /**< commands published (or encoded, without LCM) */
    int64_t commands_no_state;           /**< of those, answering no state (state_seq < 0: before the first state) */
    int64_t telemetry_sent;              /**< telemetry published */
    int64_t publish_errors;              /**< lcm_publish or encode failures */
    int64_t overruns;                    /**< cycles that started more than half a period late (set by the loop) */
    int plan_steps_cycle_max;            /**< most prediction steps done in one cycle (work per cycle, not time) */
    int64_t cycles_skipped;              /**< deadlines missed entirely and skipped (set by the loop) */
    int64_t states_wrong_size;           /**< states of the stream rejected for their n (the size part of the controller's states_invalid) */
    int64_t states_nonfinite;            /**< ... for a non-finite q, qd or twist (the rest of states_invalid) */
    int64_t health_sent;                 /**< health messages published (or encoded, without LCM) */
    unsigned faults_seen;                /**< OR of the faults of every command */
    uint64_t cmd_hash;                   /**< FNV-1a over every encoded command (determinism) */

    /* timing of the cycles run through sbms_ctlio_cycle */
    sbms_stats_t compute_stats;          /**< compute time: update + command encode (us) */
    sbms_stats_t lateness_stats;         /**< wake-up lateness against the deadline (us) */
    sbms_stats_t rx_queue_stats;         /**< realtime: kernel receive stamp to handler (us) */

    /* health (sbms_ctlio_health): every health_period_us of the controller's clock */
    int64_t health_period_us;            /**< period (us) [SBMS_CTLIO_HEALTH_PERIOD_US] */
    int64_t health_next_us;              /**< when the next one is due (controller's clock, us) */
    int health_started;                  /**< 1 once health_next_us is set */
    int health_fresh;                    /**< 1 if the last cycle made a health message (in health_buf) */
    sbms_health_t health_msg;            /**< the message (points into the arrays below) */
    char *health_names[SBMS_CTLIO_HEALTH_MAX];     /**< counter names (static strings) */
    int64_t health_values[SBMS_CTLIO_HEALTH_MAX];  /**< their values */
    uint8_t health_buf[4096];            /**< encoded health */
    int health_len;                      /**< bytes in health_buf */

    /* rate-limited reports (sbms_ctlio_report): one kind each, at most a line a second */
    int64_t report_verdicts;             /**< goal verdicts already reported */
    sbms_ratelog_t log_goal;             /**< goals rejected */
    sbms_ratelog_t log_stream;           /**< states rejected as implausible (out of order, seq jump, time warp) */
    sbms_ratelog_t log_invalid;          /**< states of the stream with a wrong size or non-finite values */
    sbms_ratelog_t log_undecodable;      /**< state or goal messages that did not decode */
    sbms_ratelog_t log_publish;          /**< publish or encode failures */
    sbms_ratelog_t log_auth;             /**< goals refused by authentication */
    const sbms_logq_t *logq;             /**< the node's log ring (its drops: log_dropped), or NULL */
} sbms_ctlio_t;

/** What to do when a state message arrives (sbms_ctlio_subscribe). */
typedef enum {
    SBMS_CTLIO_STORE = 0,    /**< keep it as the latest (realtime: the loop runs the cycles) */
    SBMS_CTLIO_ANSWER = 1    /**< run a cycle at once and publish its command (lockstep) */
} sbms_ctlio_on_state_t;

/**
 * Initializes the I/O of a controller: channel names from prefix, counters zero.
 * @return 0; -1 if the prefix is too long.
 */
int sbms_ctlio_init(sbms_ctlio_t *io, sbms_controller_t *ctl, lcm_t *lcm, const char *prefix);

/**
 * Sends telemetry through another LCM instance (e.g. another multicast port that only the
 * logger listens to, so that the plant's receive path never sees it); NULL: back to lcm.
 */
void sbms_ctlio_set_telemetry_lcm(sbms_ctlio_t *io, lcm_t *lcm_telemetry);

/**
 * Subscribes to state and goal. With SBMS_CTLIO_ANSWER each state (except the plant's
 * final one) is answered at once: time = the state's utime (simulation time), exactly one
 * command per state, state_seq = its seq.
 * @return 0; -1 if there is no LCM instance or a subscription failed.
 */
int sbms_ctlio_subscribe(sbms_ctlio_t *io, sbms_ctlio_on_state_t on_state);

/** Unsubscribes (safe to call twice). */
void sbms_ctlio_close(sbms_ctlio_t *io);

/** Takes a decoded state (as the subscription does): counts transport loss, flags the
 * plant's end, and gives it to the controller (sbms_controller_take_state), received at
 * rx_utime (us, the controller's clock). */
void sbms_ctlio_take_state(sbms_ctlio_t *io, const sbms_state_t *msg, int64_t rx_utime);

/**
 * Receive time of an LCM message on the monotonic clock (us): LCM stamps messages with the
 * kernel's receive time (SO_TIMESTAMP, CLOCK_REALTIME) when the datagram arrives, so the
 * time spent queued (in the socket or in LCM's queue) is now_realtime - recv_utime;
 * the result is now_monotonic minus that (a stamp ahead of the wall clock counts as 0).
 */
int64_t sbms_ctlio_rx_mono_us(const lcm_recv_buf_t *rbuf);

/** Wall clock (CLOCK_REALTIME) in microseconds, LCM's utime convention. */
int64_t sbms_ctlio_wall_us(void);

/**
 * Writes what an operator must see on f, each kind at most once a second with the count
 * suppressed since its last line (sbms_ratelog.h): goal rejections (the reason and, for an
 * infeasible goal, the torque it needs and the shortest feasible duration), implausible
 * states (out of order, seq jumps, time warps), invalid states (size, non-finite),
 * undecodable messages, publish errors.
 */
void sbms_ctlio_report(sbms_ctlio_t *io, FILE *f, const char *who);

/** At exit: sbms_ctlio_report once more, then what each kind still has suppressed. */
void sbms_ctlio_report_flush(sbms_ctlio_t *io, FILE *f, const char *who);

/**
 * Sets the health period (us, on the controller's clock: simulation time in lockstep);
 * <= 0 gives SBMS_CTLIO_HEALTH_PERIOD_US.
 */
void sbms_ctlio_set_health_period(sbms_ctlio_t *io, int64_t period_us);

/**
 * Makes the health message (sbms.health_t, node "sbms-controller") at utime (us) from the
 * counters: encodes it into health_buf (static; encoding does not allocate) and publishes
 * it on <prefix>SBMS_HEALTH when there is an LCM instance. final marks the last one.
 * sbms_ctlio_cycle calls it with final = 0 every health period; the node calls it with
 * final = 1 at exit. Names and values: see firmware/app/README.md ("Health").
 * @return 0; -1 if encoding or publishing failed (counted in publish_errors).
 */
int sbms_ctlio_health(sbms_ctlio_t *io, int64_t utime, int final);

/**
 * Runs one controller cycle at now_us on the latest state, then encodes the command and
 * the telemetry and publishes both when there is an LCM instance. The compute time
 * (update + command encode) is measured here with CLOCK_MONOTONIC; lateness_us is the
 * caller's (0 in lockstep). Both go into the telemetry and the statistics. extra_faults
 * (e.g. OVERRUN) are ORed into both messages. When a health period has passed on the
 * cycle's clock (now_us), a health message follows (health_fresh says so).
 * @return 0; -1 if encoding or publishing failed (counted).
 */
int sbms_ctlio_cycle(sbms_ctlio_t *io, int64_t now_us, unsigned extra_faults, double lateness_us);

/** Monotonic clock in microseconds (CLOCK_MONOTONIC). */
int64_t sbms_ctlio_mono_us(void);

/**
 * Writes the controller's JSON summary object (no newline): cycles, timing, overruns,
 * message counters, final mode, faults seen and the controller counters; `extra` (may be
 * NULL or "") is inserted verbatim as further members ("\"k\":v,...").
 * @return as snprintf.
 */
int sbms_ctlio_summary_json(const sbms_ctlio_t *io, const char *extra, char *buf, size_t len);

#endif /* SBMS_APP_CONTROLLER_IO_H */
