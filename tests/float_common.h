/*
 * float_common.h - helpers shared by the float-vs-double tests (test_float.c,
 * test_float_task.c): reading the double reference files that float-ref and
 * float-task-ref write, and the norm-wise error statistics. Include after <cmocka.h>.
 */
#ifndef SBMS_TESTS_FLOAT_COMMON_H
#define SBMS_TESTS_FLOAT_COMMON_H

#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "sbms/config.h"

/* the reference file: $ENV_VAR if set and not empty, else the build's default */
static inline const char *float_ref_path(const char *env_var, const char *default_path)
{
    const char *p = getenv(env_var);
    return (p != NULL && p[0] != '\0') ? p : default_path;
}

/* n doubles from the reference file (a short read fails the test) */
static inline void float_read_vec(FILE *f, double *x, int n)
{
    int i;
    for (i = 0; i < n; ++i) {
        assert_int_equal(fscanf(f, "%lf", &x[i]), 1);
    }
}

/* norm-wise relative error |got - ref| / |ref| (absolute when ref = 0) */
static inline double float_rel_err(const double *ref, const sbms_real *got, int n)
{
    double num = 0.0, den = 0.0;
    int i;
    for (i = 0; i < n; ++i) {
        const double d = (double)got[i] - ref[i];
        num += d * d;
        den += ref[i] * ref[i];
    }
    return den > 0.0 ? sqrt(num / den) : sqrt(num);
}

/* qsort order of doubles */
static inline int float_cmp_double(const void *a, const void *b)
{
    const double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

/* the q-quantile of sorted values (nearest rank) */
static inline double float_quantile(const double *sorted, int count, double q)
{
    int i = (int)ceil(q * count) - 1;
    return sorted[i < 0 ? 0 : (i >= count ? count - 1 : i)];
}

#endif /* SBMS_TESTS_FLOAT_COMMON_H */
