/**
 * @file sbms_eval.c
 * @brief sbms-eval: the firmware core as a line-oriented command
 *        (docs/design.md#5-sbms-eval-the-core-as-a-command).
 *
 * For each line of standard input, a JSON object {"q":[n], "qd":[n], "base_twist":[6]}
 * ("qd" and "base_twist" optional), one JSON line on standard output: the core's H*_q, c*,
 * momentum matrices, base twist, Jacobians, end-effector point and ellipsoid radii, or
 * {"error":"..."} for a line that cannot be evaluated. Numbers are printed with 17
 * significant digits, so every double survives the round trip exactly.
 *
 * Exit status: 0 if every line was evaluated, 1 if any line failed, 2 for bad arguments,
 * a bad model or an I/O error (message on standard error).
 */
#include <stdio.h>
#include <string.h>

#include "sbms/model.h"
#include "sbms_eval_line.h"
#include "sbms_model_json.h"

#define PROG "sbms-eval"

/* exit statuses */
enum { EXIT_ALL_OK = 0, EXIT_LINE_FAILED = 1, EXIT_USAGE = 2 };

/* room for one error message */
#define ERR_MAX SBMS_EVAL_ERR_MAX

/* The longest input line read (bytes, without the line end): a longer line is answered
 * with an error line and skipped up to its end, so memory stays bounded whatever comes in.
 * A full request for 12 joints with 17-digit numbers is about 1 KiB. */
#define LINE_MAX_BYTES 65536
#define LINE_MAX_STR "65536"

static void usage(FILE *out)
{
    fprintf(out,
            "usage: " PROG " --model FILE\n"
            "\n"
            "Evaluates the sbms firmware core for the model in FILE (models/NAME.json) on every\n"
            "line of standard input and writes one JSON line per input line to standard\n"
            "output, flushed at once, so it can be driven line by line.\n"
            "\n"
            "input line:  {\"q\":[n], \"qd\":[n], \"base_twist\":[6]}\n"
            "             q in rad; qd in rad/s, optional (default 0); base_twist optional:\n"
            "             [v0 (m/s); w0 (rad/s)] of the base CoM in the base frame. Without\n"
            "             it the base moves with zero total momentum.\n"
            "output line: {\"Hstar\":[[n x n]], \"cstar\":[n], \"Hb\":[[3 x 3]],\n"
            "              \"Hbq\":[[3 x n]], \"JTb\":[[3 x n]], \"r0g\":[3],\n"
            "              \"base_twist\":[6], \"J\":[[6 x n]], \"Jstar\":[[6 x n]],\n"
            "              \"ee\":[3], \"radii\":[3], \"radii_fixed\":[3]}\n"
            "             base_twist: the given one, else the one zero momentum implies;\n"
            "             radii: translational dynamic-manipulability ellipsoid (eq. 7)\n"
            "             with Jstar, ascending; radii_fixed: the same with J (base held).\n"
            "             Numbers have 17 significant digits.\n"
            "error line:  {\"error\":\"...\"} for a line that is not such an object (invalid\n"
            "             JSON, a missing q, a wrong size, a non-number or non-finite entry,\n"
            "             an unknown key), that the core rejects, or whose result is not\n"
            "             finite. An empty line is an error line too, so output line k\n"
            "             always answers input line k. Processing goes on after an error.\n"
            "             A line longer than " LINE_MAX_STR " bytes (without its end) gets\n"
            "             {\"error\":\"line longer than " LINE_MAX_STR " bytes\"} and is skipped\n"
            "             to its end; running out of memory on a line gets\n"
            "             {\"error\":\"out of memory\"}. The model FILE must be a regular file\n"
            "             of at most 1048576 bytes.\n"
            "\n"
            "options:\n"
            "  --model FILE, --model=FILE  the model to evaluate (required)\n"
            "  -h, --help                  this text\n"
            "\n"
            "exit status: 0 all lines evaluated; 1 some line failed; 2 bad arguments, a bad\n"
            "model or an I/O error (message on standard error).\n");
}

/* ---- main ----------------------------------------------------------------------------- */

/*
 * Reads one line of f into line[LINE_MAX_BYTES + 2] (line end LF or CR LF removed,
 * NUL-terminated). Returns 1 with *len set, 2 for a line longer than LINE_MAX_BYTES
 * (consumed up to and including its end), 0 at the end of input with nothing read, -1 on
 * a read error. A last line without an end counts as a line.
 */
static int read_line(FILE *f, char line[LINE_MAX_BYTES + 2], size_t *len)
{
    size_t n = 0;
    int c, too_long = 0, any = 0;
    while ((c = getc(f)) != EOF) {
        any = 1;
        if (c == '\n') {
            break;
        }
        /* one byte beyond the limit: room for the CR of a CR LF end */
        if (n < LINE_MAX_BYTES + 1) {
            line[n++] = (char)c;
        } else {
            too_long = 1;
        }
    }
    if (ferror(f)) {
        return -1;
    }
    if (!any) {
        return 0;
    }
    if (!too_long && n > 0 && line[n - 1] == '\r') {
        n--;
    }
    if (n > LINE_MAX_BYTES) {
        too_long = 1;
    }
    line[too_long ? 0 : n] = '\0';
    *len = too_long ? 0 : n;
    return too_long ? 2 : 1;
}

int main(int argc, char **argv)
{
    const char *model_path = NULL;
    sbms_model_t model;
    char err[ERR_MAX];
    sbms_eval_t ev;
    static char line[LINE_MAX_BYTES + 2];
    size_t len = 0;
    int got, i, rc, any_failed = 0;

    for (i = 1; i < argc; i++) {
        if (strcmp(argv[i], "-h") == 0 || strcmp(argv[i], "--help") == 0) {
            usage(stdout);
            return EXIT_ALL_OK;
        } else if (strcmp(argv[i], "--model") == 0 && i + 1 < argc) {
            model_path = argv[++i];
        } else if (strncmp(argv[i], "--model=", 8) == 0 && argv[i][8] != '\0') {
            model_path = argv[i] + 8;
        } else {
            fprintf(stderr, PROG ": %s: %s\n", argv[i],
                    strcmp(argv[i], "--model") == 0 ? "needs a FILE" : "unknown argument");
            usage(stderr);
            return EXIT_USAGE;
        }
    }
    if (model_path == NULL) {
        fprintf(stderr, PROG ": --model FILE is required\n");
        usage(stderr);
        return EXIT_USAGE;
    }
    if (sbms_model_json_load(model_path, &model, err, sizeof err) != 0) {
        fprintf(stderr, PROG ": %s: %s\n", model_path, err);
        return EXIT_USAGE;
    }
    if (sbms_eval_init(&ev, &model) != 0) {
        fprintf(stderr, PROG ": out of memory\n");
        return EXIT_USAGE;
    }

    while ((got = read_line(stdin, line, &len)) > 0) {
        if (got == 2) {
            rc = sbms_eval_error(&ev, "line longer than " LINE_MAX_STR " bytes");
        } else {
            rc = sbms_eval_line(&ev, line, len);
        }
        if (rc < 0) {
            fprintf(stderr, PROG ": out of memory\n");
            return EXIT_USAGE;
        }
        if (rc != 0) {
            any_failed = 1;
        }
        fputs(ev.s, stdout);
        fputc('\n', stdout);
        if (fflush(stdout) != 0) {
            perror(PROG ": write");
            return EXIT_USAGE;
        }
    }
    if (got < 0) {
        perror(PROG ": read");
        return EXIT_USAGE;
    }
    sbms_eval_free(&ev);
    return any_failed ? EXIT_LINE_FAILED : EXIT_ALL_OK;
}
