/**
 * @file goal_auth.h
 * @brief Authenticated goals: HMAC-SHA-256 (libsodium) over the encoded goal, a sender id
 *        and a per-sender counter that must increase (the scheme of MAVLink 2 signing,
 *        with a counter instead of its timestamp).
 *
 * LCM has no authentication: any process that can reach the bus can publish a goal. With
 * a key, the controller node takes only goals whose tag verifies under the shared 32-byte
 * key and whose counter is above the last one accepted from that sender; it rejects, and
 * counts by reason, unsigned, forged or tampered (bad tag), and replayed or reordered-old
 * (counter not above the last) goals. The tag covers every field of the message (the tag
 * itself set to zeros while computing it), so no field can be changed without the key.
 * The counter is checked only after the tag verifies: a forged message cannot move it.
 *
 * Replay after a restart. The counters of the senders live in memory only; what a
 * restart forgets is covered by a floor: the node sets it to its own wall clock at start
 * (sbms_goal_auth_set_floor), and a counter at or below the floor is REPLAYED, from every
 * sender, known or not. This works because counters are wall-clock microseconds
 * (sbms-goal: counter = max(last + 1, now)): every goal signed before the restart carries
 * a counter below the start time, every goal signed after it one above.
 * Clock assumption: the senders' clocks do not lag the vehicle's. A sender whose clock
 * lags by d has its goals refused for d after a restart (it sees "replayed" in the node's
 * counters); a sender ahead is unaffected. The vehicle's clock must be set: one that
 * starts behind real time (an RTC reset) lowers the floor, and goals signed between the
 * floor and the start could be replayed once per sender. Tolerance: none (strict), and no
 * option for one: a tolerance t would accept again every goal captured in the last t
 * before the restart, the very replay the floor prevents.
 * Why a floor and not the counters persisted: a crash-safe write of each sender's counter
 * before its goal takes effect would put file I/O (fsync) in the handler of the real-time
 * loop, and a lost or late write would bring the replay back; the floor needs no I/O and
 * survives any crash.
 * Counters outside [1, SBMS_GOAL_AUTH_COUNTER_MAX] are OUT_OF_RANGE (one near INT64_MAX
 * would end its sender's goals). The node takes a message only if it is exactly one
 * encoding (controller_io.c): bytes appended to a signed goal make it undecodable.
 *
 *   tag = HMAC-SHA-256(key, "sbms-goal-v1" || encode(goal with tag = 0))
 *
 * Host code of the node (libsodium, file I/O for the key); no allocation after init.
 * States (plant -> controller) stay unsigned inside the vehicle: see docs/design-notes.md.
 */
#ifndef SBMS_APP_GOAL_AUTH_H
#define SBMS_APP_GOAL_AUTH_H

#include <stdint.h>

#include "sbms_ee_goal_t.h"
#include "sbms_goal_t.h"

#define SBMS_GOAL_AUTH_KEY_BYTES 32
#define SBMS_GOAL_AUTH_TAG_BYTES 32
/** The largest counter taken (and issued by sbms-goal): 9e15 us of the wall clock, the year
 *  2255; below 2^53, so exact as a double too. Counters are in [1, this]. */
#define SBMS_GOAL_AUTH_COUNTER_MAX INT64_C(9000000000000000)
/** Senders remembered at most (their last counter each). */
#define SBMS_GOAL_AUTH_SENDERS_MAX 16

/** What the check said of a goal. */
typedef enum {
    SBMS_GOAL_AUTH_OK = 0,            /**< valid tag, fresh counter: take it */
    SBMS_GOAL_AUTH_UNSIGNED = 1,      /**< the tag is all zeros */
    SBMS_GOAL_AUTH_BAD_TAG = 2,       /**< forged or tampered */
    SBMS_GOAL_AUTH_REPLAYED = 3,      /**< counter not above the sender's last accepted one, or at or below the floor */
    SBMS_GOAL_AUTH_TOO_MANY_SENDERS = 4, /**< a new sender while the table is full */
    SBMS_GOAL_AUTH_ERROR = 5,         /**< could not encode the message (cannot happen with the generated type) */
    SBMS_GOAL_AUTH_OUT_OF_RANGE = 6   /**< a valid tag, a counter outside [1, SBMS_GOAL_AUTH_COUNTER_MAX] */
} sbms_goal_auth_result_t;

/** The verifier: key, last counter per sender, rejection counters. */
typedef struct {
    uint8_t key[SBMS_GOAL_AUTH_KEY_BYTES];
    int nsenders;
    int64_t sender_id[SBMS_GOAL_AUTH_SENDERS_MAX];
    int64_t last_counter[SBMS_GOAL_AUTH_SENDERS_MAX];
    int64_t floor_counter;            /**< counters at or below this are replayed (the node's start time, us); 0 after init */
    int64_t accepted, unsigned_goals, bad_tag, replayed, too_many_senders, out_of_range;
} sbms_goal_auth_t;

/**
 * Reads a key file: a regular file of exactly 32 bytes, readable by its owner only (no
 * permission bits for group or others: mode 0600 or 0400).
 * @return 0; -1 with err set ("key FILE: mode 0644, must be 0600", "must be exactly 32
 *         bytes", the system's reason, ...).
 */
int sbms_goal_auth_load_key(const char *path, uint8_t key[SBMS_GOAL_AUTH_KEY_BYTES], char *err, int errlen);

/** Initializes libsodium (once per process) and the verifier with a key. @return 0; -1 if libsodium cannot start. */
int sbms_goal_auth_init(sbms_goal_auth_t *auth, const uint8_t key[SBMS_GOAL_AUTH_KEY_BYTES]);

/**
 * Sets the floor: from now on a counter at or below floor_counter is REPLAYED, from any
 * sender (the node calls it once, after init, with its wall clock at start in us).
 * @return 0; -1 for a floor outside [0, SBMS_GOAL_AUTH_COUNTER_MAX] (nothing changed).
 */
int sbms_goal_auth_set_floor(sbms_goal_auth_t *auth, int64_t floor_counter);

/** Checks a decoded goal; on OK remembers its counter. Counts every outcome. Cost: one HMAC over ~170 bytes. */
sbms_goal_auth_result_t sbms_goal_auth_check(sbms_goal_auth_t *auth, const sbms_goal_t *msg);

/** Signs a goal in place: sets sender_id and counter, then the tag. @return 0; -1 on failure. */
int sbms_goal_auth_sign(const uint8_t key[SBMS_GOAL_AUTH_KEY_BYTES], int64_t sender_id, int64_t counter,
                        sbms_goal_t *msg);

/**
 * Checks a decoded end-effector goal the same way, under the domain string
 * "sbms-ee-goal-v1" (a goal_t tag does not verify an ee_goal_t, nor the reverse); the
 * counter table is shared with goal_t. Cost: one HMAC over ~150 bytes.
 */
sbms_goal_auth_result_t sbms_goal_auth_check_ee(sbms_goal_auth_t *auth, const sbms_ee_goal_t *msg);

/** Signs an end-effector goal in place (sender_id, counter, tag). @return 0; -1 on failure. */
int sbms_goal_auth_sign_ee(const uint8_t key[SBMS_GOAL_AUTH_KEY_BYTES], int64_t sender_id, int64_t counter,
                           sbms_ee_goal_t *msg);

/** A static name of a result ("ok", "unsigned", "bad-tag", "replayed", "out-of-range", ...). */
const char *sbms_goal_auth_str(sbms_goal_auth_result_t r);

#endif /* SBMS_APP_GOAL_AUTH_H */
