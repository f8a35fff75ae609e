/**
 * @file sbms_goal.c
 * @brief sbms-goal: sends one operator goal on LCM, signed when given a key.
 *
 *   sbms-goal --goal a,b,.. [--duration S] [--key FILE] [--sender ID] [--state FILE]
 *             [--seq N] [--lcm-url URL] [--prefix P]
 *   sbms-goal --ee x,y,z[,qw,qx,qy,qz] [--rns] [--duration S] [same options]
 *
 * --goal sends a joint goal (sbms.goal_t on SBMS_GOAL); --ee an end-effector goal
 * (sbms.ee_goal_t on SBMS_EE_GOAL): the point in the inertial frame (m), with the
 * attitude quaternion (w, x, y, z, normalized here) when seven values are given, signed with its own domain
 * string "sbms-ee-goal-v1" (sbms_goal_auth_sign_ee). Exactly one of the two.
 *
 * With --key the goal carries sender_id, a counter and its HMAC-SHA-256 tag
 * (firmware/app/goal_auth.h). The counter must increase per sender across restarts, so it
 * is kept in a state file (default $XDG_STATE_HOME/sbms/goal-<sender>.counter, else
 * ~/.local/state/...): counter = max(last + 1, wall clock in us). Under an exclusive flock
 * on <state>.lock (held until the goal is sent, so that concurrent sbms-goal processes of
 * one state file issue distinct counters and send them in order), the file is read (one
 * decimal number and a newline; anything else is refused and left as it is), the new
 * counter written to a mkstemp file of the same folder, fsynced, renamed over the state
 * file and the folder fsynced, before the goal is sent (a crash or a power loss can skip
 * counters, never reuse one). A counter at or beyond SBMS_GOAL_AUTH_COUNTER_MAX (9e15 us,
 * the year 2255; the controller refuses larger ones) is refused with an error. The
 * controller takes only counters above its own start time (goal_auth.h): the sender's
 * clock must not lag the vehicle's. seq defaults to the counter too, so every goal sent is
 * a new goal. Prints one JSON line (seq, counter, signed). Exit status 0; 2 for bad
 * arguments or a bad key; 1 if the state file or sending failed.
 */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include <lcm/lcm.h>

#include "goal_auth.h"
#include "sbms_cli.h"
#include "sbms_lcm_url.h"
#include "sbms_ee_goal_t.h"
#include "sbms_goal_t.h"

static int64_t wall_us(void)
{
    struct timespec t;
    clock_gettime(CLOCK_REALTIME, &t);
    return (int64_t)t.tv_sec * 1000000 + (int64_t)(t.tv_nsec / 1000);
}

/* mkdir -p of the parent folders of path (mode 0700) */
static void make_parents(const char *path)
{
    char dir[512];
    size_t k;
    if (strlen(path) >= sizeof dir) {
        return;
    }
    strcpy(dir, path);
    for (k = 1; dir[k] != '\0'; ++k) {
        if (dir[k] == '/') {
            dir[k] = '\0';
            (void)mkdir(dir, 0700);
            dir[k] = '/';
        }
    }
}

/* reads the last counter of a state file: one decimal number in [0, SBMS_GOAL_AUTH_COUNTER_MAX),
 * a newline or not, nothing else. 0: *last set (0 if there is no file); -1: unreadable or
 * corrupt (said on stderr) */
static int read_counter(const char *path, int64_t *last)
{
    char buf[64];
    char *end = NULL;
    long long v;
    ssize_t got;
    size_t have = 0;
    int fd = open(path, O_RDONLY | O_NOCTTY);
    *last = 0;
    if (fd < 0) {
        if (errno == ENOENT) {
            return 0;
        }
        fprintf(stderr, "sbms-goal: state %s: %s (the file is left as it is)\n", path, strerror(errno));
        return -1;
    }
    for (;;) {
        got = read(fd, buf + have, sizeof buf - 1 - have);
        if (got < 0 && errno == EINTR) {
            continue;
        }
        if (got <= 0 || (have += (size_t)got) >= sizeof buf - 1) {
            break;
        }
    }
    (void)close(fd);
    if (got < 0) {
        fprintf(stderr, "sbms-goal: state %s: %s (the file is left as it is)\n", path, strerror(errno));
        return -1;
    }
    buf[have] = '\0';
    errno = 0;
    v = (have > 0 && buf[0] >= '0' && buf[0] <= '9') ? strtoll(buf, &end, 10) : -1;
    if (v < 0 || errno != 0 || end == NULL || (strcmp(end, "\n") != 0 && end[0] != '\0')) {
        fprintf(stderr, "sbms-goal: state %s: not a counter (one decimal number, then a newline, expected);"
                        " the file is left as it is: check it, or remove it to start from the clock\n", path);
        return -1;
    }
    if (v >= SBMS_GOAL_AUTH_COUNTER_MAX) {
        fprintf(stderr, "sbms-goal: state %s: counter %lld is at or beyond the largest one (%lld): no goal can"
                        " follow it from this sender; the file is left as it is (use another --sender)\n",
                path, v, (long long)SBMS_GOAL_AUTH_COUNTER_MAX);
        return -1;
    }
    *last = (int64_t)v;
    return 0;
}

/* writes path through a temporary file of the same folder: write, fsync, rename, fsync of
 * the folder (a power loss leaves the old or the new counter, never an older one) */
static int write_counter(const char *path, int64_t counter)
{
    char tmp[576], dir[576], buf[32];
    char *slash;
    int fd, ok;
    size_t len;
    if (snprintf(tmp, sizeof tmp, "%s.XXXXXX", path) >= (int)sizeof tmp) {
        fprintf(stderr, "sbms-goal: state path too long\n");
        return -1;
    }
    fd = mkstemp(tmp);                  /* mode 0600, a name of its own: no two writers share it */
    if (fd < 0) {
        fprintf(stderr, "sbms-goal: state %s: cannot create a temporary file (%s)\n", path, strerror(errno));
        return -1;
    }
    len = (size_t)snprintf(buf, sizeof buf, "%lld\n", (long long)counter);
    ok = write(fd, buf, len) == (ssize_t)len && fsync(fd) == 0;
    ok = close(fd) == 0 && ok;
    if (!ok || rename(tmp, path) != 0) {
        fprintf(stderr, "sbms-goal: state %s: cannot write (%s)\n", path, strerror(errno));
        (void)unlink(tmp);
        return -1;
    }
    strcpy(dir, path);
    slash = strrchr(dir, '/');
    if (slash == NULL) {
        strcpy(dir, ".");
    } else if (slash == dir) {
        dir[1] = '\0';
    } else {
        *slash = '\0';
    }
    fd = open(dir, O_RDONLY | O_DIRECTORY);
    if (fd < 0 || fsync(fd) != 0) {
        fprintf(stderr, "sbms-goal: state %s: cannot sync its folder (%s)\n", path, strerror(errno));
        if (fd >= 0) {
            (void)close(fd);
        }
        return -1;
    }
    (void)close(fd);
    return 0;
}

/* the next counter of a sender: max(last + 1, now), persisted before it is used, under an
 * exclusive lock on <path>.lock that the caller keeps until the goal is sent (*lock_fd; so
 * that concurrent senders of one state file send in counter order). -1 on an error. */
static int next_counter(const char *path, int64_t *counter, int *lock_fd)
{
    char lock[576];
    int64_t last = 0, now;
    int fd;
    *lock_fd = -1;
    if (snprintf(lock, sizeof lock, "%s.lock", path) >= (int)sizeof lock) {
        fprintf(stderr, "sbms-goal: state path too long\n");
        return -1;
    }
    make_parents(path);
    fd = open(lock, O_RDWR | O_CREAT | O_NOCTTY, 0600);
    if (fd < 0) {
        fprintf(stderr, "sbms-goal: state lock %s: %s\n", lock, strerror(errno));
        return -1;
    }
    while (flock(fd, LOCK_EX) != 0) {
        if (errno != EINTR) {
            fprintf(stderr, "sbms-goal: state lock %s: %s\n", lock, strerror(errno));
            (void)close(fd);
            return -1;
        }
    }
    if (read_counter(path, &last) != 0) {
        (void)close(fd);
        return -1;
    }
    now = wall_us();
    *counter = (last >= now) ? last + 1 : now;   /* last < SBMS_GOAL_AUTH_COUNTER_MAX: no overflow */
    if (*counter > SBMS_GOAL_AUTH_COUNTER_MAX) {
        fprintf(stderr, "sbms-goal: the clock (%lld us) is beyond the largest counter (%lld)\n", (long long)now,
                (long long)SBMS_GOAL_AUTH_COUNTER_MAX);
        (void)close(fd);
        return -1;
    }
    if (write_counter(path, *counter) != 0) {
        (void)close(fd);
        return -1;
    }
    *lock_fd = fd;
    return 0;
}

int main(int argc, char **argv)
{
    static sbms_goal_t msg;
    static sbms_ee_goal_t ee_msg;
    uint8_t key[SBMS_GOAL_AUTH_KEY_BYTES];
    uint8_t buf[512];
    char err[256], state_default[512];
    const char *key_path = NULL, *state_path = NULL, *url = NULL, *prefix = "";
    double goal[12], ee[7], qn, duration = 10.0, sender = 1.0, seq = -1.0;
    int ngoal = 0, nee = 0, rns = 0, len, j, allow_network = 0;
    int64_t counter = 0;
    int lock_fd = -1;
    lcm_t *lcm;
    char channel[128];
    const sbms_opt_t opts[] = {
        {"goal", SBMS_OPT_LIST, goal, -1e3, 1e3, 0, 0, 12, &ngoal, NULL, "rad", NULL, "goal joint angles, n values (or --ee)"},
        {"ee", SBMS_OPT_LIST, ee, -1e6, 1e6, 0, 0, 7, &nee, NULL, "m", NULL, "end-effector goal x,y,z[,qw,qx,qy,qz], inertial frame (or --goal)"},
        {"rns", SBMS_OPT_FLAG, &rns, 0, 0, 0, 0, 0, NULL, NULL, NULL, NULL, "--ee: reaction null space (the base does not turn; redundant arms)"},
        {"duration", SBMS_OPT_NUMBER, &duration, 0.0, 1e6, 1, 0, 0, NULL, NULL, "s", "10", "motion time"},
        {"key", SBMS_OPT_STRING, &key_path, 0, 0, 0, 0, 0, NULL, NULL, NULL, "none (unsigned)", "sign with this 32-byte key (mode 0600); the counter is this host's wall clock in us (or last + 1): the controller takes only counters above its start, so this clock must not lag the vehicle's"},
        {"sender", SBMS_OPT_NUMBER, &sender, 0.0, 9e15, 0, 1, 0, NULL, NULL, NULL, "1", "sender id (one counter per sender)"},
        {"state", SBMS_OPT_STRING, &state_path, 0, 0, 0, 0, 0, NULL, NULL, NULL, "$XDG_STATE_HOME/sbms/goal-<sender>.counter", "where the sender's counter is kept (one number < 9e15; locked through <state>.lock)"},
        {"seq", SBMS_OPT_NUMBER, &seq, 0.0, 9e15, 0, 1, 0, NULL, NULL, NULL, "the counter", "goal seq (per sender; a repeat of the last one is acknowledged, not re-planned)"},
        {"lcm-url", SBMS_OPT_STRING, &url, 0, 0, 0, 0, 0, NULL, NULL, NULL, "LCM's", "LCM URL"},
        {"prefix", SBMS_OPT_STRING, &prefix, 0, 0, 0, 0, 0, NULL, NULL, NULL, "none", "channel prefix"},
        {"allow-network", SBMS_OPT_FLAG, &allow_network, 0, 0, 0, 0, 0, NULL, NULL, NULL, NULL, "accept an LCM URL that reaches beyond this host"},
    };
    const int r = sbms_cli_parse("sbms-goal", "--goal a,b,.. | --ee x,y,z[,qw,qx,qy,qz] [options]", opts,
                                 (int)(sizeof opts / sizeof opts[0]), argc, argv);
    if (r != 0) {
        return r == 1 ? 0 : 2;
    }
    if ((ngoal == 0) == (nee == 0)) {
        fprintf(stderr, "sbms-goal: exactly one of --goal and --ee is required (see --help)\n");
        return 2;
    }
    if (nee != 0 && nee != 3 && nee != 7) {
        fprintf(stderr, "sbms-goal: --ee: %d values; want 3 (x,y,z) or 7 (x,y,z,qw,qx,qy,qz)\n", nee);
        return 2;
    }
    /* the controller takes a unit quaternion only (within 1e-6): normalized here, where an
     * operator's four typed digits are expected; its norm by hypot, which cannot overflow */
    qn = nee == 7 ? hypot(hypot(ee[3], ee[4]), hypot(ee[5], ee[6])) : 1.0;
    if (!(qn > 1e-6) || !isfinite(qn)) {
        fprintf(stderr, "sbms-goal: --ee: the quaternion has zero length or is not finite\n");
        return 2;
    }
    if (rns && nee == 0) {
        fprintf(stderr, "sbms-goal: --rns: only with --ee\n");
        return 2;
    }
    if (state_path == NULL) {
        const char *xdg = getenv("XDG_STATE_HOME"), *home = getenv("HOME");
        if (xdg != NULL && xdg[0] == '/') {
            snprintf(state_default, sizeof state_default, "%s/sbms/goal-%.0f.counter", xdg, sender);
        } else {
            snprintf(state_default, sizeof state_default, "%s/.local/state/sbms/goal-%.0f.counter",
                     home != NULL ? home : "/tmp", sender);
        }
        state_path = state_default;
    }
    memset(&msg, 0, sizeof msg);
    msg.utime = wall_us();
    msg.n = ngoal;
    for (j = 0; j < ngoal; ++j) {
        msg.q_goal[j] = goal[j];
    }
    msg.duration_s = duration;
    memset(&ee_msg, 0, sizeof ee_msg);
    ee_msg.utime = msg.utime;
    for (j = 0; j < 3; ++j) {
        ee_msg.p_I[j] = ee[j];
    }
    ee_msg.have_quat = (int8_t)(nee == 7);
    ee_msg.quat_I[0] = 1.0;
    for (j = 0; nee == 7 && j < 4; ++j) {
        ee_msg.quat_I[j] = ee[3 + j] / qn;
    }
    ee_msg.duration_s = duration;
    ee_msg.rns = (int8_t)(rns != 0);
    if (key_path != NULL) {
        if (sbms_goal_auth_load_key(key_path, key, err, (int)sizeof err) != 0) {
            fprintf(stderr, "sbms-goal: --key: %s\n", err);
            return 2;
        }
        if (next_counter(state_path, &counter, &lock_fd) != 0) {
            return 1;
        }
    } else {
        counter = msg.utime;
    }
    msg.seq = seq >= 0.0 ? (int64_t)seq : counter;
    ee_msg.seq = msg.seq;
    if (key_path != NULL
        && (nee != 0 ? sbms_goal_auth_sign_ee(key, (int64_t)sender, counter, &ee_msg)
                     : sbms_goal_auth_sign(key, (int64_t)sender, counter, &msg)) != 0) {
        fprintf(stderr, "sbms-goal: signing failed\n");
        return 1;
    }
    memset(key, 0, sizeof key);
    len = nee != 0 ? sbms_ee_goal_t_encode(buf, 0, (int)sizeof buf, &ee_msg)
                   : sbms_goal_t_encode(buf, 0, (int)sizeof buf, &msg);
    if (len < 0 || snprintf(channel, sizeof channel, "%s%s", prefix, nee != 0 ? "SBMS_EE_GOAL" : "SBMS_GOAL")
                       >= (int)sizeof channel) {
        fprintf(stderr, "sbms-goal: cannot encode (prefix too long?)\n");
        return 2;
    }
    if (sbms_lcm_url_check(url, allow_network, err, sizeof err) != 0) {
        fprintf(stderr, "sbms-goal: %s\n", err);
        return 2;
    }
    lcm = lcm_create(url);
    if (lcm == NULL) {
        fprintf(stderr, "sbms-goal: cannot create LCM for '%s'\n", url != NULL ? url : "(default)");
        return 1;
    }
    if (lcm_publish(lcm, channel, buf, (unsigned)len) != 0) {
        fprintf(stderr, "sbms-goal: publish failed\n");
        lcm_destroy(lcm);
        return 1;
    }
    lcm_destroy(lcm);
    if (lock_fd >= 0) {
        (void)close(lock_fd);           /* the next sender of this state file may go on */
    }
    printf("{\"seq\":%lld,\"kind\":\"%s\",\"sender\":%.0f,\"counter\":%lld,\"signed\":%s}\n", (long long)msg.seq,
           nee != 0 ? "ee" : "joint", sender, (long long)counter, key_path != NULL ? "true" : "false");
    return 0;
}
