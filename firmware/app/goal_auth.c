/**
 * @file goal_auth.c
 * @brief Authenticated goals (see goal_auth.h).
 */
#define _POSIX_C_SOURCE 200809L
#include "goal_auth.h"

#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include <sodium.h>

static const char DOMAIN[] = "sbms-goal-v1";
static const char DOMAIN_EE[] = "sbms-ee-goal-v1";

/* the largest encoded goal_t (fixed-size arrays) */
#define GOAL_BUF 512

const char *sbms_goal_auth_str(sbms_goal_auth_result_t r)
{
    switch (r) {
    case SBMS_GOAL_AUTH_OK: return "ok";
    case SBMS_GOAL_AUTH_UNSIGNED: return "unsigned";
    case SBMS_GOAL_AUTH_BAD_TAG: return "bad-tag";
    case SBMS_GOAL_AUTH_REPLAYED: return "replayed";
    case SBMS_GOAL_AUTH_TOO_MANY_SENDERS: return "too-many-senders";
    case SBMS_GOAL_AUTH_OUT_OF_RANGE: return "out-of-range";
    default: return "error";
    }
}

int sbms_goal_auth_load_key(const char *path, uint8_t key[SBMS_GOAL_AUTH_KEY_BYTES], char *err, int errlen)
{
    struct stat st;
    uint8_t extra;
    ssize_t got;
    size_t have = 0;
    int fd = open(path, O_RDONLY | O_NONBLOCK | O_NOCTTY);
    if (fd < 0) {
        snprintf(err, (size_t)errlen, "key %s: %s", path, strerror(errno));
        return -1;
    }
    if (fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
        snprintf(err, (size_t)errlen, "key %s: not a regular file", path);
        close(fd);
        return -1;
    }
    if ((st.st_mode & 077) != 0) {
        snprintf(err, (size_t)errlen, "key %s: mode %04o, must be 0600 (no access for group or others)", path,
                 (unsigned)(st.st_mode & 07777));
        close(fd);
        return -1;
    }
    while (have < SBMS_GOAL_AUTH_KEY_BYTES) {
        got = read(fd, key + have, SBMS_GOAL_AUTH_KEY_BYTES - have);
        if (got < 0 && errno == EINTR) {
            continue;
        }
        if (got <= 0) {
            break;
        }
        have += (size_t)got;
    }
    got = read(fd, &extra, 1);
    close(fd);
    if (have != SBMS_GOAL_AUTH_KEY_BYTES || got != 0) {
        sodium_memzero(key, SBMS_GOAL_AUTH_KEY_BYTES);
        snprintf(err, (size_t)errlen, "key %s: must be exactly %d bytes", path, SBMS_GOAL_AUTH_KEY_BYTES);
        return -1;
    }
    return 0;
}

int sbms_goal_auth_init(sbms_goal_auth_t *auth, const uint8_t key[SBMS_GOAL_AUTH_KEY_BYTES])
{
    if (sodium_init() < 0) {
        return -1;
    }
    memset(auth, 0, sizeof *auth);
    memcpy(auth->key, key, SBMS_GOAL_AUTH_KEY_BYTES);
    return 0;
}

int sbms_goal_auth_set_floor(sbms_goal_auth_t *auth, int64_t floor_counter)
{
    if (floor_counter < 0 || floor_counter > SBMS_GOAL_AUTH_COUNTER_MAX) {
        return -1;
    }
    auth->floor_counter = floor_counter;
    return 0;
}

/* HMAC-SHA-256 over the domain string and the encoded message that follows it in buf */
static int tag_of_encoded(const uint8_t key[SBMS_GOAL_AUTH_KEY_BYTES], uint8_t *buf, const char *domain,
                          size_t domain_len, int encoded_len, uint8_t tag[SBMS_GOAL_AUTH_TAG_BYTES])
{
    if (encoded_len < 0) {
        return -1;
    }
    memcpy(buf, domain, domain_len);
    return crypto_auth_hmacsha256(tag, buf, (unsigned long long)domain_len + (unsigned long long)encoded_len, key);
}

/* the tag of a message (its own tag field taken as zeros) */
static int compute_tag(const uint8_t key[SBMS_GOAL_AUTH_KEY_BYTES], const sbms_goal_t *msg,
                       uint8_t tag[SBMS_GOAL_AUTH_TAG_BYTES])
{
    static sbms_goal_t copy;            /* not re-entrant: the node has one handler thread */
    static uint8_t buf[sizeof DOMAIN - 1 + GOAL_BUF];
    copy = *msg;
    memset(copy.tag, 0, sizeof copy.tag);
    return tag_of_encoded(key, buf, DOMAIN, sizeof DOMAIN - 1,
                          sbms_goal_t_encode(buf + sizeof DOMAIN - 1, 0, GOAL_BUF, &copy), tag);
}

int sbms_goal_auth_sign(const uint8_t key[SBMS_GOAL_AUTH_KEY_BYTES], int64_t sender_id, int64_t counter,
                        sbms_goal_t *msg)
{
    uint8_t tag[SBMS_GOAL_AUTH_TAG_BYTES];
    if (sodium_init() < 0) {
        return -1;
    }
    msg->sender_id = sender_id;
    msg->counter = counter;
    if (compute_tag(key, msg, tag) != 0) {
        return -1;
    }
    memcpy(msg->tag, tag, sizeof tag);
    return 0;
}

/* the tag of an end-effector goal (its own tag field taken as zeros) */
static int compute_tag_ee(const uint8_t key[SBMS_GOAL_AUTH_KEY_BYTES], const sbms_ee_goal_t *msg,
                          uint8_t tag[SBMS_GOAL_AUTH_TAG_BYTES])
{
    static sbms_ee_goal_t copy;         /* not re-entrant: the node has one handler thread */
    static uint8_t buf[sizeof DOMAIN_EE - 1 + GOAL_BUF];
    copy = *msg;
    memset(copy.tag, 0, sizeof copy.tag);
    return tag_of_encoded(key, buf, DOMAIN_EE, sizeof DOMAIN_EE - 1,
                          sbms_ee_goal_t_encode(buf + sizeof DOMAIN_EE - 1, 0, GOAL_BUF, &copy), tag);
}

int sbms_goal_auth_sign_ee(const uint8_t key[SBMS_GOAL_AUTH_KEY_BYTES], int64_t sender_id, int64_t counter,
                           sbms_ee_goal_t *msg)
{
    uint8_t tag[SBMS_GOAL_AUTH_TAG_BYTES];
    if (sodium_init() < 0) {
        return -1;
    }
    msg->sender_id = sender_id;
    msg->counter = counter;
    if (compute_tag_ee(key, msg, tag) != 0) {
        return -1;
    }
    memcpy(msg->tag, tag, sizeof tag);
    return 0;
}

/* the checks after the tag was computed: unsigned, bad tag, counter per sender */
static sbms_goal_auth_result_t check_tagged(sbms_goal_auth_t *auth, const uint8_t msg_tag[SBMS_GOAL_AUTH_TAG_BYTES],
                                            int tag_status, const uint8_t tag[SBMS_GOAL_AUTH_TAG_BYTES],
                                            int64_t sender_id, int64_t counter);

sbms_goal_auth_result_t sbms_goal_auth_check_ee(sbms_goal_auth_t *auth, const sbms_ee_goal_t *msg)
{
    uint8_t tag[SBMS_GOAL_AUTH_TAG_BYTES];
    int k, zero = 1;
    for (k = 0; k < SBMS_GOAL_AUTH_TAG_BYTES; ++k) {
        zero &= msg->tag[k] == 0;
    }
    if (zero) {
        auth->unsigned_goals++;
        return SBMS_GOAL_AUTH_UNSIGNED;
    }
    return check_tagged(auth, msg->tag, compute_tag_ee(auth->key, msg, tag), tag, msg->sender_id, msg->counter);
}

sbms_goal_auth_result_t sbms_goal_auth_check(sbms_goal_auth_t *auth, const sbms_goal_t *msg)
{
    uint8_t tag[SBMS_GOAL_AUTH_TAG_BYTES];
    int k;
    int zero = 1;
    for (k = 0; k < SBMS_GOAL_AUTH_TAG_BYTES; ++k) {
        zero &= msg->tag[k] == 0;
    }
    if (zero) {
        auth->unsigned_goals++;
        return SBMS_GOAL_AUTH_UNSIGNED;
    }
    return check_tagged(auth, msg->tag, compute_tag(auth->key, msg, tag), tag, msg->sender_id, msg->counter);
}

static sbms_goal_auth_result_t check_tagged(sbms_goal_auth_t *auth, const uint8_t msg_tag[SBMS_GOAL_AUTH_TAG_BYTES],
                                            int tag_status, const uint8_t tag[SBMS_GOAL_AUTH_TAG_BYTES],
                                            int64_t sender_id, int64_t counter)
{
    int k, slot = -1;
    if (tag_status != 0) {
        return SBMS_GOAL_AUTH_ERROR;
    }
    if (sodium_memcmp(tag, msg_tag, SBMS_GOAL_AUTH_TAG_BYTES) != 0) {   /* constant time */
        auth->bad_tag++;
        return SBMS_GOAL_AUTH_BAD_TAG;
    }
    if (counter < 1 || counter > SBMS_GOAL_AUTH_COUNTER_MAX) {
        auth->out_of_range++;
        return SBMS_GOAL_AUTH_OUT_OF_RANGE;
    }
    if (counter <= auth->floor_counter) {          /* signed before the node started */
        auth->replayed++;
        return SBMS_GOAL_AUTH_REPLAYED;
    }
    for (k = 0; k < auth->nsenders; ++k) {
        if (auth->sender_id[k] == sender_id) {
            slot = k;
        }
    }
    if (slot >= 0 && counter <= auth->last_counter[slot]) {
        auth->replayed++;
        return SBMS_GOAL_AUTH_REPLAYED;
    }
    if (slot < 0) {
        if (auth->nsenders >= SBMS_GOAL_AUTH_SENDERS_MAX) {
            auth->too_many_senders++;
            return SBMS_GOAL_AUTH_TOO_MANY_SENDERS;
        }
        slot = auth->nsenders++;
        auth->sender_id[slot] = sender_id;
    }
    auth->last_counter[slot] = counter;
    auth->accepted++;
    return SBMS_GOAL_AUTH_OK;
}
