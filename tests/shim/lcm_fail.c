/*
 * lcm_fail.c - fault injection for the LCM calls of a running node (LD_PRELOAD).
 *
 *   SBMS_LCM_FAIL='FUNC[/CHANNEL]:N[,...]' LD_PRELOAD=.../liblcm_fail.so sbms-plant ...
 *
 * Interposes lcm_publish, lcm_handle, lcm_handle_timeout, lcm_get_fileno and lcm_subscribe
 * of the dynamically linked liblcm: the first N calls of FUNC go through to LCM, every
 * later one fails as LCM reports a failure (-1, or NULL for lcm_subscribe; errno = EIO for
 * lcm_handle and lcm_handle_timeout). For lcm_publish, /CHANNEL counts and fails only the
 * publishes on channels that contain CHANNEL (e.g. lcm_publish/SBMS_COMMAND:10). A spec
 * this shim cannot read aborts the process with one line on stderr, so a test never runs
 * without the fault it asked for. Counting is atomic (LCM's receive thread may call in).
 * Every call through the dynamic linker is seen: the program's (the nodes link liblcm
 * dynamically, which tools/tests/test_node_lcm_failures.py checks) and Debian liblcm's own
 * PLT calls: its lcm_handle_timeout calls lcm_get_fileno and lcm_handle, so failing those
 * fails it too (and a failing lcm_get_fileno makes liblcm's lcm_handle_timeout abort in
 * FD_SET: LCM's behaviour, not a node's; the plant never calls lcm_get_fileno itself).
 * Calls inside one of liblcm's files to a static function are not seen.
 *
 * sched_setaffinity (the C library's) can be failed the same way (EINVAL), for the error
 * paths of a node's CPU set-up once LCM exists, and lcm_create (NULL, as for a URL LCM
 * cannot open), for a node's start-up without LCM. And the shim counts what the process
 * creates and releases: with SBMS_LCM_COUNT=FILE, at exit it writes to FILE one line
 * "lcm_create N lcm_destroy M" (handles created, i.e. not NULL, and handles destroyed),
 * so that a test sees a handle an error path forgot.
 *
 * A test tool: built by mk/tests.mk, never linked into a node.
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <lcm/lcm.h>

#include <sched.h>

enum { F_PUBLISH, F_HANDLE, F_HANDLE_TIMEOUT, F_GET_FILENO, F_SUBSCRIBE, F_SETAFFINITY, F_CREATE, F_COUNT };

static const char *const k_names[F_COUNT] = {
    "lcm_publish", "lcm_handle", "lcm_handle_timeout", "lcm_get_fileno", "lcm_subscribe",
    "sched_setaffinity", "lcm_create"
};

/* handles created and released (atomic) */
static long long g_created, g_destroyed;

static struct {
    int armed;            /* a spec names this function */
    long long after;      /* calls that succeed */
    long long calls;      /* calls seen (atomic) */
    char channel[96];     /* lcm_publish: only channels containing this ("" = all) */
} g_fail[F_COUNT];

static int g_parsed = 0;

static void die(const char *what, const char *spec)
{
    fprintf(stderr, "lcm_fail: SBMS_LCM_FAIL: %s: '%s'\n", what, spec);
    abort();
}

static void parse(void)
{
    const char *env = getenv("SBMS_LCM_FAIL");
    char buf[512], *item, *save = NULL;
    if (env == NULL || env[0] == '\0') {
        return;
    }
    if (strlen(env) >= sizeof buf) {
        die("too long", env);
    }
    strcpy(buf, env);
    for (item = strtok_r(buf, ",", &save); item != NULL; item = strtok_r(NULL, ",", &save)) {
        char *colon = strrchr(item, ':'), *slash, *end;
        long long n;
        int f;
        if (colon == NULL) {
            die("expected FUNC[/CHANNEL]:N", item);
        }
        *colon = '\0';
        errno = 0;
        n = strtoll(colon + 1, &end, 10);
        if (errno != 0 || end == colon + 1 || *end != '\0' || n < 0) {
            die("N must be an integer >= 0", colon + 1);
        }
        slash = strchr(item, '/');
        if (slash != NULL) {
            *slash = '\0';
        }
        for (f = 0; f < F_COUNT && strcmp(item, k_names[f]) != 0; ++f) {
        }
        if (f == F_COUNT) {
            die("unknown function", item);
        }
        if (slash != NULL) {
            if (f != F_PUBLISH || strlen(slash + 1) >= sizeof g_fail[f].channel) {
                die("a /CHANNEL only for lcm_publish, shorter than 96", slash + 1);
            }
            strcpy(g_fail[f].channel, slash + 1);
        }
        g_fail[f].armed = 1;
        g_fail[f].after = n;
    }
}

static void ensure_parsed(void)
{
    if (!__atomic_load_n(&g_parsed, __ATOMIC_ACQUIRE)) {
        /* the first call is made by the main thread, before LCM starts its own */
        parse();
        __atomic_store_n(&g_parsed, 1, __ATOMIC_RELEASE);
    }
}

/* 1 if this call of f is to fail */
static int fail_now(int f)
{
    ensure_parsed();
    if (!g_fail[f].armed) {
        return 0;
    }
    return __atomic_fetch_add(&g_fail[f].calls, 1, __ATOMIC_RELAXED) >= g_fail[f].after;
}

static void *real(const char *name)
{
    void *p = dlsym(RTLD_NEXT, name);
    if (p == NULL) {
        fprintf(stderr, "lcm_fail: %s not found in the next library: %s\n", name, dlerror());
        abort();
    }
    return p;
}

int lcm_publish(lcm_t *lcm, const char *channel, const void *data, unsigned int datalen)
{
    typedef int (*fn_t)(lcm_t *, const char *, const void *, unsigned int);
    static fn_t next = NULL;
    if (next == NULL) {
        next = (fn_t)real("lcm_publish");
    }
    ensure_parsed();
    if ((g_fail[F_PUBLISH].channel[0] == '\0' || strstr(channel, g_fail[F_PUBLISH].channel) != NULL)
        && fail_now(F_PUBLISH)) {
        return -1;
    }
    return next(lcm, channel, data, datalen);
}

int lcm_handle(lcm_t *lcm)
{
    typedef int (*fn_t)(lcm_t *);
    static fn_t next = NULL;
    if (next == NULL) {
        next = (fn_t)real("lcm_handle");
    }
    if (fail_now(F_HANDLE)) {
        errno = EIO;
        return -1;
    }
    return next(lcm);
}

int lcm_handle_timeout(lcm_t *lcm, int timeout_millis)
{
    typedef int (*fn_t)(lcm_t *, int);
    static fn_t next = NULL;
    if (next == NULL) {
        next = (fn_t)real("lcm_handle_timeout");
    }
    if (fail_now(F_HANDLE_TIMEOUT)) {
        errno = EIO;
        return -1;
    }
    return next(lcm, timeout_millis);
}

int lcm_get_fileno(lcm_t *lcm)
{
    typedef int (*fn_t)(lcm_t *);
    static fn_t next = NULL;
    if (next == NULL) {
        next = (fn_t)real("lcm_get_fileno");
    }
    if (fail_now(F_GET_FILENO)) {
        return -1;
    }
    return next(lcm);
}

lcm_subscription_t *lcm_subscribe(lcm_t *lcm, const char *channel, lcm_msg_handler_t handler, void *userdata)
{
    typedef lcm_subscription_t *(*fn_t)(lcm_t *, const char *, lcm_msg_handler_t, void *);
    static fn_t next = NULL;
    if (next == NULL) {
        next = (fn_t)real("lcm_subscribe");
    }
    if (fail_now(F_SUBSCRIBE)) {
        return NULL;
    }
    return next(lcm, channel, handler, userdata);
}

int sched_setaffinity(pid_t pid, size_t size, const cpu_set_t *mask)
{
    typedef int (*fn_t)(pid_t, size_t, const cpu_set_t *);
    static fn_t next = NULL;
    if (next == NULL) {
        next = (fn_t)real("sched_setaffinity");
    }
    if (fail_now(F_SETAFFINITY)) {
        errno = EINVAL;
        return -1;
    }
    return next(pid, size, mask);
}

lcm_t *lcm_create(const char *provider)
{
    typedef lcm_t *(*fn_t)(const char *);
    static fn_t next = NULL;
    lcm_t *l;
    if (next == NULL) {
        next = (fn_t)real("lcm_create");
    }
    if (fail_now(F_CREATE)) {
        return NULL;
    }
    l = next(provider);
    if (l != NULL) {
        __atomic_fetch_add(&g_created, 1, __ATOMIC_RELAXED);
    }
    return l;
}

void lcm_destroy(lcm_t *lcm)
{
    typedef void (*fn_t)(lcm_t *);
    static fn_t next = NULL;
    if (next == NULL) {
        next = (fn_t)real("lcm_destroy");
    }
    if (lcm != NULL) {
        __atomic_fetch_add(&g_destroyed, 1, __ATOMIC_RELAXED);
    }
    next(lcm);
}

/* at exit (main returned or exit was called): the counts, if asked */
__attribute__((destructor)) static void write_counts(void)
{
    const char *path = getenv("SBMS_LCM_COUNT");
    FILE *f;
    if (path == NULL || path[0] == '\0') {
        return;
    }
    f = fopen(path, "w");
    if (f == NULL) {
        return;
    }
    fprintf(f, "lcm_create %lld lcm_destroy %lld\n", __atomic_load_n(&g_created, __ATOMIC_RELAXED),
            __atomic_load_n(&g_destroyed, __ATOMIC_RELAXED));
    fclose(f);
}
