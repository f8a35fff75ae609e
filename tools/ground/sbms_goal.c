/**
 * @file sbms_goal.c
 * @brief sbms-goal: sends one operator goal on LCM, signed when given a key.
 *
 *   sbms-goal --goal a,b,.. [--duration S] [--key FILE] [--sender ID] [--state FILE]
 *             [--seq N] [--lcm-url URL] [--prefix P]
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
    uint8_t key[SBMS_GOAL_AUTH_KEY_BYTES];
    uint8_t buf[512];
    char err[256], state_default[512];
    const char *key_path = NULL, *state_path = NULL, *url = NULL, *prefix = "";
    double goal[12], duration = 10.0, sender = 1.0, seq = -1.0;
    int ngoal = 0, len, j, allow_network = 0;
    int64_t counter = 0;
    lcm_t *lcm;
    char channel[128];
    const sbms_opt_t opts[] = {
        {"goal", SBMS_OPT_LIST, goal, -1e3, 1e3, 0, 0, 12, &ngoal, NULL, "rad", NULL, "goal joint angles, n values; required"},
        {"duration", SBMS_OPT_NUMBER, &duration, 0.0, 1e6, 1, 0, 0, NULL, NULL, "s", "10", "motion time"},
        {"key", SBMS_OPT_STRING, &key_path, 0, 0, 0, 0, 0, NULL, NULL, NULL, "none (unsigned)", "sign with this 32-byte key (mode 0600)"},
        {"sender", SBMS_OPT_NUMBER, &sender, 0.0, 9e15, 0, 1, 0, NULL, NULL, NULL, "1", "sender id (one counter per sender)"},
        {"state", SBMS_OPT_STRING, &state_path, 0, 0, 0, 0, 0, NULL, NULL, NULL, "$XDG_STATE_HOME/sbms/goal-<sender>.counter", "where the sender's counter is kept"},
        {"seq", SBMS_OPT_NUMBER, &seq, 0.0, 9e15, 0, 1, 0, NULL, NULL, NULL, "the counter", "goal seq"},
        {"lcm-url", SBMS_OPT_STRING, &url, 0, 0, 0, 0, 0, NULL, NULL, NULL, "LCM's", "LCM URL"},
        {"prefix", SBMS_OPT_STRING, &prefix, 0, 0, 0, 0, 0, NULL, NULL, NULL, "none", "channel prefix"},
        {"allow-network", SBMS_OPT_FLAG, &allow_network, 0, 0, 0, 0, 0, NULL, NULL, NULL, NULL, "accept an LCM URL that reaches beyond this host"},
    };
    const int r = sbms_cli_parse("sbms-goal", "--goal a,b,.. [options]", opts, (int)(sizeof opts / sizeof opts[0]),
                                 argc, argv);
    if (r != 0) {
        return r == 1 ? 0 : 2;
    }
    if (ngoal == 0) {
        fprintf(stderr, "sbms-goal: --goal is required (see --help)\n");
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
    if (key_path != NULL && sbms_goal_auth_sign(key, (int64_t)sender, counter, &msg) != 0) {
        fprintf(stderr, "sbms-goal: signing failed\n");
        return 1;
    }
    memset(key, 0, sizeof key);
    len = sbms_goal_t_encode(buf, 0, (int)sizeof buf, &msg);
    if (len < 0 || snprintf(channel, sizeof channel, "%sSBMS_GOAL", prefix) >= (int)sizeof channel) {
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
    printf("{\"seq\":%lld,\"sender\":%.0f,\"counter\":%lld,\"signed\":%s}\n", (long long)msg.seq, sender,
           (long long)counter, key_path != NULL ? "true" : "false");
    return 0;
}
