/**
 * @file sbms_test.h
 * @brief Test helpers for files, paths, strings and untouched outputs, shared by the
 *        CMocka tests of the host code (the loader, sbms-eval). The core's tests use
 *        fixtures.h for models, random states and the tolerance check.
 *
 * Tests run from the repository root (make test does this); set SBMS_ROOT to run a test
 * program from elsewhere.
 */
#ifndef SBMS_TEST_H
#define SBMS_TEST_H

#include <stddef.h>

/** Returns 1 if the size bytes at p are all 0xFF (untouched since fx_junk), else 0. */
int sbms_test_is_junk(const void *p, size_t size);

/**
 * Writes "<root>/<rel>" into buf and returns buf, root being $SBMS_ROOT or "." (the
 * repository root when run by make). Fails the test if it does not fit.
 */
const char *sbms_test_path(char *buf, size_t size, const char *rel);

/** Returns 1 if haystack contains needle, else 0 (a NULL argument gives 0). */
int sbms_test_contains(const char *haystack, const char *needle);

#endif /* SBMS_TEST_H */
