/**
 * @file plant_node_main.c
 * @brief sbms-plant: the simulated free-floating manipulator as an LCM node.
 *
 *   sbms-plant --model FILE [--lcm-url URL] [--prefix P] [--mode lockstep|realtime]
 *              [--dt S] [--substeps K] [--duration S] [--q0 a,b,..] [--qd0 a,b,..]
 *              [--base-twist0 vx,vy,vz,wx,wy,wz] [--cmd-timeout S] [--stale S]
 *              [--tau-max NM] [--integrator rk4|semi-euler|euler]
 *
 * Every number is range-checked before use (the ranges are in usage() and sim/README.md);
 * a value out of range is one line on stderr naming the option and the range, status 2.
 * Without --base-twist0 the base starts with the twist of zero total momentum for q0, qd0.
 * Prints one JSON summary line on stdout at the end. Exit status: 0 at the duration or
 * after SIGINT/SIGTERM; 2 for bad arguments or a bad model; 3 if a lockstep command did
 * not come within --cmd-timeout; 1 for any other failure.
 */
#include <errno.h>
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "sbms_cli.h"
#include "sbms_model_json.h"

#include "plant_node.h"

static volatile sig_atomic_t g_stop = 0;

/** Largest |value| of --q0 (rad), --qd0 (rad/s) and --base-twist0 (m/s, rad/s). */
#define STATE0_MAX_ABS 1e3

static void on_signal(int sig)
{
    (void)sig;
    g_stop = 1;
}

static void usage(FILE *f)
{
    fprintf(f,
            "usage: sbms-plant --model FILE [--lcm-url URL] [--prefix P]\n"
            "                  [--mode lockstep|realtime] [--dt S] [--substeps K]\n"
            "                  [--duration S] [--q0 a,b,..] [--qd0 a,b,..]\n"
            "                  [--base-twist0 vx,vy,vz,wx,wy,wz] [--cmd-timeout S]\n"
            "                  [--stale S] [--tau-max NM] [--integrator rk4|semi-euler|euler]\n"
            "  --dt S           plant step (s), default 1e-3, range [1e-6, 1]\n"
            "  --substeps K     plant steps per state/command exchange, default 1, range [1, 1e6]\n"
            "  --duration S     simulated time (s), default 10, range [0, 1e7]; 0 runs until a signal\n"
            "  --cmd-timeout S  lockstep: wall time to wait for a command, default 2, range (0, 3600]\n"
            "  --stale S        realtime: command age giving zero torque, default 0.1, range (0, 3600]\n"
            "  --tau-max NM     torque limit (N m) of joints without one in the model, range (0, 1e6],\n"
            "                   default 1000; every applied torque is saturated at its joint limit\n"
            "  --q0, --qd0      joint angles (rad) / rates (rad/s), n numbers, each in [-1e3, 1e3]\n"
            "  --base-twist0    base twist [v (m/s); w (rad/s)], base frame, each in [-1e3, 1e3];\n"
            "                   default: the twist of zero total momentum\n");
}

/* parses a number of option a in [lo, hi] (lo excluded if lo_open); prints one line why
   not; 0 ok, -1 bad */
static int option_double(const char *a, const char *v, double lo, int lo_open, double hi,
                         const char *unit, double *out)
{
    if (sbms_cli_parse_double(v, out) != 0) {
        fprintf(stderr, "sbms-plant: %s: '%s' is not a finite number\n", a, v);
        return -1;
    }
    if ((lo_open ? !(*out > lo) : !(*out >= lo)) || !(*out <= hi)) {
        fprintf(stderr, "sbms-plant: %s: %s is out of range %s%g, %g] %s\n", a, v, lo_open ? "(" : "[",
                lo, hi, unit);
        return -1;
    }
    return 0;
}

/* parses a list of option a with each |value| <= max_abs; 0 ok, -1 bad (one line said) */
static int option_list(const char *a, const char *v, double *out, int max, double max_abs, int *count)
{
    int k;
    if (sbms_cli_parse_list(v, out, max, count) != 0) {
        fprintf(stderr, "sbms-plant: %s: '%s' is not a list of 1..%d finite numbers\n", a, v, max);
        return -1;
    }
    for (k = 0; k < *count; ++k) {
        if (!(fabs(out[k]) <= max_abs)) {
            fprintf(stderr, "sbms-plant: %s: element %d (%g) is out of range [-%g, %g]\n", a, k, out[k],
                    max_abs, max_abs);
            return -1;
        }
    }
    return 0;
}

int main(int argc, char **argv)
{
    static sbms_plant_node_t node;  /* large; keep it off the stack */
    sbms_plant_node_config_t cfg;
    sbms_model_t model;
    sbms_plant_state_t x0;
    struct sigaction sa;
    char err[256], summary[2048];
    const char *model_path = NULL, *url = NULL;
    const char *q0_s = NULL, *qd0_s = NULL, *tw0_s = NULL;
    double q0[SBMS_MAX_DOF], qd0[SBMS_MAX_DOF], tw0[6];
    int nq0 = 0, nqd0 = 0, ntw0 = 0;
    lcm_t *lcm;
    sbms_plant_node_run_t rr;
    const char *reason;
    int i, status;

    sbms_plant_node_config_default(&cfg);
    for (i = 1; i < argc; ++i) {
        const char *a = argv[i];
        const char *v = (i + 1 < argc) ? argv[i + 1] : NULL;
        int bad = 0;
        if (strcmp(a, "-h") == 0 || strcmp(a, "--help") == 0) {
            usage(stdout);
            return 0;
        }
        if (v == NULL) {
            fprintf(stderr, "sbms-plant: %s needs a value (or is unknown)\n", a);
            usage(stderr);
            return 2;
        }
        if (strcmp(a, "--model") == 0) {
            model_path = v;
        } else if (strcmp(a, "--lcm-url") == 0) {
            url = v;
        } else if (strcmp(a, "--prefix") == 0) {
            if (strlen(v) >= sizeof cfg.prefix) {
                bad = 1;
            } else {
                strcpy(cfg.prefix, v);
            }
        } else if (strcmp(a, "--mode") == 0) {
            if (strcmp(v, "lockstep") == 0) {
                cfg.mode = SBMS_PLANT_NODE_LOCKSTEP;
            } else if (strcmp(v, "realtime") == 0) {
                cfg.mode = SBMS_PLANT_NODE_REALTIME;
            } else {
                bad = 1;
            }
        } else if (strcmp(a, "--integrator") == 0) {
            if (strcmp(v, "rk4") == 0) {
                cfg.integrator = SBMS_PLANT_RK4;
            } else if (strcmp(v, "semi-euler") == 0) {
                cfg.integrator = SBMS_PLANT_SEMI_EULER;
            } else if (strcmp(v, "euler") == 0) {
                cfg.integrator = SBMS_PLANT_EULER;
            } else {
                bad = 1;
            }
        } else if (strcmp(a, "--dt") == 0) {
            if (option_double(a, v, SBMS_PLANT_NODE_DT_MIN_S, 0, SBMS_PLANT_NODE_DT_MAX_S, "s", &cfg.dt_s) != 0) {
                return 2;
            }
        } else if (strcmp(a, "--substeps") == 0) {
            double k;
            if (option_double(a, v, 1.0, 0, (double)SBMS_PLANT_NODE_SUBSTEPS_MAX, "steps", &k) != 0) {
                return 2;
            }
            bad = k != floor(k);
            cfg.substeps = bad ? 1 : (int)k;
        } else if (strcmp(a, "--duration") == 0) {
            if (option_double(a, v, 0.0, 0, SBMS_PLANT_NODE_DURATION_MAX_S, "s", &cfg.duration_s) != 0) {
                return 2;
            }
        } else if (strcmp(a, "--cmd-timeout") == 0) {
            if (option_double(a, v, 0.0, 1, SBMS_PLANT_NODE_TIMEOUT_MAX_S, "s", &cfg.cmd_timeout_s) != 0) {
                return 2;
            }
        } else if (strcmp(a, "--stale") == 0) {
            if (option_double(a, v, 0.0, 1, SBMS_PLANT_NODE_TIMEOUT_MAX_S, "s", &cfg.stale_s) != 0) {
                return 2;
            }
        } else if (strcmp(a, "--tau-max") == 0) {
            if (option_double(a, v, 0.0, 1, SBMS_PLANT_NODE_TAU_MAX_NM, "N m", &cfg.tau_max_Nm) != 0) {
                return 2;
            }
        } else if (strcmp(a, "--q0") == 0) {
            q0_s = v;
            if (option_list(a, v, q0, SBMS_MAX_DOF, STATE0_MAX_ABS, &nq0) != 0) {
                return 2;
            }
        } else if (strcmp(a, "--qd0") == 0) {
            qd0_s = v;
            if (option_list(a, v, qd0, SBMS_MAX_DOF, STATE0_MAX_ABS, &nqd0) != 0) {
                return 2;
            }
        } else if (strcmp(a, "--base-twist0") == 0) {
            tw0_s = v;
            if (option_list(a, v, tw0, 6, STATE0_MAX_ABS, &ntw0) != 0) {
                return 2;
            }
            bad = ntw0 != 6;
        } else {
            fprintf(stderr, "sbms-plant: unknown option %s\n", a);
            usage(stderr);
            return 2;
        }
        if (bad) {
            fprintf(stderr, "sbms-plant: bad value for %s: '%s'\n", a, v);
            return 2;
        }
        ++i;
    }
    if (model_path == NULL) {
        fprintf(stderr, "sbms-plant: --model FILE is required\n");
        usage(stderr);
        return 2;
    }
    if (sbms_model_json_load(model_path, &model, err, sizeof err) != 0) {
        fprintf(stderr, "sbms-plant: %s: %s\n", model_path, err);
        return 2;
    }
    if ((q0_s != NULL && nq0 != model.n) || (qd0_s != NULL && nqd0 != model.n)) {
        fprintf(stderr, "sbms-plant: --q0 and --qd0 need %d numbers (the model's n)\n", model.n);
        return 2;
    }

    /* initial state: q0, qd0, the base at the origin, attitude identity */
    sbms_plant_state_rest(&x0);
    for (i = 0; i < model.n; ++i) {
        x0.q[i] = q0_s != NULL ? q0[i] : 0.0;
        x0.qd[i] = qd0_s != NULL ? qd0[i] : 0.0;
    }
    if (tw0_s == NULL) {
        sbms_plant_t probe;  /* only for its parameters */
        if (sbms_plant_init(&probe, &model, NULL) != SBMS_OK
            || sbms_plant_zero_momentum_twist(&probe.params, x0.q, x0.qd, tw0) != SBMS_OK) {
            fprintf(stderr, "sbms-plant: %s: the plant cannot use this model\n", model_path);
            return 2;
        }
    }
    for (i = 0; i < 3; ++i) {
        x0.v_b[i] = tw0[i];
        x0.w_b[i] = tw0[3 + i];
    }

    lcm = lcm_create(url);
    if (lcm == NULL) {
        fprintf(stderr, "sbms-plant: cannot create LCM for '%s'\n", url != NULL ? url : "(default)");
        return 1;
    }
    if (sbms_plant_node_init(&node, &model, &cfg, &x0, lcm) != 0) {
        fprintf(stderr, "sbms-plant: %s\n", node.error);
        lcm_destroy(lcm);
        return 2;
    }

    /* SIGINT/SIGTERM end the run cleanly; no SA_RESTART, so waits return early */
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal;
    sigemptyset(&sa.sa_mask);
    sa.sa_flags = 0;
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGTERM, &sa, NULL);
    node.stop = &g_stop;

    rr = sbms_plant_node_run(&node);
    switch (rr) {
    case SBMS_PLANT_NODE_RUN_DONE:
        reason = "duration";
        status = 0;
        break;
    case SBMS_PLANT_NODE_RUN_STOPPED:
        reason = "signal";
        status = 0;
        break;
    case SBMS_PLANT_NODE_RUN_TIMEOUT:
        reason = "timeout";
        status = 3;
        break;
    default:
        reason = "error";
        status = 1;
        break;
    }
    if (status != 0) {
        fprintf(stderr, "sbms-plant: %s\n", node.error);
    }
    sbms_plant_node_summary_json(&node, reason, summary, sizeof summary);
    printf("%s\n", summary);
    fflush(stdout);

    sbms_plant_node_close(&node);
    lcm_destroy(lcm);
    return status;
}
