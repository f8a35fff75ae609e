/**
 * @file file.c
 * @brief Whole-file reading for the host programs and tests (see sbms_file.h).
 */
#include "sbms_file.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>

char *sbms_file_read(const char *path, size_t *len)
{
    FILE *f = fopen(path, "rb");
    char *buf = NULL;
    size_t n = 0, cap = 0;
    int saved;
    if (f == NULL) {
        return NULL;
    }
    /* grow geometrically; no size limit beyond memory */
    for (;;) {
        size_t got;
        if (cap - n < 4096) {
            char *grown;
            cap = (cap == 0) ? 65536 : 2 * cap;
            grown = realloc(buf, cap + 1);
            if (grown == NULL) {
                free(buf);
                fclose(f);
                errno = ENOMEM;
                return NULL;
            }
            buf = grown;
        }
        got = fread(buf + n, 1, cap - n, f);
        n += got;
        if (got == 0) {
            break;
        }
    }
    if (ferror(f)) {
        saved = errno;
        free(buf);
        fclose(f);
        errno = saved;
        return NULL;
    }
    fclose(f);
    buf[n] = '\0';
    if (len != NULL) {
        *len = n;
    }
    return buf;
}
