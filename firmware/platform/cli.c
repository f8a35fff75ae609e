/**
 * @file cli.c
 * @brief Strict number parsing for the command-line programs (see sbms_cli.h).
 */
#include "sbms_cli.h"

#include <errno.h>
#include <getopt.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

/* the most options of one program */
#define CLI_MAX_OPTS 64

int sbms_cli_parse_double(const char *s, double *out)
{
    char *end;
    errno = 0;
    *out = strtod(s, &end);
    return (errno == 0 && end != s && *end == '\0' && isfinite(*out)) ? 0 : -1;
}

int sbms_cli_parse_list(const char *s, double *out, int max, int *count)
{
    int k = 0;
    const char *p = s;
    while (*p != '\0') {
        char *end;
        if (k >= max) {
            return -1;
        }
        errno = 0;
        out[k] = strtod(p, &end);
        if (errno != 0 || end == p || !isfinite(out[k])) {
            return -1;
        }
        ++k;
        if (*end == ',') {
            p = end + 1;
            if (*p == '\0') {
                return -1; /* trailing comma */
            }
        } else if (*end == '\0') {
            p = end;
        } else {
            return -1;
        }
    }
    *count = k;
    return k > 0 ? 0 : -1;
}

/* 1 if v is within the option's range */
static int in_range(const sbms_opt_t *o, double v)
{
    if (o->lo_open ? !(v > o->lo) : !(v >= o->lo)) {
        return 0;
    }
    return v <= o->hi;
}

/* "[lo, hi]" or "(lo, hi]" into buf */
static const char *range_str(const sbms_opt_t *o, char *buf, size_t len)
{
    snprintf(buf, len, "%s%g, %g]", o->lo_open ? "(" : "[", o->lo, o->hi);
    return buf;
}

/* 1 if value is one of the '|'-separated choices */
static int is_choice(const char *choices, const char *value)
{
    const size_t n = strlen(value);
    const char *c = choices;
    while (c != NULL && *c != '\0') {
        const char *bar = strchr(c, '|');
        const size_t k = bar != NULL ? (size_t)(bar - c) : strlen(c);
        if (k == n && strncmp(c, value, n) == 0) {
            return 1;
        }
        c = bar != NULL ? bar + 1 : NULL;
    }
    return 0;
}

/* checks and stores one value; 0 or -1 after the error line */
static int take_value(const char *prog, const sbms_opt_t *o, const char *v)
{
    char range[96];
    double x;
    int k, n;
    switch (o->kind) {
    case SBMS_OPT_STRING:
        *(const char **)o->dest = v;
        return 0;
    case SBMS_OPT_CHOICE:
        if (!is_choice(o->choices, v)) {
            fprintf(stderr, "%s: --%s: '%s' is not one of %s\n", prog, o->name, v, o->choices);
            return -1;
        }
        *(const char **)o->dest = v;
        return 0;
    case SBMS_OPT_NUMBER:
        if (sbms_cli_parse_double(v, &x) != 0) {
            fprintf(stderr, "%s: --%s: '%s' is not a finite number\n", prog, o->name, v);
            return -1;
        }
        if (!in_range(o, x)) {
            fprintf(stderr, "%s: --%s: '%s' outside the range %s%s%s\n", prog, o->name, v,
                    range_str(o, range, sizeof range), o->unit != NULL && o->unit[0] ? " " : "",
                    o->unit != NULL ? o->unit : "");
            return -1;
        }
        if (o->integer && x != floor(x)) {
            fprintf(stderr, "%s: --%s: '%s' is not a whole number\n", prog, o->name, v);
            return -1;
        }
        *(double *)o->dest = x;
        return 0;
    case SBMS_OPT_LIST:
        if (sbms_cli_parse_list(v, (double *)o->dest, o->list_max, &n) != 0) {
            fprintf(stderr, "%s: --%s: '%s' is not a list of 1 to %d finite numbers\n", prog, o->name, v,
                    o->list_max);
            return -1;
        }
        for (k = 0; k < n; ++k) {
            if (!in_range(o, ((double *)o->dest)[k])) {
                fprintf(stderr, "%s: --%s: '%s': value %d outside the range %s%s%s\n", prog, o->name, v,
                        k + 1, range_str(o, range, sizeof range), o->unit != NULL && o->unit[0] ? " " : "",
                        o->unit != NULL ? o->unit : "");
                return -1;
            }
        }
        if (o->count != NULL) {
            *o->count = n;
        }
        return 0;
    case SBMS_OPT_FLAG:
    default:
        *(int *)o->dest = 1;
        return 0;
    }
}

void sbms_cli_usage(FILE *f, const char *prog, const char *synopsis, const sbms_opt_t *opts, int nopts)
{
    char range[96], head[96];
    int i;
    fprintf(f, "usage: %s %s\n", prog, synopsis != NULL ? synopsis : "[options]");
    for (i = 0; i < nopts; ++i) {
        const sbms_opt_t *o = &opts[i];
        const char *arg = o->kind == SBMS_OPT_FLAG ? "" : o->kind == SBMS_OPT_LIST ? " a,b,.." : " V";
        snprintf(head, sizeof head, "--%s%s", o->name, arg);
        fprintf(f, "  %-22s %s", head, o->help != NULL ? o->help : "");
        if (o->kind == SBMS_OPT_NUMBER || o->kind == SBMS_OPT_LIST) {
            fprintf(f, " (range %s%s%s", range_str(o, range, sizeof range), o->unit != NULL && o->unit[0] ? " " : "",
                    o->unit != NULL ? o->unit : "");
            fprintf(f, "%s)", o->integer ? ", whole" : "");
        } else if (o->kind == SBMS_OPT_CHOICE) {
            fprintf(f, " (%s)", o->choices);
        }
        if (o->def != NULL) {
            fprintf(f, "; default %s", o->def);
        }
        fputc('\n', f);
    }
    fprintf(f, "  %-22s this text\n", "--help");
}

int sbms_cli_parse(const char *prog, const char *synopsis, const sbms_opt_t *opts, int nopts,
                   int argc, char **argv)
{
    struct option table[CLI_MAX_OPTS + 2];
    int i, c, index;
    if (nopts > CLI_MAX_OPTS) {
        fprintf(stderr, "%s: too many options in the table\n", prog);
        return 2;
    }
    for (i = 0; i < nopts; ++i) {
        table[i].name = opts[i].name;
        table[i].has_arg = opts[i].kind == SBMS_OPT_FLAG ? no_argument : required_argument;
        table[i].flag = NULL;
        table[i].val = 0;
    }
    table[nopts].name = "help";
    table[nopts].has_arg = no_argument;
    table[nopts].flag = NULL;
    table[nopts].val = 'h';
    memset(&table[nopts + 1], 0, sizeof table[nopts + 1]);

    opterr = 0;                                   /* our own one-line messages */
    optind = 1;
    for (;;) {
        index = -1;
        c = getopt_long(argc, argv, ":h", table, &index);
        if (c == -1) {
            break;
        }
        if (c == 'h') {
            sbms_cli_usage(stdout, prog, synopsis, opts, nopts);
            return 1;
        }
        if (c == '?') {
            fprintf(stderr, "%s: unknown option '%s' (see --help)\n", prog, argv[optind - 1]);
            return 2;
        }
        if (c == ':') {
            fprintf(stderr, "%s: '%s' needs a value (see --help)\n", prog, argv[optind - 1]);
            return 2;
        }
        if (index < 0 || index >= nopts || take_value(prog, &opts[index], optarg) != 0) {
            return 2;
        }
    }
    if (optind < argc) {
        fprintf(stderr, "%s: unexpected argument '%s' (see --help)\n", prog, argv[optind]);
        return 2;
    }
    return 0;
}
