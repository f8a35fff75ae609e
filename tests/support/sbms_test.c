/**
 * @file sbms_test.c
 * @brief Test helpers for files, paths, strings and untouched outputs (see sbms_test.h).
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "sbms_test.h"

int sbms_test_is_junk(const void *p, size_t size)
{
    const unsigned char *b = p;
    size_t i;
    for (i = 0; i < size; i++) {
        if (b[i] != 0xFF) {
            return 0;
        }
    }
    return 1;
}

const char *sbms_test_path(char *buf, size_t size, const char *rel)
{
    const char *root = getenv("SBMS_ROOT");
    int k = snprintf(buf, size, "%s/%s", root != NULL && root[0] != '\0' ? root : ".", rel);
    if (k < 0 || (size_t)k >= size) {
        fail_msg("path too long: %s", rel);
    }
    return buf;
}

int sbms_test_contains(const char *haystack, const char *needle)
{
    return haystack != NULL && needle != NULL && strstr(haystack, needle) != NULL;
}
