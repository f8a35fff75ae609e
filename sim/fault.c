/*
 * fault.c - the fault model of a scenario (fault.h): parsing and application.
 */
#include "fault.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

static const char *const kind_names[SBMS_FAULT_KINDS] = {
    "sensor.noise", "sensor.bias", "sensor.quantize", "sensor.glitch", "sensor.stuck",
    "sensor.twist_noise", "actuator.bias", "actuator.scale", "actuator.saturation",
    "actuator.dead", "actuator.lag", "plant.payload", "transport.flood"
};

const char *sbms_fault_kind_str(sbms_fault_kind_t kind)
{
    return ((int)kind >= 0 && kind < SBMS_FAULT_KINDS) ? kind_names[kind] : "?";
}

void sbms_fault_set_init(sbms_fault_set_t *fs, int n, uint64_t seed)
{
    memset(fs, 0, sizeof *fs);
    fs->n = n;
    sbms_fault_rng_seed(fs->rng_sensor, seed, 101u);
    sbms_fault_rng_seed(fs->rng_flood, seed, 102u);
}

/* ---- parsing ------------------------------------------------------------------------ */

static int fail(char *err, size_t size, const char *where, const char *field, const char *why)
{
    if (err != NULL && size > 0) {
        (void)snprintf(err, size, "%s%s%s: %s", where, field[0] ? "." : "", field, why);
    }
    return -1;
}

/* a finite number field; absent: *out = dflt; 0 ok, -1 bad (err set) */
static int get_num(const cJSON *obj, const char *key, double dflt, double lo, double hi, double *out,
                   const char *where, char *err, size_t size)
{
    const cJSON *it = cJSON_GetObjectItemCaseSensitive(obj, key);
    char why[96];
    if (it == NULL) {
        *out = dflt;
        return 0;
    }
    if (!cJSON_IsNumber(it) || !isfinite(it->valuedouble)) {
        return fail(err, size, where, key, "must be a finite number");
    }
    if (!(it->valuedouble >= lo && it->valuedouble <= hi)) {
        (void)snprintf(why, sizeof why, "must be in [%g, %g]", lo, hi);
        return fail(err, size, where, key, why);
    }
    *out = it->valuedouble;
    return 0;
}

/* a per-joint field: a number (all joints) or an array of n numbers */
static int get_joint_vals(const cJSON *obj, const char *key, int n, double dflt, double lo, double hi,
                          double out[SBMS_MAX_DOF], const char *where, char *err, size_t size)
{
    const cJSON *it = cJSON_GetObjectItemCaseSensitive(obj, key);
    char why[96];
    int j;
    for (j = 0; j < SBMS_MAX_DOF; ++j) {
        out[j] = dflt;
    }
    if (it == NULL) {
        return 0;
    }
    (void)snprintf(why, sizeof why, "must be a number or %d numbers in [%g, %g]", n, lo, hi);
    if (cJSON_IsNumber(it)) {
        if (!isfinite(it->valuedouble) || !(it->valuedouble >= lo && it->valuedouble <= hi)) {
            return fail(err, size, where, key, why);
        }
        for (j = 0; j < n; ++j) {
            out[j] = it->valuedouble;
        }
        return 0;
    }
    if (!cJSON_IsArray(it) || cJSON_GetArraySize(it) != n) {
        return fail(err, size, where, key, why);
    }
    for (j = 0; j < n; ++j) {
        const cJSON *e = cJSON_GetArrayItem(it, j);
        if (!cJSON_IsNumber(e) || !isfinite(e->valuedouble) || !(e->valuedouble >= lo && e->valuedouble <= hi)) {
            return fail(err, size, where, key, why);
        }
        out[j] = e->valuedouble;
    }
    return 0;
}

/* every key of obj must be in the NULL-terminated list */
static int check_keys(const cJSON *obj, const char *const *allowed, const char *where, char *err, size_t size)
{
    const cJSON *it;
    cJSON_ArrayForEach(it, obj)
    {
        int k, ok = 0;
        for (k = 0; allowed[k] != NULL; ++k) {
            if (it->string != NULL && strcmp(it->string, allowed[k]) == 0) {
                ok = 1;
                break;
            }
        }
        if (!ok) {
            return fail(err, size, where, it->string != NULL ? it->string : "?", "unknown key");
        }
    }
    return 0;
}

static int64_t s_to_us(double s)
{
    return (int64_t)llround(s * 1e6);
}

int sbms_fault_net_config_from_json(const cJSON *obj, sbms_fault_net_config_t *cfg, const char *where,
                                    char *err, size_t size)
{
    static const char *const keys[] = {"p_drop", "ge", "delay_s", "jitter_s", "jitter", "p_reorder",
                                       "reorder_s", "p_duplicate", "p_corrupt", "corrupt_bits_max",
                                       "stalls", "stall_mode", NULL};
    static const char *const ge_keys[] = {"p_good_to_bad", "p_bad_to_good", "loss_good", "loss_bad", NULL};
    const cJSON *ge, *it;
    double d, bits;
    char w2[96], why[160];
    memset(cfg, 0, sizeof *cfg);
    if (!cJSON_IsObject(obj)) {
        return fail(err, size, where, "", "must be an object");
    }
    if (check_keys(obj, keys, where, err, size) != 0
        || get_num(obj, "p_drop", 0, 0, 1, &cfg->p_drop, where, err, size) != 0
        || get_num(obj, "p_reorder", 0, 0, 1, &cfg->p_reorder, where, err, size) != 0
        || get_num(obj, "p_duplicate", 0, 0, 1, &cfg->p_duplicate, where, err, size) != 0
        || get_num(obj, "p_corrupt", 0, 0, 1, &cfg->p_corrupt, where, err, size) != 0
        || get_num(obj, "corrupt_bits_max", 1, 1, SBMS_FAULT_NET_CORRUPT_BITS_MAX, &bits, where, err, size) != 0) {
        return -1;
    }
    cfg->corrupt_bits_max = (int)bits;
    if (get_num(obj, "delay_s", 0, 0, 1000, &d, where, err, size) != 0) {
        return -1;
    }
    cfg->delay_us = s_to_us(d);
    if (get_num(obj, "jitter_s", 0, 0, 1000, &d, where, err, size) != 0) {
        return -1;
    }
    cfg->jitter_us = s_to_us(d);
    if (get_num(obj, "reorder_s", 0, 0, 1000, &d, where, err, size) != 0) {
        return -1;
    }
    cfg->reorder_us = s_to_us(d);
    it = cJSON_GetObjectItemCaseSensitive(obj, "jitter");
    if (it != NULL) {
        if (cJSON_IsString(it) && strcmp(it->valuestring, "uniform") == 0) {
            cfg->jitter = SBMS_FAULT_NET_JITTER_UNIFORM;
        } else if (cJSON_IsString(it) && strcmp(it->valuestring, "gaussian") == 0) {
            cfg->jitter = SBMS_FAULT_NET_JITTER_GAUSSIAN;
        } else {
            return fail(err, size, where, "jitter", "must be \"uniform\" or \"gaussian\"");
        }
    }
    it = cJSON_GetObjectItemCaseSensitive(obj, "stall_mode");
    if (it != NULL) {
        if (cJSON_IsString(it) && strcmp(it->valuestring, "hold") == 0) {
            cfg->stall_mode = SBMS_FAULT_NET_STALL_HOLD;
        } else if (cJSON_IsString(it) && strcmp(it->valuestring, "drop") == 0) {
            cfg->stall_mode = SBMS_FAULT_NET_STALL_DROP;
        } else {
            return fail(err, size, where, "stall_mode", "must be \"hold\" or \"drop\"");
        }
    }
    ge = cJSON_GetObjectItemCaseSensitive(obj, "ge");
    if (ge != NULL) {
        (void)snprintf(w2, sizeof w2, "%s.ge", where);
        if (!cJSON_IsObject(ge)) {
            return fail(err, size, w2, "", "must be an object");
        }
        if (check_keys(ge, ge_keys, w2, err, size) != 0
            || get_num(ge, "p_good_to_bad", 0, 0, 1, &cfg->ge_p_good_to_bad, w2, err, size) != 0
            || get_num(ge, "p_bad_to_good", 0, 0, 1, &cfg->ge_p_bad_to_good, w2, err, size) != 0
            || get_num(ge, "loss_good", 0, 0, 1, &cfg->ge_loss_good, w2, err, size) != 0
            || get_num(ge, "loss_bad", 0, 0, 1, &cfg->ge_loss_bad, w2, err, size) != 0) {
            return -1;
        }
    }
    it = cJSON_GetObjectItemCaseSensitive(obj, "stalls");
    if (it != NULL) {
        const cJSON *w;
        if (!cJSON_IsArray(it) || cJSON_GetArraySize(it) > SBMS_FAULT_NET_STALLS_MAX) {
            return fail(err, size, where, "stalls", "must be an array of at most 8 [t0, t1] pairs (s)");
        }
        cJSON_ArrayForEach(w, it)
        {
            const cJSON *a = cJSON_GetArrayItem(w, 0), *b = cJSON_GetArrayItem(w, 1);
            if (!cJSON_IsArray(w) || cJSON_GetArraySize(w) != 2 || !cJSON_IsNumber(a) || !cJSON_IsNumber(b)
                || !(a->valuedouble >= 0.0 && a->valuedouble < b->valuedouble && b->valuedouble <= 1e6)) {
                return fail(err, size, where, "stalls", "each window is [t0, t1] with 0 <= t0 < t1 <= 1e6 s");
            }
            cfg->stalls[cfg->n_stalls].t0_us = s_to_us(a->valuedouble);
            cfg->stalls[cfg->n_stalls].t1_us = s_to_us(b->valuedouble);
            cfg->n_stalls++;
        }
    }
    if (sbms_fault_net_config_check(cfg, why, sizeof why) != SBMS_FAULT_NET_OK) {
        return fail(err, size, where, "", why);
    }
    return 0;
}

static int kind_from_str(const char *s)
{
    int k;
    for (k = 0; k < SBMS_FAULT_KINDS; ++k) {
        if (strcmp(s, kind_names[k]) == 0) {
            return k;
        }
    }
    return -1;
}

static int parse_one(sbms_fault_set_t *fs, const cJSON *obj, int index, char *err, size_t size)
{
    static const char *const keys[SBMS_FAULT_KINDS][8] = {
        {"q_sigma", "qd_sigma", NULL}, {"q", "qd", NULL}, {"counts_per_rev", NULL}, {"q", "qd", NULL},
        {NULL}, {"v_sigma", "w_sigma", NULL}, {"tau", NULL}, {"scale", NULL}, {"tau_max", NULL},
        {NULL}, {"tau_s", NULL}, {"mass", "inertia", "com", NULL}, {"channel", "rate_hz", "kind", NULL}};
    const char *allowed[16];
    char where[48];
    const cJSON *it;
    sbms_fault_t *f;
    int k, a = 0, n = fs->n, j;

    (void)snprintf(where, sizeof where, "faults[%d]", index);
    if (!cJSON_IsObject(obj)) {
        return fail(err, size, where, "", "must be an object");
    }
    if (fs->count >= SBMS_FAULT_MAX) {
        return fail(err, size, where, "", "too many faults (at most 32)");
    }
    it = cJSON_GetObjectItemCaseSensitive(obj, "type");
    if (!cJSON_IsString(it) || (k = kind_from_str(it->valuestring)) < 0) {
        return fail(err, size, where, "type", "must be one of sensor.noise, sensor.bias, sensor.quantize, "
                    "sensor.glitch, sensor.stuck, sensor.twist_noise, actuator.bias, actuator.scale, "
                    "actuator.saturation, actuator.dead, actuator.lag, plant.payload, transport.flood");
    }
    allowed[a++] = "type";
    allowed[a++] = "t0";
    allowed[a++] = "t1";
    allowed[a++] = "joints";
    allowed[a++] = "note";
    for (j = 0; keys[k][j] != NULL; ++j) {
        allowed[a++] = keys[k][j];
    }
    allowed[a] = NULL;
    if (check_keys(obj, allowed, where, err, size) != 0) {
        return -1;
    }
    f = &fs->f[fs->count];
    memset(f, 0, sizeof *f);
    f->kind = (sbms_fault_kind_t)k;
    if (get_num(obj, "t0", 0.0, 0.0, 1e7, &f->t0_s, where, err, size) != 0
        || get_num(obj, "t1", INFINITY, 0.0, INFINITY, &f->t1_s, where, err, size) != 0) {
        return -1;
    }
    if (cJSON_GetObjectItemCaseSensitive(obj, "t1") == NULL) {
        f->t1_s = INFINITY;
    }
    if (!(f->t1_s > f->t0_s)) {
        return fail(err, size, where, "t1", "must be > t0");
    }
    it = cJSON_GetObjectItemCaseSensitive(obj, "joints");
    if (it == NULL) {
        f->joints = (1u << n) - 1u;
    } else {
        const cJSON *e;
        if (!cJSON_IsArray(it) || cJSON_GetArraySize(it) < 1) {
            return fail(err, size, where, "joints", "must be a non-empty array of joint indices");
        }
        cJSON_ArrayForEach(e, it)
        {
            if (!cJSON_IsNumber(e) || e->valuedouble != floor(e->valuedouble) || e->valuedouble < 0
                || e->valuedouble >= n) {
                return fail(err, size, where, "joints", "each must be an integer joint index in [0, n)");
            }
            f->joints |= 1u << (int)e->valuedouble;
        }
    }

    switch (f->kind) {
    case SBMS_FAULT_SENSOR_NOISE:
        if (get_joint_vals(obj, "q_sigma", n, 0, 0, 10, f->a, where, err, size) != 0
            || get_joint_vals(obj, "qd_sigma", n, 0, 0, 100, f->b, where, err, size) != 0) {
            return -1;
        }
        break;
    case SBMS_FAULT_SENSOR_BIAS:
    case SBMS_FAULT_SENSOR_GLITCH:
        if (get_joint_vals(obj, "q", n, 0, -100, 100, f->a, where, err, size) != 0
            || get_joint_vals(obj, "qd", n, 0, -1000, 1000, f->b, where, err, size) != 0) {
            return -1;
        }
        break;
    case SBMS_FAULT_SENSOR_QUANTIZE:
        if (get_num(obj, "counts_per_rev", 0, 1, 1e12, &f->x, where, err, size) != 0) {
            return -1;
        }
        if (cJSON_GetObjectItemCaseSensitive(obj, "counts_per_rev") == NULL) {
            return fail(err, size, where, "counts_per_rev", "required");
        }
        break;
    case SBMS_FAULT_SENSOR_TWIST_NOISE:
        if (get_num(obj, "v_sigma", 0, 0, 100, &f->x, where, err, size) != 0
            || get_num(obj, "w_sigma", 0, 0, 100, &f->y, where, err, size) != 0) {
            return -1;
        }
        break;
    case SBMS_FAULT_ACT_BIAS:
        if (get_joint_vals(obj, "tau", n, 0, -1e6, 1e6, f->a, where, err, size) != 0) {
            return -1;
        }
        break;
    case SBMS_FAULT_ACT_SCALE:
        if (get_joint_vals(obj, "scale", n, 1, -10, 10, f->a, where, err, size) != 0) {
            return -1;
        }
        break;
    case SBMS_FAULT_ACT_SATURATION:
        if (get_joint_vals(obj, "tau_max", n, INFINITY, 0, 1e6, f->a, where, err, size) != 0) {
            return -1;
        }
        if (cJSON_GetObjectItemCaseSensitive(obj, "tau_max") == NULL) {
            return fail(err, size, where, "tau_max", "required");
        }
        break;
    case SBMS_FAULT_ACT_LAG:
        if (get_joint_vals(obj, "tau_s", n, 0, 0, 100, f->a, where, err, size) != 0) {
            return -1;
        }
        break;
    case SBMS_FAULT_PLANT_PAYLOAD: {
        const cJSON *in = cJSON_GetObjectItemCaseSensitive(obj, "inertia");
        const cJSON *com = cJSON_GetObjectItemCaseSensitive(obj, "com");
        if (get_num(obj, "mass", 0, 0, 1e6, &f->x, where, err, size) != 0) {
            return -1;
        }
        if (com != NULL) {
            if (!cJSON_IsArray(com) || cJSON_GetArraySize(com) != 3) {
                return fail(err, size, where, "com", "must be an array of 3 numbers (m, last-link frame)");
            }
            for (j = 0; j < 3; ++j) {
                const cJSON *e = cJSON_GetArrayItem(com, j);
                if (!cJSON_IsNumber(e) || !isfinite(e->valuedouble) || fabs(e->valuedouble) > 10.0) {
                    return fail(err, size, where, "com", "entries must be finite numbers in [-10, 10] m");
                }
                f->com[j] = e->valuedouble;
            }
        }
        if (in == NULL) {
            /* a point mass */
        } else if (cJSON_IsNumber(in) && isfinite(in->valuedouble) && in->valuedouble >= 0) {
            f->inertia[0] = f->inertia[4] = f->inertia[8] = in->valuedouble;
        } else if (cJSON_IsArray(in) && cJSON_GetArraySize(in) == 3) {
            for (j = 0; j < 3; ++j) {
                const cJSON *row = cJSON_GetArrayItem(in, j);
                int c;
                if (!cJSON_IsArray(row) || cJSON_GetArraySize(row) != 3) {
                    return fail(err, size, where, "inertia", "must be a number or a 3x3 array");
                }
                for (c = 0; c < 3; ++c) {
                    const cJSON *e = cJSON_GetArrayItem(row, c);
                    if (!cJSON_IsNumber(e) || !isfinite(e->valuedouble)) {
                        return fail(err, size, where, "inertia", "entries must be finite numbers");
                    }
                    f->inertia[3 * j + c] = e->valuedouble;
                }
            }
        } else {
            return fail(err, size, where, "inertia", "must be a number or a 3x3 array");
        }
        fs->payload_configured = 1;
        break;
    }
    case SBMS_FAULT_FLOOD: {
        const cJSON *ch = cJSON_GetObjectItemCaseSensitive(obj, "channel");
        const cJSON *kd = cJSON_GetObjectItemCaseSensitive(obj, "kind");
        if (get_num(obj, "rate_hz", 1000, 1, 1e6, &f->x, where, err, size) != 0) {
            return -1;
        }
        if (ch == NULL || (cJSON_IsString(ch) && strcmp(ch->valuestring, "state") == 0)) {
            f->channel = 0;
        } else if (cJSON_IsString(ch) && strcmp(ch->valuestring, "command") == 0) {
            f->channel = 1;
        } else {
            return fail(err, size, where, "channel", "must be \"state\" or \"command\"");
        }
        if (kd == NULL || (cJSON_IsString(kd) && strcmp(kd->valuestring, "mixed") == 0)) {
            f->flood = SBMS_FAULT_FLOOD_MIXED;
        } else if (cJSON_IsString(kd) && strcmp(kd->valuestring, "garbage") == 0) {
            f->flood = SBMS_FAULT_FLOOD_GARBAGE;
        } else if (cJSON_IsString(kd) && strcmp(kd->valuestring, "truncated") == 0) {
            f->flood = SBMS_FAULT_FLOOD_TRUNCATED;
        } else if (cJSON_IsString(kd) && strcmp(kd->valuestring, "replay") == 0) {
            f->flood = SBMS_FAULT_FLOOD_REPLAY;
        } else {
            return fail(err, size, where, "kind", "must be garbage, truncated, replay or mixed");
        }
        break;
    }
    default:
        break;
    }
    fs->count++;
    return 0;
}

int sbms_fault_set_parse(sbms_fault_set_t *fs, const cJSON *faults, const cJSON *transport, char *err,
                         size_t size)
{
    static const char *const tkeys[] = {"state", "command", NULL};
    const cJSON *it;
    int i = 0;
    if (faults != NULL) {
        if (!cJSON_IsArray(faults)) {
            return fail(err, size, "faults", "", "must be an array");
        }
        cJSON_ArrayForEach(it, faults)
        {
            if (parse_one(fs, it, i++, err, size) != 0) {
                return -1;
            }
        }
    }
    if (transport != NULL) {
        if (!cJSON_IsObject(transport) || check_keys(transport, tkeys, "transport", err, size) != 0) {
            if (!cJSON_IsObject(transport)) {
                return fail(err, size, "transport", "", "must be an object");
            }
            return -1;
        }
        for (i = 0; i < 2; ++i) {
            const cJSON *o = cJSON_GetObjectItemCaseSensitive(transport, tkeys[i]);
            char where[32];
            if (o == NULL) {
                continue;
            }
            (void)snprintf(where, sizeof where, "transport.%s", tkeys[i]);
            if (sbms_fault_net_config_from_json(o, &fs->net[i], where, err, size) != 0) {
                return -1;
            }
            fs->have_net[i] = 1;
        }
    }
    return 0;
}

const char *sbms_fault_json_unknown_key(const cJSON *obj, const char *const keys[])
{
    const cJSON *it;
    cJSON_ArrayForEach(it, obj)
    {
        int k, ok = 0;
        for (k = 0; keys[k] != NULL; ++k) {
            ok |= strcmp(it->string, keys[k]) == 0;
        }
        if (!ok) {
            return it->string;
        }
    }
    return NULL;
}

int sbms_fault_scenario_check_keys(const cJSON *root, char *err, size_t size)
{
    static const char *const keys[] = {"name", "description", "verifies", "seed", "run", "goals", "faults",
                                       "transport", "expect", "expected", "fault", "mode", "process", "netem",
                                       "sil_args", NULL};
    const char *const unknown = sbms_fault_json_unknown_key(root, keys);
    if (unknown != NULL) {
        return fail(err, size, unknown, "", "unknown key");
    }
    return 0;
}

int sbms_fault_set_touches_plant(const sbms_fault_set_t *fs)
{
    int i;
    for (i = 0; i < fs->count; ++i) {
        if (fs->f[i].kind >= SBMS_FAULT_ACT_BIAS && fs->f[i].kind <= SBMS_FAULT_PLANT_PAYLOAD) {
            return 1;
        }
    }
    return 0;
}

int sbms_fault_set_has_sensor(const sbms_fault_set_t *fs)
{
    int i;
    for (i = 0; i < fs->count; ++i) {
        if (fs->f[i].kind <= SBMS_FAULT_SENSOR_TWIST_NOISE) {
            return 1;
        }
    }
    return 0;
}

/* ---- application -------------------------------------------------------------------- */

static int active(const sbms_fault_t *f, double t_s)
{
    return t_s >= f->t0_s && t_s < f->t1_s;
}

void sbms_fault_apply_sensor(sbms_fault_set_t *fs, sbms_state_t *m)
{
    const double t = (double)m->utime * 1e-6;
    const int n = m->n < fs->n ? m->n : fs->n;
    int i, j, changed = 0;

    fs->last_true = *m;
    fs->have_last_true = 1;
    for (i = 0; i < fs->count; ++i) {
        sbms_fault_t *f = &fs->f[i];
        if (f->kind > SBMS_FAULT_SENSOR_TWIST_NOISE || !active(f, t)) {
            continue;
        }
        switch (f->kind) {
        case SBMS_FAULT_SENSOR_NOISE:
            for (j = 0; j < n; ++j) {
                if ((f->joints >> j) & 1u) {
                    /* both draws always made: the stream does not depend on the sigmas */
                    const double zq = sbms_fault_rng_normal(fs->rng_sensor);
                    const double zd = sbms_fault_rng_normal(fs->rng_sensor);
                    m->q[j] += f->a[j] * zq;
                    m->qd[j] += f->b[j] * zd;
                }
            }
            changed = 1;
            break;
        case SBMS_FAULT_SENSOR_BIAS:
            for (j = 0; j < n; ++j) {
                if ((f->joints >> j) & 1u) {
                    m->q[j] += f->a[j];
                    m->qd[j] += f->b[j];
                }
            }
            changed = 1;
            break;
        case SBMS_FAULT_SENSOR_QUANTIZE: {
            const double step = 6.283185307179586 / f->x;
            for (j = 0; j < n; ++j) {
                if ((f->joints >> j) & 1u) {
                    m->q[j] = floor(m->q[j] / step + 0.5) * step;
                }
            }
            changed = 1;
            break;
        }
        case SBMS_FAULT_SENSOR_GLITCH:
            if (!f->done) {
                for (j = 0; j < n; ++j) {
                    if ((f->joints >> j) & 1u) {
                        m->q[j] += f->a[j];
                        m->qd[j] += f->b[j];
                    }
                }
                f->done = 1;
                changed = 1;
            }
            break;
        case SBMS_FAULT_SENSOR_STUCK:
            if (!f->frozen) {
                for (j = 0; j < n; ++j) {
                    f->frozen_q[j] = m->q[j];
                    f->frozen_qd[j] = m->qd[j];
                }
                f->frozen = 1;
            }
            for (j = 0; j < n; ++j) {
                if ((f->joints >> j) & 1u) {
                    m->q[j] = f->frozen_q[j];
                    m->qd[j] = f->frozen_qd[j];
                }
            }
            changed = 1;
            break;
        case SBMS_FAULT_SENSOR_TWIST_NOISE:
            for (j = 0; j < 3; ++j) {
                const double zv = sbms_fault_rng_normal(fs->rng_sensor);
                const double zw = sbms_fault_rng_normal(fs->rng_sensor);
                m->v_b[j] += f->x * zv;
                m->w_b[j] += f->y * zw;
            }
            changed = 1;
            break;
        default:
            break;
        }
    }
    if (changed) {
        fs->counters.states_faulted++;
    }
}

void sbms_fault_apply_actuator(sbms_fault_set_t *fs, sbms_plant_t *plant, double dt_s, const double tau_in[],
                               double tau_out[])
{
    const double t = sbms_plant_time_s(plant);
    const int n = fs->n;
    int i, j, changed = 0;

    for (j = 0; j < n; ++j) {
        tau_out[j] = tau_in[j];
    }
    for (i = 0; i < fs->count; ++i) {
        sbms_fault_t *f = &fs->f[i];
        if (f->kind < SBMS_FAULT_ACT_BIAS || f->kind > SBMS_FAULT_PLANT_PAYLOAD) {
            continue;
        }
        if (f->kind == SBMS_FAULT_PLANT_PAYLOAD) {
            /* once, at the first step at or after t0 (t1 does not detach it) */
            if (!f->done && t >= f->t0_s) {
                f->done = 1;
                if (sbms_plant_add_payload(plant, f->x, f->com, f->inertia) == SBMS_OK) {
                    fs->counters.payloads_attached++;
                } else {
                    fs->counters.payload_errors++;
                }
            }
            continue;
        }
        if (!active(f, t)) {
            continue;
        }
        changed = 1;
        for (j = 0; j < n; ++j) {
            if (((f->joints >> j) & 1u) == 0u) {
                continue;
            }
            switch (f->kind) {
            case SBMS_FAULT_ACT_BIAS:
                tau_out[j] += f->a[j];
                break;
            case SBMS_FAULT_ACT_SCALE:
                tau_out[j] *= f->a[j];
                break;
            case SBMS_FAULT_ACT_SATURATION:
                if (tau_out[j] > f->a[j]) {
                    tau_out[j] = f->a[j];
                } else if (tau_out[j] < -f->a[j]) {
                    tau_out[j] = -f->a[j];
                }
                break;
            case SBMS_FAULT_ACT_DEAD:
                tau_out[j] = 0.0;
                break;
            case SBMS_FAULT_ACT_LAG:
                /* first order, backward Euler (stable for any step): y += dt/(T+dt) (u - y) */
                if (!f->lag_init) {
                    f->lag_y[j] = tau_out[j];  /* from the torque at onset: no jump */
                }
                f->lag_y[j] += dt_s / (f->a[j] + dt_s) * (tau_out[j] - f->lag_y[j]);
                tau_out[j] = f->lag_y[j];
                break;
            default:
                break;
            }
        }
        if (f->kind == SBMS_FAULT_ACT_LAG) {
            f->lag_init = 1;
        }
    }
    if (changed) {
        fs->counters.steps_faulted++;
    }
}
