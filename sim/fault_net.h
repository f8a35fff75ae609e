/**
 * @file fault_net.h
 * @brief A simulated lossy, delaying, reordering, duplicating, corrupting one-way channel,
 *        deterministic for a seed (the transport part of the fault injection).
 *
 * One sbms_fault_net_t models one direction of one link. The caller gives the clock:
 * every call takes `now_us`, int64 microseconds of one clock domain (simulated time in
 * sbms-sil, monotonic wall time in a relay), which must not decrease from call to call.
 *
 * What happens to a message given to sbms_fault_net_send, in this order (each decision
 * draws from its own pseudo-random stream, so enabling one fault does not change which
 * messages another fault hits):
 *   1. too long (> SBMS_FAULT_NET_MSG_MAX bytes): dropped (reason TOO_BIG);
 *   2. independent loss with probability p_drop (reason RANDOM);
 *   3. bursty loss, Gilbert-Elliott: the channel is in state GOOD or BAD; the message is
 *      lost with probability loss_good or loss_bad of the current state (reason BURST), then
 *      the state moves GOOD->BAD with probability p_good_to_bad, BAD->GOOD with
 *      p_bad_to_good (one transition per message sent). Stationary P(BAD) =
 *      p_gb / (p_gb + p_bg), stationary loss = (p_bg loss_good + p_gb loss_bad) / (p_gb + p_bg);
 *   4. delay: delay_us + jitter, jitter uniform in [0, jitter_us] (mean delay_us + jitter_us/2)
 *      or Gaussian with standard deviation jitter_us (mean delay_us; a total delay below 0
 *      is clamped to 0); then, with probability p_reorder, an extra reorder_us, so that
 *      later messages overtake it. Jitter reorders too, as real networks do: delivery is in
 *      order of due time (ties: in order of sending);
 *   5. corruption with probability p_corrupt: 1..corrupt_bits_max bits (uniform count,
 *      uniform distinct-or-not positions over the whole message) are flipped. The message
 *      keeps its length. For an LCM message this means: a flip in the first 8 bytes (the
 *      type fingerprint) or one that puts a length/count field out of range makes decoding
 *      fail; any other flip changes the content silently (LCM carries no checksum), which
 *      is the harder case the receiver has to survive;
 *   6. stall windows [t0_us, t1_us): nothing is delivered inside a window. With stall_mode
 *      HOLD a message due inside a window is held and delivered at t1_us (a router that
 *      buffers); with DROP a message due inside a window, or sent inside one, is lost
 *      (reason STALL; a link that is down);
 *   7. the queue is full (SBMS_FAULT_NET_CAPACITY messages in flight): dropped (OVERFLOW);
 *   8. duplication with probability p_duplicate: a second copy is queued, with its own
 *      delay draw (step 4) and its own corruption draw (step 5), subject to step 6 and 7.
 *
 * A config of all zeros is a perfect channel: every message is delivered at the time it is
 * sent, in order, unchanged.
 *
 * The PRNG is xoshiro256** (Blackman and Vigna 2018), seeded through splitmix64; the same
 * seed, config and sequence of calls give the same outputs, bit for bit, on every platform.
 *
 * Memory: the channel struct holds the whole queue (about 4.2 MiB at the default
 * capacity), caller-owned (static or allocated once); nothing allocates. send and poll are
 * O(log capacity).
 */
#ifndef SBMS_SIM_FAULT_NET_H
#define SBMS_SIM_FAULT_NET_H

#include <stddef.h>
#include <stdint.h>

/** Messages in flight at most (the queue capacity). */
#define SBMS_FAULT_NET_CAPACITY 4096
/** Longest message carried (bytes). */
#define SBMS_FAULT_NET_MSG_MAX 1024
/** Stall windows per channel at most. */
#define SBMS_FAULT_NET_STALLS_MAX 8
/** Largest delay, jitter or reorder hold accepted (us): 1000 s. */
#define SBMS_FAULT_NET_DELAY_MAX_US INT64_C(1000000000)
/** Largest number of bits a corruption flips. */
#define SBMS_FAULT_NET_CORRUPT_BITS_MAX 64

/** Return codes. */
enum {
    SBMS_FAULT_NET_OK = 0,        /**< done */
    SBMS_FAULT_NET_EARG = -1,     /**< NULL pointer, bad length, or the clock went backwards */
    SBMS_FAULT_NET_ECONFIG = -2,  /**< the config failed sbms_fault_net_config_check */
    SBMS_FAULT_NET_ESPACE = -3    /**< poll: the output buffer is shorter than the message (the message stays queued) */
};

/** Distribution of the delay jitter. */
typedef enum {
    SBMS_FAULT_NET_JITTER_UNIFORM = 0,   /**< uniform in [0, jitter_us] */
    SBMS_FAULT_NET_JITTER_GAUSSIAN = 1   /**< normal, mean 0, standard deviation jitter_us */
} sbms_fault_net_jitter_t;

/** What a stall window does to the messages due inside it. */
typedef enum {
    SBMS_FAULT_NET_STALL_HOLD = 0,   /**< held, delivered at the end of the window */
    SBMS_FAULT_NET_STALL_DROP = 1    /**< lost (also those sent inside the window) */
} sbms_fault_net_stall_mode_t;

/** Why a message was dropped (index into sbms_fault_net_counters_t.dropped). */
typedef enum {
    SBMS_FAULT_NET_DROP_RANDOM = 0,    /**< independent loss (p_drop) */
    SBMS_FAULT_NET_DROP_BURST = 1,     /**< Gilbert-Elliott loss */
    SBMS_FAULT_NET_DROP_STALL = 2,     /**< due or sent inside a DROP stall window */
    SBMS_FAULT_NET_DROP_OVERFLOW = 3,  /**< queue full */
    SBMS_FAULT_NET_DROP_TOO_BIG = 4,   /**< longer than SBMS_FAULT_NET_MSG_MAX */
    SBMS_FAULT_NET_DROP_REASONS = 5
} sbms_fault_net_drop_reason_t;

/** A stall window [t0_us, t1_us) in the caller's clock (us); t1_us > t0_us. */
typedef struct {
    int64_t t0_us;
    int64_t t1_us;
} sbms_fault_net_stall_t;

/** Channel faults. All zero = a perfect channel. Probabilities in [0, 1]; times in us, >= 0. */
typedef struct {
    double p_drop;              /**< independent loss probability */
    double ge_p_good_to_bad;    /**< Gilbert-Elliott: P(GOOD -> BAD) per message */
    double ge_p_bad_to_good;    /**< Gilbert-Elliott: P(BAD -> GOOD) per message */
    double ge_loss_good;        /**< loss probability in GOOD */
    double ge_loss_bad;         /**< loss probability in BAD */
    int64_t delay_us;           /**< fixed delay (us) */
    int64_t jitter_us;          /**< uniform width or Gaussian sigma (us) */
    sbms_fault_net_jitter_t jitter;  /**< jitter distribution */
    double p_reorder;           /**< probability of an extra hold of reorder_us */
    int64_t reorder_us;         /**< the extra hold (us); > 0 when p_reorder > 0 */
    double p_duplicate;         /**< probability of a second copy */
    double p_corrupt;           /**< probability of flipping bits */
    int corrupt_bits_max;       /**< flip 1..corrupt_bits_max bits (0 counts as 1) */
    int n_stalls;               /**< number of stall windows used, 0..SBMS_FAULT_NET_STALLS_MAX */
    sbms_fault_net_stall_t stalls[SBMS_FAULT_NET_STALLS_MAX];  /**< the windows, (n_stalls) */
    sbms_fault_net_stall_mode_t stall_mode;  /**< HOLD or DROP */
} sbms_fault_net_config_t;

/** Monotonic counters of one channel (messages). */
typedef struct {
    uint64_t sent;          /**< given to send (including those dropped) */
    uint64_t delivered;     /**< returned by poll */
    uint64_t dropped[SBMS_FAULT_NET_DROP_REASONS];  /**< dropped, by reason */
    uint64_t dropped_total; /**< sum of dropped[] */
    uint64_t duplicated;    /**< extra copies queued */
    uint64_t corrupted;     /**< copies queued with flipped bits */
    uint64_t delayed;       /**< copies queued with a delay > 0 */
    uint64_t reordered;     /**< copies given the extra reorder hold */
    uint64_t stall_held;    /**< copies held to the end of a HOLD stall window */
    uint64_t in_flight;     /**< queued now, not yet delivered */
    uint64_t in_flight_max; /**< the most queued at once */
    int64_t delay_sum_us;   /**< sum of the delays of the delivered copies (us) */
} sbms_fault_net_counters_t;

/** One queued copy (internal). */
typedef struct {
    int64_t due_us;     /**< delivery time */
    int64_t sent_us;    /**< time of sending */
    uint64_t order;     /**< tie-break: order of queueing */
    uint16_t len;       /**< bytes */
    uint8_t bytes[SBMS_FAULT_NET_MSG_MAX];
} sbms_fault_net_slot_t;

/** A channel: config, PRNG streams, the queue and the counters. Caller-owned. */
typedef struct {
    sbms_fault_net_config_t cfg;
    uint64_t rng[6][4];         /**< xoshiro256** states: drop, burst, delay, reorder, duplicate, corrupt */
    int ge_bad;                 /**< Gilbert-Elliott state: 1 = BAD */
    int64_t last_now_us;        /**< the latest clock value seen */
    uint64_t next_order;        /**< order of the next queued copy */
    int heap_n;                 /**< copies queued */
    uint16_t heap[SBMS_FAULT_NET_CAPACITY];      /**< min-heap of slot indices by (due_us, order) */
    uint16_t free_list[SBMS_FAULT_NET_CAPACITY]; /**< free slot indices */
    int free_n;                 /**< free slots */
    sbms_fault_net_counters_t counters;
    sbms_fault_net_slot_t slots[SBMS_FAULT_NET_CAPACITY];
} sbms_fault_net_t;

/**
 * Checks a config. Returns SBMS_FAULT_NET_OK, or SBMS_FAULT_NET_ECONFIG with a message
 * naming the field and the reason in err (err may be NULL; err_size bytes at most).
 */
int sbms_fault_net_config_check(const sbms_fault_net_config_t *cfg, char *err, size_t err_size);

/**
 * Initializes a channel with a copy of cfg (NULL: a perfect channel) and the seed.
 * Returns SBMS_FAULT_NET_OK, SBMS_FAULT_NET_EARG (ch NULL) or SBMS_FAULT_NET_ECONFIG.
 * O(capacity); the clock starts at INT64_MIN (any first now_us is accepted).
 */
int sbms_fault_net_init(sbms_fault_net_t *ch, const sbms_fault_net_config_t *cfg, uint64_t seed);

/**
 * Sends len bytes at now_us: queues 0, 1 or 2 copies with their delivery times, or drops.
 * Returns the number of copies queued (0, 1, 2), or SBMS_FAULT_NET_EARG (NULL pointer with
 * len > 0, or now_us before an earlier call's). O(log capacity).
 */
int sbms_fault_net_send(sbms_fault_net_t *ch, int64_t now_us, const void *bytes, size_t len);

/**
 * Takes the next copy due at or before now_us, in delivery order, into out (out_cap bytes).
 * Returns 1 with *len set, 0 if nothing is due, SBMS_FAULT_NET_ESPACE if out_cap is too
 * short (*len = the message's length, nothing taken) or SBMS_FAULT_NET_EARG.
 * O(log capacity).
 */
int sbms_fault_net_poll(sbms_fault_net_t *ch, int64_t now_us, void *out, size_t out_cap, size_t *len);

/**
 * Gives the delivery time of the next queued copy in *due_us. Returns 1 if there is one,
 * 0 if the queue is empty, SBMS_FAULT_NET_EARG for a NULL pointer. O(1).
 */
int sbms_fault_net_next_due(const sbms_fault_net_t *ch, int64_t *due_us);

/** Returns the channel's counters (NULL for a NULL channel). */
const sbms_fault_net_counters_t *sbms_fault_net_counters(const sbms_fault_net_t *ch);

/** Returns 1 if cfg is a perfect channel (all faults off), else 0. */
int sbms_fault_net_config_is_perfect(const sbms_fault_net_config_t *cfg);

/**
 * A uniform double in [0, 1) from a xoshiro256** state (53 bits), for the other fault
 * models (the sensor and actuator faults) to share the generator.
 */
double sbms_fault_rng_uniform(uint64_t state[4]);

/** A standard normal draw (Box-Muller, two uniforms per draw). */
double sbms_fault_rng_normal(uint64_t state[4]);

/** Seeds a xoshiro256** state from seed and a stream number through splitmix64. */
void sbms_fault_rng_seed(uint64_t state[4], uint64_t seed, uint64_t stream);

/** The next 64 bits of a xoshiro256** state. */
uint64_t sbms_fault_rng_next(uint64_t state[4]);

#endif /* SBMS_SIM_FAULT_NET_H */
