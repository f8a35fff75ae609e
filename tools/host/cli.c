/**
 * @file cli.c
 * @brief Strict number parsing for the command-line programs (see sbms_cli.h).
 */
#include "sbms_cli.h"

#include <errno.h>
#include <math.h>
#include <stdlib.h>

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
