/*
 * test_goal_auth.c - authenticated goals (firmware/app/goal_auth.h): 10^5 forged,
 * bit-flipped, replayed and reordered-old goals are all rejected and counted by reason;
 * valid goals from several senders are accepted; key files must be 32 bytes of mode 0600.
 * The expected tag of one goal is also computed here from libsodium's HMAC directly, so the
 * scheme (domain string, tag zeroed while signing) is pinned by an independent computation.
 *
 * Fault injection: linked with -Wl,--wrap=read, --wrap=sodium_init, --wrap=sbms_goal_t_encode
 * and --wrap=sbms_ee_goal_t_encode (firmware/app/app.mk); the wrappers below pass every
 * call through unless armed: an interrupted or short read of the key file, a failing
 * libsodium initialisation, an encoder that refuses the message.
 */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>

#include <errno.h>
#include <stdio.h>
#include <string.h>
#include <unistd.h>
#include <sys/stat.h>
#include <time.h>

#include <sodium.h>

#include "goal_auth.h"
#include "support/fixtures.h"

static uint8_t g_key[SBMS_GOAL_AUTH_KEY_BYTES];

/* ---- injection ---------------------------------------------------------------------- */
static struct {
    int read_eintr;     /* calls of read that fail with EINTR first */
    int read_chunk;     /* > 0: read at most this many bytes a call */
    int read_eio;       /* 1: read fails with EIO */
    int sodium_fail;    /* 1: sodium_init fails */
    int encode_fail;    /* 1: the encoders fail */
} inj;

ssize_t __real_read(int fd, void *buf, size_t count);
ssize_t __wrap_read(int fd, void *buf, size_t count);
ssize_t __wrap_read(int fd, void *buf, size_t count)
{
    if (inj.read_eintr > 0) {
        inj.read_eintr--;
        errno = EINTR;
        return -1;
    }
    if (inj.read_eio) {
        errno = EIO;
        return -1;
    }
    if (inj.read_chunk > 0 && count > (size_t)inj.read_chunk) {
        count = (size_t)inj.read_chunk;
    }
    return __real_read(fd, buf, count);
}

int __real_sodium_init(void);
int __wrap_sodium_init(void);
int __wrap_sodium_init(void)
{
    return inj.sodium_fail ? -1 : __real_sodium_init();
}

int __real_sbms_goal_t_encode(void *buf, int offset, int maxlen, const sbms_goal_t *p);
int __wrap_sbms_goal_t_encode(void *buf, int offset, int maxlen, const sbms_goal_t *p);
int __wrap_sbms_goal_t_encode(void *buf, int offset, int maxlen, const sbms_goal_t *p)
{
    return inj.encode_fail ? -1 : __real_sbms_goal_t_encode(buf, offset, maxlen, p);
}

int __real_sbms_ee_goal_t_encode(void *buf, int offset, int maxlen, const sbms_ee_goal_t *p);
int __wrap_sbms_ee_goal_t_encode(void *buf, int offset, int maxlen, const sbms_ee_goal_t *p);
int __wrap_sbms_ee_goal_t_encode(void *buf, int offset, int maxlen, const sbms_ee_goal_t *p)
{
    return inj.encode_fail ? -1 : __real_sbms_ee_goal_t_encode(buf, offset, maxlen, p);
}

static void make_goal(sbms_goal_t *g, int64_t seq)
{
    int j;
    memset(g, 0, sizeof *g);
    g->utime = 1700000000000000LL + seq;
    g->seq = seq;
    g->n = 6;
    for (j = 0; j < 6; ++j) {
        g->q_goal[j] = 0.1 * (double)(j + 1);
    }
    g->duration_s = 10.0;
}

static int setup(void **state)
{
    (void)state;
    memset(&inj, 0, sizeof inj);
    assert_true(sodium_init() >= 0);
    randombytes_buf(g_key, sizeof g_key);
    return 0;
}

/* Verifies: SBMS-GOAL-006 */
static void test_goal_auth_tag_is_the_documented_hmac(void **state)
{
    sbms_goal_t g, copy;
    uint8_t buf[600], expect[32];
    int len;
    (void)state;
    make_goal(&g, 7);
    assert_int_equal(sbms_goal_auth_sign(g_key, 3, 42, &g), 0);
    assert_true(g.sender_id == 3 && g.counter == 42);
    copy = g;
    memset(copy.tag, 0, sizeof copy.tag);
    memcpy(buf, "sbms-goal-v1", 12);
    len = sbms_goal_t_encode(buf + 12, 0, (int)sizeof buf - 12, &copy);
    assert_true(len > 0);
    assert_int_equal(crypto_auth_hmacsha256(expect, buf, (unsigned long long)(12 + len), g_key), 0);
    assert_memory_equal(g.tag, expect, 32);
}

/* Verifies: SBMS-GOAL-006 */
static void test_goal_auth_rejects_every_hostile_goal(void **state)
{
    static sbms_goal_auth_t auth;
    sbms_goal_t valid[4], g;
    uint8_t other_key[32];
    fx_rng_t rng;
    int k, accepted = 0, counts[6] = {0};
    (void)state;
    assert_int_equal(sbms_goal_auth_init(&auth, g_key), 0);
    randombytes_buf(other_key, sizeof other_key);
    fx_rng_seed(&rng, 99);
    /* four valid goals from two senders, accepted in order */
    for (k = 0; k < 4; ++k) {
        make_goal(&valid[k], k + 1);
        assert_int_equal(sbms_goal_auth_sign(g_key, 1 + k % 2, 100 + k, &valid[k]), 0);
        assert_int_equal(sbms_goal_auth_check(&auth, &valid[k]), SBMS_GOAL_AUTH_OK);
    }
    for (k = 0; k < 100000; ++k) {
        sbms_goal_auth_result_t r;
        const int kind = k % 5;
        g = valid[(int)fx_uniform(&rng, 0.0, 4.0)];
        if (kind == 0) {                     /* unsigned */
            memset(g.tag, 0, sizeof g.tag);
        } else if (kind == 1) {              /* one bit flipped anywhere in the message */
            uint8_t buf[600];
            const int len = sbms_goal_t_encode(buf, 0, (int)sizeof buf, &g);
            const int bit = (int)fx_uniform(&rng, 64.0, (double)len * 8.0);   /* after the fingerprint */
            buf[bit / 8] ^= (uint8_t)(1u << (bit % 8));
            if (sbms_goal_t_decode(buf, 0, len, &g) < 0) {
                counts[5]++;                 /* does not even decode: never reaches the check */
                continue;
            }
        } else if (kind == 2) {              /* forged with another key */
            g.counter = 1000000 + k;
            assert_int_equal(sbms_goal_auth_sign(other_key, g.sender_id, g.counter, &g), 0);
        } else if (kind == 3) {              /* replayed as is */
        } else {                             /* reordered-old: a valid tag, an old counter */
            assert_int_equal(sbms_goal_auth_sign(g_key, g.sender_id, 50 + k % 40, &g), 0);
        }
        r = sbms_goal_auth_check(&auth, &g);
        counts[r]++;
        accepted += r == SBMS_GOAL_AUTH_OK;
    }
    assert_int_equal(accepted, 0);
    assert_int_equal(auth.accepted, 4);
    assert_int_equal(counts[SBMS_GOAL_AUTH_UNSIGNED], 20000);
    assert_int_equal(counts[SBMS_GOAL_AUTH_BAD_TAG] + counts[5], 40000);
    assert_int_equal(counts[SBMS_GOAL_AUTH_REPLAYED], 40000);
    assert_int_equal(auth.unsigned_goals + auth.bad_tag + auth.replayed, 100000 - counts[5]);
    print_message("hostile goals: 100000, accepted 0 (unsigned %d, bad tag %d, did not decode %d, replayed %d)\n",
                  counts[1], counts[2], counts[5], counts[3]);
    /* a fresh counter from a known sender is still taken */
    make_goal(&g, 9);
    assert_int_equal(sbms_goal_auth_sign(g_key, 2, 1000, &g), 0);
    assert_int_equal(sbms_goal_auth_check(&auth, &g), SBMS_GOAL_AUTH_OK);
}

/* Verifies: SBMS-GOAL-006 */
static void test_goal_auth_sender_table_is_bounded(void **state)
{
    static sbms_goal_auth_t auth;
    sbms_goal_t g;
    int k;
    (void)state;
    assert_int_equal(sbms_goal_auth_init(&auth, g_key), 0);
    for (k = 0; k < SBMS_GOAL_AUTH_SENDERS_MAX + 1; ++k) {
        make_goal(&g, k);
        assert_int_equal(sbms_goal_auth_sign(g_key, 100 + k, 1, &g), 0);
        assert_int_equal(sbms_goal_auth_check(&auth, &g),
                         k < SBMS_GOAL_AUTH_SENDERS_MAX ? SBMS_GOAL_AUTH_OK : SBMS_GOAL_AUTH_TOO_MANY_SENDERS);
    }
}

static void write_file(const char *path, const uint8_t *data, size_t len, mode_t mode)
{
    FILE *f = fopen(path, "wb");
    assert_non_null(f);
    assert_int_equal(fwrite(data, 1, len, f), len);
    assert_int_equal(fclose(f), 0);
    assert_int_equal(chmod(path, mode), 0);
}

/* Verifies: SBMS-GOAL-006 */
static void test_goal_auth_key_file_rules(void **state)
{
    uint8_t key[32];
    char err[256], path[64];
    (void)state;
    snprintf(path, sizeof path, "/tmp/sbms-test-key-%ld", (long)time(NULL));
    write_file(path, g_key, 32, 0600);
    assert_int_equal(sbms_goal_auth_load_key(path, key, err, (int)sizeof err), 0);
    assert_memory_equal(key, g_key, 32);
    write_file(path, g_key, 32, 0644);
    assert_int_equal(sbms_goal_auth_load_key(path, key, err, (int)sizeof err), -1);
    assert_non_null(strstr(err, "must be 0600"));
    write_file(path, g_key, 31, 0600);
    assert_int_equal(sbms_goal_auth_load_key(path, key, err, (int)sizeof err), -1);
    assert_non_null(strstr(err, "exactly 32 bytes"));
    write_file(path, g_key, 32, 0600);
    {
        FILE *f = fopen(path, "ab");
        assert_non_null(f);
        fputc('\n', f);
        fclose(f);
    }
    assert_int_equal(sbms_goal_auth_load_key(path, key, err, (int)sizeof err), -1);
    assert_int_equal(remove(path), 0);
    assert_int_equal(sbms_goal_auth_load_key("/dev/zero", key, err, (int)sizeof err), -1);
    assert_non_null(strstr(err, "not a regular file"));
}

/* Verifies: SBMS-TSK-007, SBMS-GOAL-006 */
static void test_goal_auth_ee_goal_tag_domain_and_shared_counters(void **state)
{
    /* tag = HMAC(key, "sbms-ee-goal-v1" || encode(ee goal, tag 0)); a tampered field fails;
     * the counter table is shared with goal_t (a replay across the two kinds fails) */
    static sbms_goal_auth_t auth;
    sbms_ee_goal_t e, copy;
    sbms_goal_t g;
    uint8_t buf[600], expect[32];
    int len;
    (void)state;
    memset(&e, 0, sizeof e);
    e.utime = 1700000000000000LL;
    e.seq = 9;
    e.p_I[0] = 1.0; e.p_I[1] = -2.0; e.p_I[2] = 0.5;
    e.have_quat = 1;
    e.quat_I[0] = 1.0;
    e.duration_s = 8.0;
    assert_int_equal(sbms_goal_auth_sign_ee(g_key, 3, 50, &e), 0);
    copy = e;
    memset(copy.tag, 0, sizeof copy.tag);
    memcpy(buf, "sbms-ee-goal-v1", 15);
    len = sbms_ee_goal_t_encode(buf + 15, 0, (int)sizeof buf - 15, &copy);
    assert_true(len > 0);
    assert_int_equal(crypto_auth_hmacsha256(expect, buf, (unsigned long long)(15 + len), g_key), 0);
    assert_memory_equal(e.tag, expect, 32);

    assert_int_equal(sbms_goal_auth_init(&auth, g_key), 0);
    copy = e;
    copy.p_I[2] = 0.6;
    assert_int_equal(sbms_goal_auth_check_ee(&auth, &copy), SBMS_GOAL_AUTH_BAD_TAG);
    copy = e;
    memset(copy.tag, 0, sizeof copy.tag);
    assert_int_equal(sbms_goal_auth_check_ee(&auth, &copy), SBMS_GOAL_AUTH_UNSIGNED);
    assert_int_equal(sbms_goal_auth_check_ee(&auth, &e), SBMS_GOAL_AUTH_OK);
    assert_int_equal(sbms_goal_auth_check_ee(&auth, &e), SBMS_GOAL_AUTH_REPLAYED);
    make_goal(&g, 10);
    assert_int_equal(sbms_goal_auth_sign(g_key, 3, 50, &g), 0);      /* same sender, same counter */
    assert_int_equal(sbms_goal_auth_check(&auth, &g), SBMS_GOAL_AUTH_REPLAYED);
    assert_int_equal(sbms_goal_auth_sign(g_key, 3, 51, &g), 0);
    assert_int_equal(sbms_goal_auth_check(&auth, &g), SBMS_GOAL_AUTH_OK);
}

/* Verifies: SBMS-GOAL-006 */
static void test_goal_auth_result_names(void **state)
{
    (void)state;
    assert_string_equal(sbms_goal_auth_str(SBMS_GOAL_AUTH_OK), "ok");
    assert_string_equal(sbms_goal_auth_str(SBMS_GOAL_AUTH_UNSIGNED), "unsigned");
    assert_string_equal(sbms_goal_auth_str(SBMS_GOAL_AUTH_BAD_TAG), "bad-tag");
    assert_string_equal(sbms_goal_auth_str(SBMS_GOAL_AUTH_REPLAYED), "replayed");
    assert_string_equal(sbms_goal_auth_str(SBMS_GOAL_AUTH_TOO_MANY_SENDERS), "too-many-senders");
    assert_string_equal(sbms_goal_auth_str(SBMS_GOAL_AUTH_ERROR), "error");
    assert_string_equal(sbms_goal_auth_str((sbms_goal_auth_result_t)99), "error");
}

/* Verifies: SBMS-GOAL-006 */
static void test_goal_auth_key_file_read_errors(void **state)
{
    /* a missing file names the path and errno's text; a read interrupted twice (EINTR)
     * and then delivered a byte at a time still loads the 32 bytes exactly; a read error
     * (EIO) loads nothing and zeroes the key */
    uint8_t key[32];
    char err[256], path[64];
    (void)state;
    assert_int_equal(sbms_goal_auth_load_key("/nonexistent/sbms-key", key, err, (int)sizeof err), -1);
    assert_string_equal(err, "key /nonexistent/sbms-key: No such file or directory");
    snprintf(path, sizeof path, "/tmp/sbms-test-key-rd-%ld", (long)getpid());
    write_file(path, g_key, 32, 0600);
    memset(key, 0xa5, sizeof key);
    inj.read_eintr = 2;
    inj.read_chunk = 1;
    assert_int_equal(sbms_goal_auth_load_key(path, key, err, (int)sizeof err), 0);
    assert_int_equal(inj.read_eintr, 0);
    assert_memory_equal(key, g_key, 32);
    inj.read_chunk = 0;
    inj.read_eio = 1;
    memset(key, 0xa5, sizeof key);
    assert_int_equal(sbms_goal_auth_load_key(path, key, err, (int)sizeof err), -1);
    inj.read_eio = 0;
    assert_non_null(strstr(err, "exactly 32 bytes"));
    {
        static const uint8_t zero[32];
        assert_memory_equal(key, zero, 32);
    }
    assert_int_equal(remove(path), 0);
}

/* Verifies: SBMS-GOAL-006 */
static void test_goal_auth_library_and_encoder_failures(void **state)
{
    /* libsodium that cannot start: init and both signers fail and leave the message as
     * it was; an encoder that refuses the message: the signers fail, and a check of a
     * tagged goal of either kind is ERROR, counted nowhere (not a bad tag, not accepted) */
    static sbms_goal_auth_t auth;
    sbms_goal_t g, g0;
    sbms_ee_goal_t e, e0;
    (void)state;
    make_goal(&g, 1);
    memset(&e, 0, sizeof e);
    e.seq = 2;
    e.duration_s = 4.0;
    g0 = g;
    e0 = e;
    inj.sodium_fail = 1;
    assert_int_equal(sbms_goal_auth_init(&auth, g_key), -1);
    assert_int_equal(sbms_goal_auth_sign(g_key, 1, 1, &g), -1);
    assert_int_equal(sbms_goal_auth_sign_ee(g_key, 1, 1, &e), -1);
    assert_memory_equal(&g, &g0, sizeof g);
    assert_memory_equal(&e, &e0, sizeof e);
    inj.sodium_fail = 0;
    assert_int_equal(sbms_goal_auth_init(&auth, g_key), 0);
    inj.encode_fail = 1;
    assert_int_equal(sbms_goal_auth_sign(g_key, 1, 1, &g), -1);
    assert_int_equal(sbms_goal_auth_sign_ee(g_key, 1, 1, &e), -1);
    inj.encode_fail = 0;
    assert_int_equal(sbms_goal_auth_sign(g_key, 1, 5, &g), 0);
    assert_int_equal(sbms_goal_auth_sign_ee(g_key, 1, 6, &e), 0);
    inj.encode_fail = 1;
    assert_int_equal(sbms_goal_auth_check(&auth, &g), SBMS_GOAL_AUTH_ERROR);
    assert_int_equal(sbms_goal_auth_check_ee(&auth, &e), SBMS_GOAL_AUTH_ERROR);
    inj.encode_fail = 0;
    assert_int_equal(auth.accepted + auth.bad_tag + auth.replayed + auth.unsigned_goals + auth.too_many_senders, 0);
    assert_int_equal(sbms_goal_auth_check(&auth, &g), SBMS_GOAL_AUTH_OK);
    assert_int_equal(sbms_goal_auth_check_ee(&auth, &e), SBMS_GOAL_AUTH_OK);
}

/* the HMAC of a message under a domain string, computed here from libsodium directly */
static void hmac_of(const char *domain, const uint8_t *enc, int len, uint8_t tag[32])
{
    uint8_t buf[700];
    const size_t dl = strlen(domain);
    memcpy(buf, domain, dl);
    memcpy(buf + dl, enc, (size_t)len);
    assert_int_equal(crypto_auth_hmacsha256(tag, buf, (unsigned long long)(dl + (size_t)len), g_key), 0);
}

/* Verifies: SBMS-TSK-007, SBMS-GOAL-006 */
static void test_goal_auth_ee_goal_forgeries_and_replays(void **state)
{
    /* an end-effector goal tagged (with the right key) under the joint goals' domain
     * "sbms-goal-v1" and a joint goal under "sbms-ee-goal-v1": BAD_TAG both (the domain
     * string separates the kinds); signed with another key, or with its sender or counter
     * changed after signing: BAD_TAG; re-signed with an older counter: REPLAYED; 10^4
     * single bit flips after the fingerprint: never accepted; a new sender beyond the
     * table: TOO_MANY_SENDERS. The valid goal itself is accepted once. */
    static sbms_goal_auth_t auth;
    sbms_ee_goal_t e, x;
    sbms_goal_t g;
    uint8_t enc[600], other_key[32];
    fx_rng_t rng;
    int len, k, flipped_ok = 0, undecodable = 0;
    (void)state;
    assert_int_equal(sbms_goal_auth_init(&auth, g_key), 0);
    randombytes_buf(other_key, sizeof other_key);
    memset(&e, 0, sizeof e);
    e.utime = 1700000000000000LL;
    e.seq = 20;
    e.p_I[0] = 0.5; e.p_I[1] = 0.25; e.p_I[2] = -1.0;
    e.duration_s = 6.0;
    e.sender_id = 7;
    e.counter = 300;
    /* under the joint domain */
    x = e;
    len = sbms_ee_goal_t_encode(enc, 0, (int)sizeof enc, &x);
    assert_true(len > 0);
    hmac_of("sbms-goal-v1", enc, len, x.tag);
    assert_int_equal(sbms_goal_auth_check_ee(&auth, &x), SBMS_GOAL_AUTH_BAD_TAG);
    hmac_of("sbms-ee-goal-v1", enc, len, x.tag);                  /* the right domain */
    assert_int_equal(sbms_goal_auth_check_ee(&auth, &x), SBMS_GOAL_AUTH_OK);
    assert_int_equal(sbms_goal_auth_check_ee(&auth, &x), SBMS_GOAL_AUTH_REPLAYED);
    /* a joint goal under the end-effector domain */
    make_goal(&g, 21);
    g.sender_id = 7;
    g.counter = 400;
    len = sbms_goal_t_encode(enc, 0, (int)sizeof enc, &g);
    hmac_of("sbms-ee-goal-v1", enc, len, g.tag);
    assert_int_equal(sbms_goal_auth_check(&auth, &g), SBMS_GOAL_AUTH_BAD_TAG);
    /* another key; sender or counter changed after signing */
    x = e;
    x.counter = 500;
    assert_int_equal(sbms_goal_auth_sign_ee(other_key, x.sender_id, x.counter, &x), 0);
    assert_int_equal(sbms_goal_auth_check_ee(&auth, &x), SBMS_GOAL_AUTH_BAD_TAG);
    assert_int_equal(sbms_goal_auth_sign_ee(g_key, 7, 501, &x), 0);
    x.sender_id = 8;
    assert_int_equal(sbms_goal_auth_check_ee(&auth, &x), SBMS_GOAL_AUTH_BAD_TAG);
    x.sender_id = 7;
    x.counter = 502;
    assert_int_equal(sbms_goal_auth_check_ee(&auth, &x), SBMS_GOAL_AUTH_BAD_TAG);
    /* an older counter, validly signed: a replay */
    assert_int_equal(sbms_goal_auth_sign_ee(g_key, 7, 299, &x), 0);
    assert_int_equal(sbms_goal_auth_check_ee(&auth, &x), SBMS_GOAL_AUTH_REPLAYED);
    /* single bit flips of a valid, fresh goal */
    assert_int_equal(sbms_goal_auth_sign_ee(g_key, 7, 600, &e), 0);
    len = sbms_ee_goal_t_encode(enc, 0, (int)sizeof enc, &e);
    fx_rng_seed(&rng, 7);
    for (k = 0; k < 10000; ++k) {
        uint8_t b[600];
        const int bit = (int)fx_uniform(&rng, 64.0, (double)len * 8.0);
        memcpy(b, enc, (size_t)len);
        b[bit / 8] ^= (uint8_t)(1u << (bit % 8));
        if (sbms_ee_goal_t_decode(b, 0, len, &x) < 0) {
            undecodable++;
            continue;
        }
        flipped_ok += sbms_goal_auth_check_ee(&auth, &x) == SBMS_GOAL_AUTH_OK;
    }
    print_message("ee goal: 10000 bit flips, accepted %d, did not decode %d; bad tags %lld\n", flipped_ok,
                  undecodable, (long long)auth.bad_tag);
    assert_int_equal(flipped_ok, 0);
    assert_int_equal(auth.bad_tag, 5 + 10000 - undecodable);
    assert_int_equal(sbms_goal_auth_check_ee(&auth, &e), SBMS_GOAL_AUTH_OK);
    assert_int_equal(auth.accepted, 2);
    assert_int_equal(auth.replayed, 2);
    /* the sender table is shared and bounded */
    for (k = 0; auth.nsenders < SBMS_GOAL_AUTH_SENDERS_MAX; ++k) {
        assert_int_equal(sbms_goal_auth_sign_ee(g_key, 1000 + k, 1, &x), 0);
        assert_int_equal(sbms_goal_auth_check_ee(&auth, &x), SBMS_GOAL_AUTH_OK);
    }
    assert_int_equal(sbms_goal_auth_sign_ee(g_key, 5000, 1, &x), 0);
    assert_int_equal(sbms_goal_auth_check_ee(&auth, &x), SBMS_GOAL_AUTH_TOO_MANY_SENDERS);
    assert_int_equal(auth.too_many_senders, 1);
}

/* Verifies: SBMS-GOAL-009, SBMS-GOAL-008 */
static void test_goal_auth_counters_below_the_floor_are_replays_and_the_range_is_bounded(void **state)
{
    /* the node's floor (its wall clock at start): a goal signed before it, validly, from a
     * sender known or not, is REPLAYED; one above it is taken. Counters outside
     * [1, 9e15] are OUT_OF_RANGE and move no sender's counter. Expected values: the
     * counters the test signs. */
    static sbms_goal_auth_t auth;
    static const int64_t out[] = {0, -1, INT64_MIN, 9000000000000001LL, INT64_MAX};
    const int64_t floor = 1700000000000000LL;
    sbms_goal_t g;
    sbms_ee_goal_t e;
    size_t k;
    (void)state;
    assert_int_equal(sbms_goal_auth_init(&auth, g_key), 0);
    assert_true(auth.floor_counter == 0);
    assert_int_equal(sbms_goal_auth_set_floor(&auth, -1), -1);
    assert_int_equal(sbms_goal_auth_set_floor(&auth, SBMS_GOAL_AUTH_COUNTER_MAX + 1), -1);
    assert_true(auth.floor_counter == 0);
    assert_int_equal(sbms_goal_auth_set_floor(&auth, floor), 0);
    assert_true(auth.floor_counter == floor);
    make_goal(&g, 1);
    /* signed before the start: a new sender, counter at and below the floor */
    assert_int_equal(sbms_goal_auth_sign(g_key, 4, floor, &g), 0);
    assert_int_equal(sbms_goal_auth_check(&auth, &g), SBMS_GOAL_AUTH_REPLAYED);
    assert_int_equal(sbms_goal_auth_sign(g_key, 4, 5, &g), 0);
    assert_int_equal(sbms_goal_auth_check(&auth, &g), SBMS_GOAL_AUTH_REPLAYED);
    assert_int_equal(auth.nsenders, 0);                    /* a replay takes no slot */
    /* after it: taken; then, from that known sender, a pre-start counter is still a replay */
    assert_int_equal(sbms_goal_auth_sign(g_key, 4, floor + 1, &g), 0);
    assert_int_equal(sbms_goal_auth_check(&auth, &g), SBMS_GOAL_AUTH_OK);
    assert_int_equal(sbms_goal_auth_sign(g_key, 4, floor - 1, &g), 0);
    assert_int_equal(sbms_goal_auth_check(&auth, &g), SBMS_GOAL_AUTH_REPLAYED);
    /* end-effector goals the same way */
    memset(&e, 0, sizeof e);
    e.seq = 2;
    e.duration_s = 5.0;
    e.quat_I[0] = 1.0;
    assert_int_equal(sbms_goal_auth_sign_ee(g_key, 9, floor - 1000000, &e), 0);
    assert_int_equal(sbms_goal_auth_check_ee(&auth, &e), SBMS_GOAL_AUTH_REPLAYED);
    assert_true(auth.replayed == 4 && auth.accepted == 1);
    /* the range: validly signed, outside [1, 9e15] */
    for (k = 0; k < sizeof out / sizeof out[0]; ++k) {
        assert_int_equal(sbms_goal_auth_sign(g_key, 5, out[k], &g), 0);
        assert_int_equal(sbms_goal_auth_check(&auth, &g), SBMS_GOAL_AUTH_OUT_OF_RANGE);
        assert_int_equal(sbms_goal_auth_sign_ee(g_key, 4, out[k], &e), 0);
        assert_int_equal(sbms_goal_auth_check_ee(&auth, &e), SBMS_GOAL_AUTH_OUT_OF_RANGE);
    }
    assert_true(auth.out_of_range == 10 && auth.nsenders == 1 && auth.last_counter[0] == floor + 1);
    /* the bound itself is a counter; after it nothing from that sender */
    assert_int_equal(sbms_goal_auth_sign(g_key, 4, SBMS_GOAL_AUTH_COUNTER_MAX, &g), 0);
    assert_int_equal(sbms_goal_auth_check(&auth, &g), SBMS_GOAL_AUTH_OK);
    assert_int_equal(sbms_goal_auth_check(&auth, &g), SBMS_GOAL_AUTH_REPLAYED);
    /* a forged goal below the floor is a bad tag, not a replay (the tag comes first) */
    assert_int_equal(sbms_goal_auth_sign(g_key, 4, 5, &g), 0);
    g.tag[0] ^= 1;
    assert_int_equal(sbms_goal_auth_check(&auth, &g), SBMS_GOAL_AUTH_BAD_TAG);
    assert_string_equal(sbms_goal_auth_str(SBMS_GOAL_AUTH_OUT_OF_RANGE), "out-of-range");
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_goal_auth_tag_is_the_documented_hmac),
        cmocka_unit_test(test_goal_auth_rejects_every_hostile_goal),
        cmocka_unit_test(test_goal_auth_sender_table_is_bounded),
        cmocka_unit_test(test_goal_auth_key_file_rules),
        cmocka_unit_test(test_goal_auth_ee_goal_tag_domain_and_shared_counters),
        cmocka_unit_test(test_goal_auth_result_names),
        cmocka_unit_test(test_goal_auth_key_file_read_errors),
        cmocka_unit_test(test_goal_auth_library_and_encoder_failures),
        cmocka_unit_test(test_goal_auth_ee_goal_forgeries_and_replays),
        cmocka_unit_test(test_goal_auth_counters_below_the_floor_are_replays_and_the_range_is_bounded),
    };
    return cmocka_run_group_tests(tests, setup, NULL);
}
