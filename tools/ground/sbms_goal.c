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
 * ~/.local/state/...): counter = max(last + 1, wall clock in us), written and fsynced
 * before the goal is sent (a crash can skip counters, never reuse one). seq defaults to the
 * counter too, so every goal sent is a new goal. Prints one JSON line (seq, counter,
 * signed). Exit status 0; 2 for bad arguments or a bad key; 1 if sending failed.
 */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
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

/* the next counter of a sender: max(last + 1, now), persisted first; -1 on an error */
static int next_counter(const char *path, int64_t *counter)
{
    char buf[64], tmp[576];
    long long last = 0;
    int64_t now = wall_us();
    FILE *f = fopen(path, "r");
    int fd;
    if (f != NULL) {
        if (fgets(buf, sizeof buf, f) == NULL || sscanf(buf, "%lld", &last) != 1) {
            fclose(f);
            fprintf(stderr, "sbms-goal: state %s: unreadable counter\n", path);
            return -1;
        }
        fclose(f);
    } else if (errno != ENOENT) {
        fprintf(stderr, "sbms-goal: state %s: %s\n", path, strerror(errno));
        return -1;
    }
    *counter = (last + 1 > now) ? (int64_t)last + 1 : now;
    if (snprintf(tmp, sizeof tmp, "%s.tmp", path) >= (int)sizeof tmp) {
        fprintf(stderr, "sbms-goal: state path too long\n");
        return -1;
    }
    make_parents(path);
    fd = open(tmp, O_WRONLY | O_CREAT | O_TRUNC, 0600);
    if (fd < 0) {
        fprintf(stderr, "sbms-goal: state %s: %s\n", tmp, strerror(errno));
        return -1;
    }
    snprintf(buf, sizeof buf, "%lld\n", (long long)*counter);
    if (write(fd, buf, strlen(buf)) != (ssize_t)strlen(buf) || fsync(fd) != 0 || close(fd) != 0
        || rename(tmp, path) != 0) {
        fprintf(stderr, "sbms-goal: state %s: cannot write (%s)\n", path, strerror(errno));
        return -1;
    }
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
    lcm_t *lcm;
    char channel[128];
    const sbms_opt_t opts[] = {
        {"goal", SBMS_OPT_LIST, goal, -1e3, 1e3, 0, 0, 12, &ngoal, NULL, "rad", NULL, "goal joint angles, n values (or --ee)"},
        {"ee", SBMS_OPT_LIST, ee, -1e6, 1e6, 0, 0, 7, &nee, NULL, "m", NULL, "end-effector goal x,y,z[,qw,qx,qy,qz], inertial frame (or --goal)"},
        {"rns", SBMS_OPT_FLAG, &rns, 0, 0, 0, 0, 0, NULL, NULL, NULL, NULL, "--ee: reaction null space (the base does not turn; redundant arms)"},
        {"duration", SBMS_OPT_NUMBER, &duration, 0.0, 1e6, 1, 0, 0, NULL, NULL, "s", "10", "motion time"},
        {"key", SBMS_OPT_STRING, &key_path, 0, 0, 0, 0, 0, NULL, NULL, NULL, "none (unsigned)", "sign with this 32-byte key (mode 0600)"},
        {"sender", SBMS_OPT_NUMBER, &sender, 0.0, 9e15, 0, 1, 0, NULL, NULL, NULL, "1", "sender id (one counter per sender)"},
        {"state", SBMS_OPT_STRING, &state_path, 0, 0, 0, 0, 0, NULL, NULL, NULL, "$XDG_STATE_HOME/sbms/goal-<sender>.counter", "where the sender's counter is kept"},
        {"seq", SBMS_OPT_NUMBER, &seq, 0.0, 9e15, 0, 1, 0, NULL, NULL, NULL, "the counter", "goal seq"},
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
        if (next_counter(state_path, &counter) != 0) {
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
    printf("{\"seq\":%lld,\"kind\":\"%s\",\"sender\":%.0f,\"counter\":%lld,\"signed\":%s}\n", (long long)msg.seq,
           nee != 0 ? "ee" : "joint", sender, (long long)counter, key_path != NULL ? "true" : "false");
    return 0;
}
