/**
 * @file sbms_cli.h
 * @brief Host-only helpers for the command-line programs: strict number parsing, and one
 *        table of options per program parsed with getopt_long.
 *
 * A program describes each option once (name, kind, destination, range, unit, default,
 * help); sbms_cli_parse() builds the getopt_long table from it, checks every value
 * (finite, in range, an integer where asked, one of the choices), and --help prints the
 * table. A bad option or value is one line "PROG: --opt: 'value' REASON" on stderr.
 *
 * Platform layer (firmware/platform/README.md): libc (strtod) and getopt_long, for the
 * start-up of every node and host program. Cost: O(options x arguments) once at start-up;
 * no allocation. Errors: a rejected value returns -1 (the number parsers) or the exit
 * status the program should end with (sbms_cli_parse: 2 after one line on stderr, 1
 * after --help).
 */
#ifndef SBMS_CLI_H
#define SBMS_CLI_H

/**
 * Parses a whole string as one finite number.
 * @return 0 and *out set; -1 if s is empty, has trailing characters, overflows or is not
 *         finite (then *out is unspecified).
 */
int sbms_cli_parse_double(const char *s, double *out);

/**
 * Parses a comma-separated list of 1..max finite numbers ("0.3,0.2,0.1").
 * @return 0 with out[0..*count) set; -1 for an empty list, an empty element, more than max
 *         numbers or any element sbms_cli_parse_double would reject.
 */
int sbms_cli_parse_list(const char *s, double *out, int max, int *count);

#include <stdio.h>

/** Kinds of option. */
typedef enum {
    SBMS_OPT_FLAG = 0,     /**< no value; *(int *)dest = 1 */
    SBMS_OPT_STRING = 1,   /**< *(const char **)dest = the value */
    SBMS_OPT_NUMBER = 2,   /**< *(double *)dest, finite, in [lo, hi] (integer if asked) */
    SBMS_OPT_LIST = 3,     /**< comma list into (double *)dest, up to list_max, each in [lo, hi]; *count set */
    SBMS_OPT_CHOICE = 4    /**< *(const char **)dest, one of the '|'-separated choices */
} sbms_opt_kind_t;

/** One option of a program. */
typedef struct {
    const char *name;      /**< long name without "--" */
    sbms_opt_kind_t kind;  /**< what it takes */
    void *dest;            /**< where the value goes (see the kinds) */
    double lo, hi;         /**< NUMBER/LIST: the closed range */
    int lo_open;           /**< 1: lo itself is excluded (a value must be > lo) */
    int integer;           /**< NUMBER: 1 if the value must be a whole number */
    int list_max;          /**< LIST: most values */
    int *count;            /**< LIST: how many were given (0 until then) */
    const char *choices;   /**< CHOICE: "a|b|c" */
    const char *unit;      /**< for --help ("s", "Hz", "rad"; NULL or "" if none) */
    const char *def;       /**< default for --help (NULL: none / required) */
    const char *help;      /**< one line for --help */
} sbms_opt_t;

/**
 * Parses argv with getopt_long against the table (plus --help/-h).
 * @return 0 on success; 1 if --help was printed on stdout (exit 0); 2 after one line on
 *         stderr for an unknown option, a missing value or a bad value (exit 2).
 *         Positional arguments are an error.
 */
int sbms_cli_parse(const char *prog, const char *synopsis, const sbms_opt_t *opts, int nopts,
                   int argc, char **argv);

/** Prints the synopsis and every option with its value kind, unit, range and default. */
void sbms_cli_usage(FILE *f, const char *prog, const char *synopsis, const sbms_opt_t *opts, int nopts);

#endif /* SBMS_CLI_H */
