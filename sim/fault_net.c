/*
 * fault_net.c - the simulated lossy channel (fault_net.h).
 *
 * The queue is a binary min-heap of slot indices ordered by (due time, order of queueing),
 * over a fixed array of slots with a free list: no allocation, O(log capacity) per call.
 */
#include "fault_net.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

/* the PRNG streams, one per decision */
enum { RNG_DROP = 0, RNG_BURST = 1, RNG_DELAY = 2, RNG_REORDER = 3, RNG_DUP = 4, RNG_CORRUPT = 5 };

static uint64_t rotl(uint64_t x, int k)
{
    return (x << k) | (x >> (64 - k));
}

static uint64_t splitmix64(uint64_t *x)
{
    uint64_t z = (*x += UINT64_C(0x9E3779B97F4A7C15));
    z = (z ^ (z >> 30)) * UINT64_C(0xBF58476D1CE4E5B9);
    z = (z ^ (z >> 27)) * UINT64_C(0x94D049BB133111EB);
    return z ^ (z >> 31);
}

uint64_t sbms_fault_rng_next(uint64_t s[4])
{
    /* xoshiro256** 1.0 */
    const uint64_t result = rotl(s[1] * 5, 7) * 9;
    const uint64_t t = s[1] << 17;
    s[2] ^= s[0];
    s[3] ^= s[1];
    s[1] ^= s[2];
    s[0] ^= s[3];
    s[2] ^= t;
    s[3] = rotl(s[3], 45);
    return result;
}

void sbms_fault_rng_seed(uint64_t s[4], uint64_t seed, uint64_t stream)
{
    /* one splitmix64 sequence per stream: seed and stream mixed, then 4 outputs */
    uint64_t x = seed ^ (stream * UINT64_C(0xD1B54A32D192ED03));
    int i;
    for (i = 0; i < 4; ++i) {
        s[i] = splitmix64(&x);
    }
}

double sbms_fault_rng_uniform(uint64_t s[4])
{
    return (double)(sbms_fault_rng_next(s) >> 11) * 0x1.0p-53;
}

double sbms_fault_rng_normal(uint64_t s[4])
{
    /* Box-Muller; u1 in (0, 1] so that log is finite */
    const double u1 = 1.0 - sbms_fault_rng_uniform(s);
    const double u2 = sbms_fault_rng_uniform(s);
    return sqrt(-2.0 * log(u1)) * cos(6.283185307179586 * u2);
}

/* a uniform integer in [0, n), n > 0 (rejection-free multiply-shift; bias < 2^-32 for n < 2^32) */
static uint64_t rng_below(uint64_t s[4], uint64_t n)
{
    return (uint64_t)(sbms_fault_rng_uniform(s) * (double)n) % n;
}

static int bad_probability(double p)
{
    return !(p >= 0.0 && p <= 1.0);
}

static int cfg_fail(char *err, size_t err_size, const char *field, const char *why)
{
    if (err != NULL && err_size > 0) {
        (void)snprintf(err, err_size, "%s: %s", field, why);
    }
    return SBMS_FAULT_NET_ECONFIG;
}

int sbms_fault_net_config_check(const sbms_fault_net_config_t *cfg, char *err, size_t err_size)
{
    static const char *const prob_names[] = {
        "p_drop", "ge_p_good_to_bad", "ge_p_bad_to_good", "ge_loss_good", "ge_loss_bad",
        "p_reorder", "p_duplicate", "p_corrupt"
    };
    double probs[8];
    int i;
    if (cfg == NULL) {
        return cfg_fail(err, err_size, "config", "missing");
    }
    probs[0] = cfg->p_drop;
    probs[1] = cfg->ge_p_good_to_bad;
    probs[2] = cfg->ge_p_bad_to_good;
    probs[3] = cfg->ge_loss_good;
    probs[4] = cfg->ge_loss_bad;
    probs[5] = cfg->p_reorder;
    probs[6] = cfg->p_duplicate;
    probs[7] = cfg->p_corrupt;
    for (i = 0; i < 8; ++i) {
        if (bad_probability(probs[i])) {
            return cfg_fail(err, err_size, prob_names[i], "must be a probability in [0, 1]");
        }
    }
    if (cfg->ge_p_good_to_bad > 0.0 && cfg->ge_p_bad_to_good <= 0.0) {
        return cfg_fail(err, err_size, "ge_p_bad_to_good",
                        "must be > 0 when ge_p_good_to_bad > 0 (the BAD state would never end)");
    }
    if (cfg->delay_us < 0 || cfg->delay_us > SBMS_FAULT_NET_DELAY_MAX_US) {
        return cfg_fail(err, err_size, "delay_us", "must be in [0, 1e9] us");
    }
    if (cfg->jitter_us < 0 || cfg->jitter_us > SBMS_FAULT_NET_DELAY_MAX_US) {
        return cfg_fail(err, err_size, "jitter_us", "must be in [0, 1e9] us");
    }
    if (cfg->jitter != SBMS_FAULT_NET_JITTER_UNIFORM && cfg->jitter != SBMS_FAULT_NET_JITTER_GAUSSIAN) {
        return cfg_fail(err, err_size, "jitter", "must be uniform or gaussian");
    }
    if (cfg->reorder_us < 0 || cfg->reorder_us > SBMS_FAULT_NET_DELAY_MAX_US) {
        return cfg_fail(err, err_size, "reorder_us", "must be in [0, 1e9] us");
    }
    if (cfg->p_reorder > 0.0 && cfg->reorder_us == 0) {
        return cfg_fail(err, err_size, "reorder_us", "must be > 0 when p_reorder > 0");
    }
    if (cfg->corrupt_bits_max < 0 || cfg->corrupt_bits_max > SBMS_FAULT_NET_CORRUPT_BITS_MAX) {
        return cfg_fail(err, err_size, "corrupt_bits_max", "must be in [0, 64]");
    }
    if (cfg->n_stalls < 0 || cfg->n_stalls > SBMS_FAULT_NET_STALLS_MAX) {
        return cfg_fail(err, err_size, "stalls", "at most 8 windows");
    }
    for (i = 0; i < cfg->n_stalls; ++i) {
        if (cfg->stalls[i].t1_us <= cfg->stalls[i].t0_us) {
            return cfg_fail(err, err_size, "stalls", "each window needs t1 > t0");
        }
    }
    if (cfg->stall_mode != SBMS_FAULT_NET_STALL_HOLD && cfg->stall_mode != SBMS_FAULT_NET_STALL_DROP) {
        return cfg_fail(err, err_size, "stall_mode", "must be hold or drop");
    }
    return SBMS_FAULT_NET_OK;
}

int sbms_fault_net_config_is_perfect(const sbms_fault_net_config_t *cfg)
{
    if (cfg == NULL) {
        return 1;
    }
    return cfg->p_drop == 0.0 && cfg->ge_loss_good == 0.0 &&
           (cfg->ge_loss_bad == 0.0 || cfg->ge_p_good_to_bad == 0.0) &&
           cfg->delay_us == 0 && cfg->jitter_us == 0 && cfg->p_reorder == 0.0 &&
           cfg->p_duplicate == 0.0 && cfg->p_corrupt == 0.0 && cfg->n_stalls == 0;
}

int sbms_fault_net_init(sbms_fault_net_t *ch, const sbms_fault_net_config_t *cfg, uint64_t seed)
{
    int i;
    if (ch == NULL) {
        return SBMS_FAULT_NET_EARG;
    }
    memset(&ch->cfg, 0, sizeof ch->cfg);
    if (cfg != NULL) {
        if (sbms_fault_net_config_check(cfg, NULL, 0) != SBMS_FAULT_NET_OK) {
            return SBMS_FAULT_NET_ECONFIG;
        }
        ch->cfg = *cfg;
    }
    for (i = 0; i < 6; ++i) {
        sbms_fault_rng_seed(ch->rng[i], seed, (uint64_t)i + 1u);
    }
    ch->ge_bad = 0;
    ch->last_now_us = INT64_MIN;
    ch->next_order = 0;
    ch->heap_n = 0;
    for (i = 0; i < SBMS_FAULT_NET_CAPACITY; ++i) {
        /* free list popped from the end: slot 0 first */
        ch->free_list[i] = (uint16_t)(SBMS_FAULT_NET_CAPACITY - 1 - i);
    }
    ch->free_n = SBMS_FAULT_NET_CAPACITY;
    memset(&ch->counters, 0, sizeof ch->counters);
    return SBMS_FAULT_NET_OK;
}

/* heap order: earlier due first, then earlier queued */
static int slot_before(const sbms_fault_net_t *ch, uint16_t a, uint16_t b)
{
    const sbms_fault_net_slot_t *sa = &ch->slots[a];
    const sbms_fault_net_slot_t *sb = &ch->slots[b];
    if (sa->due_us != sb->due_us) {
        return sa->due_us < sb->due_us;
    }
    return sa->order < sb->order;
}

static void heap_push(sbms_fault_net_t *ch, uint16_t slot)
{
    int i = ch->heap_n++;
    ch->heap[i] = slot;
    while (i > 0) {
        const int parent = (i - 1) / 2;
        if (!slot_before(ch, ch->heap[i], ch->heap[parent])) {
            break;
        }
        {
            const uint16_t t = ch->heap[i];
            ch->heap[i] = ch->heap[parent];
            ch->heap[parent] = t;
        }
        i = parent;
    }
}

static uint16_t heap_pop(sbms_fault_net_t *ch)
{
    const uint16_t top = ch->heap[0];
    int i = 0;
    ch->heap[0] = ch->heap[--ch->heap_n];
    for (;;) {
        const int l = 2 * i + 1;
        const int r = l + 1;
        int m = i;
        if (l < ch->heap_n && slot_before(ch, ch->heap[l], ch->heap[m])) {
            m = l;
        }
        if (r < ch->heap_n && slot_before(ch, ch->heap[r], ch->heap[m])) {
            m = r;
        }
        if (m == i) {
            break;
        }
        {
            const uint16_t t = ch->heap[i];
            ch->heap[i] = ch->heap[m];
            ch->heap[m] = t;
        }
        i = m;
    }
    return top;
}

static void count_drop(sbms_fault_net_t *ch, sbms_fault_net_drop_reason_t why)
{
    ch->counters.dropped[why]++;
    ch->counters.dropped_total++;
}

/* the delay of one copy (us), >= 0: fixed + jitter + maybe the reorder hold */
static int64_t draw_delay(sbms_fault_net_t *ch)
{
    const sbms_fault_net_config_t *c = &ch->cfg;
    int64_t d = c->delay_us;
    if (c->jitter_us > 0) {
        if (c->jitter == SBMS_FAULT_NET_JITTER_UNIFORM) {
            d += (int64_t)rng_below(ch->rng[RNG_DELAY], (uint64_t)c->jitter_us + 1u);
        } else {
            const double j = floor(sbms_fault_rng_normal(ch->rng[RNG_DELAY]) * (double)c->jitter_us + 0.5);
            /* |z| < 9 for 53-bit uniforms, so j is within +-9e9 us: no overflow */
            d += (int64_t)j;
        }
        if (d < 0) {
            d = 0;
        }
    }
    if (c->p_reorder > 0.0 && sbms_fault_rng_uniform(ch->rng[RNG_REORDER]) < c->p_reorder) {
        d += c->reorder_us;
        ch->counters.reordered++;
    }
    return d;
}

/* queues one copy due at now + delay (stall windows and corruption applied); 1 if queued */
static int queue_copy(sbms_fault_net_t *ch, int64_t now_us, const void *bytes, size_t len)
{
    const sbms_fault_net_config_t *c = &ch->cfg;
    const int64_t delay = draw_delay(ch);
    int64_t due;
    int held = 0;
    int corrupt = 0;
    int pass, i;
    sbms_fault_net_slot_t *s;
    uint16_t idx;

    /* now + delay without overflow: delay <= ~3e9 us, so saturate near INT64_MAX */
    due = (now_us > INT64_MAX - delay) ? INT64_MAX : now_us + delay;
    /* the corruption draw is made for every copy, so that the stream stays in step */
    if (c->p_corrupt > 0.0 && sbms_fault_rng_uniform(ch->rng[RNG_CORRUPT]) < c->p_corrupt) {
        corrupt = 1;
    }

    /* stall windows: a window may push a copy into the next one, so repeat (bounded) */
    for (pass = 0; pass <= c->n_stalls; ++pass) {
        int moved = 0;
        for (i = 0; i < c->n_stalls; ++i) {
            const sbms_fault_net_stall_t *w = &c->stalls[i];
            const int due_in = due >= w->t0_us && due < w->t1_us;
            const int sent_in = now_us >= w->t0_us && now_us < w->t1_us;
            if (c->stall_mode == SBMS_FAULT_NET_STALL_DROP) {
                if (due_in || sent_in) {
                    count_drop(ch, SBMS_FAULT_NET_DROP_STALL);
                    return 0;
                }
            } else if (due_in) {
                due = w->t1_us;
                held = 1;
                moved = 1;
            }
        }
        if (!moved) {
            break;
        }
    }

    if (ch->free_n == 0) {
        count_drop(ch, SBMS_FAULT_NET_DROP_OVERFLOW);
        return 0;
    }
    idx = ch->free_list[--ch->free_n];
    s = &ch->slots[idx];
    s->due_us = due;
    s->sent_us = now_us;
    s->order = ch->next_order++;
    s->len = (uint16_t)len;
    if (len > 0) {
        memcpy(s->bytes, bytes, len);
    }
    if (corrupt && len > 0) {
        const int kmax = c->corrupt_bits_max > 0 ? c->corrupt_bits_max : 1;
        const int k = 1 + (int)rng_below(ch->rng[RNG_CORRUPT], (uint64_t)kmax);
        for (i = 0; i < k; ++i) {
            const uint64_t bit = rng_below(ch->rng[RNG_CORRUPT], (uint64_t)len * 8u);
            s->bytes[bit / 8u] ^= (uint8_t)(1u << (bit % 8u));
        }
        ch->counters.corrupted++;
    }
    if (due > now_us) {
        ch->counters.delayed++;
    }
    if (held) {
        ch->counters.stall_held++;
    }
    heap_push(ch, idx);
    ch->counters.in_flight++;
    if (ch->counters.in_flight > ch->counters.in_flight_max) {
        ch->counters.in_flight_max = ch->counters.in_flight;
    }
    return 1;
}

int sbms_fault_net_send(sbms_fault_net_t *ch, int64_t now_us, const void *bytes, size_t len)
{
    const sbms_fault_net_config_t *c;
    int lost_random = 0, lost_burst = 0, dup = 0;
    int queued;
    if (ch == NULL || (bytes == NULL && len > 0) || now_us < ch->last_now_us) {
        return SBMS_FAULT_NET_EARG;
    }
    c = &ch->cfg;
    ch->last_now_us = now_us;
    ch->counters.sent++;
    if (len > SBMS_FAULT_NET_MSG_MAX) {
        count_drop(ch, SBMS_FAULT_NET_DROP_TOO_BIG);
        return 0;
    }

    /* every loss draw is made for every message, so each stream stays in step */
    if (c->p_drop > 0.0) {
        lost_random = sbms_fault_rng_uniform(ch->rng[RNG_DROP]) < c->p_drop;
    }
    if (c->ge_p_good_to_bad > 0.0 || c->ge_loss_good > 0.0) {
        const double loss = ch->ge_bad ? c->ge_loss_bad : c->ge_loss_good;
        const double u_loss = sbms_fault_rng_uniform(ch->rng[RNG_BURST]);
        const double u_move = sbms_fault_rng_uniform(ch->rng[RNG_BURST]);
        lost_burst = u_loss < loss;
        if (ch->ge_bad) {
            ch->ge_bad = !(u_move < c->ge_p_bad_to_good);
        } else {
            ch->ge_bad = u_move < c->ge_p_good_to_bad;
        }
    }
    if (c->p_duplicate > 0.0) {
        dup = sbms_fault_rng_uniform(ch->rng[RNG_DUP]) < c->p_duplicate;
    }
    if (lost_random) {
        count_drop(ch, SBMS_FAULT_NET_DROP_RANDOM);
        return 0;
    }
    if (lost_burst) {
        count_drop(ch, SBMS_FAULT_NET_DROP_BURST);
        return 0;
    }

    queued = queue_copy(ch, now_us, bytes, len);
    if (dup) {
        ch->counters.duplicated++;
        queued += queue_copy(ch, now_us, bytes, len);
    }
    return queued;
}

int sbms_fault_net_poll(sbms_fault_net_t *ch, int64_t now_us, void *out, size_t out_cap, size_t *len)
{
    sbms_fault_net_slot_t *s;
    uint16_t idx;
    if (ch == NULL || out == NULL || len == NULL || now_us < ch->last_now_us) {
        return SBMS_FAULT_NET_EARG;
    }
    ch->last_now_us = now_us;
    if (ch->heap_n == 0 || ch->slots[ch->heap[0]].due_us > now_us) {
        return 0;
    }
    s = &ch->slots[ch->heap[0]];
    *len = s->len;
    if (out_cap < s->len) {
        return SBMS_FAULT_NET_ESPACE;
    }
    idx = heap_pop(ch);
    memcpy(out, s->bytes, s->len);
    ch->free_list[ch->free_n++] = idx;
    ch->counters.in_flight--;
    ch->counters.delivered++;
    ch->counters.delay_sum_us += s->due_us - s->sent_us;
    return 1;
}

int sbms_fault_net_next_due(const sbms_fault_net_t *ch, int64_t *due_us)
{
    if (ch == NULL || due_us == NULL) {
        return SBMS_FAULT_NET_EARG;
    }
    if (ch->heap_n == 0) {
        return 0;
    }
    *due_us = ch->slots[ch->heap[0]].due_us;
    return 1;
}

const sbms_fault_net_counters_t *sbms_fault_net_counters(const sbms_fault_net_t *ch)
{
    return ch == NULL ? NULL : &ch->counters;
}
