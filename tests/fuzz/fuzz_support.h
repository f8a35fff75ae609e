/**
 * @file fuzz_support.h
 * @brief Shared pieces of the libFuzzer targets in tests/fuzz/: a reader that takes
 *        typed values from the fuzzer's bytes (zeros once they run out), the invariant
 *        check that aborts (so libFuzzer reports the input), and the model loader.
 *
 * Host only (stdio, abort). Header-only: every target is one .c file plus this.
 */
#ifndef SBMS_FUZZ_SUPPORT_H
#define SBMS_FUZZ_SUPPORT_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "sbms/model.h"
#include "sbms_model_json.h"

/* A violated invariant: say which, where, and abort so that libFuzzer keeps the input. */
#define FUZZ_CHECK(cond, ...)                                                              \
    do {                                                                                   \
        if (!(cond)) {                                                                     \
            fprintf(stderr, "%s:%d: invariant violated: %s: ", __FILE__, __LINE__, #cond); \
            fprintf(stderr, __VA_ARGS__);                                                  \
            fputc('\n', stderr);                                                           \
            abort();                                                                       \
        }                                                                                  \
    } while (0)

/** The fuzzer's bytes, consumed front to back. */
typedef struct {
    const uint8_t *p;
    size_t left;
} fuzz_reader_t;

static inline void fuzz_reader_init(fuzz_reader_t *r, const uint8_t *data, size_t size)
{
    r->p = data;
    r->left = size;
}

static inline int fuzz_more(const fuzz_reader_t *r)
{
    return r->left > 0;
}

static inline uint8_t fuzz_u8(fuzz_reader_t *r)
{
    uint8_t v = 0;
    if (r->left > 0) {
        v = *r->p++;
        r->left--;
    }
    return v;
}

static inline uint16_t fuzz_u16(fuzz_reader_t *r)
{
    uint16_t lo = fuzz_u8(r);
    return (uint16_t)(lo | (uint16_t)(fuzz_u8(r) << 8));
}

static inline int8_t fuzz_i8(fuzz_reader_t *r)
{
    return (int8_t)fuzz_u8(r);
}

static inline int16_t fuzz_i16(fuzz_reader_t *r)
{
    return (int16_t)fuzz_u16(r);
}

/* Up to max bytes as a view into the input (fewer if it runs out); *len is how many. */
static inline const uint8_t *fuzz_bytes(fuzz_reader_t *r, size_t max, size_t *len)
{
    const uint8_t *p = r->p;
    *len = max < r->left ? max : r->left;
    r->p += *len;
    r->left -= *len;
    return p;
}

/* Loads models/<name> from the repository root (or $SBMS_MODELS_DIR); aborts on failure,
 * since a target without its model tests nothing. */
static inline void fuzz_load_model(const char *name, sbms_model_t *model)
{
    char path[512], err[256];
    const char *dir = getenv("SBMS_MODELS_DIR");
    snprintf(path, sizeof path, "%s/%s", dir != NULL ? dir : "models", name);
    if (sbms_model_json_load(path, model, err, sizeof err) != 0) {
        fprintf(stderr, "fuzz: %s: %s (run from the repository root or set SBMS_MODELS_DIR)\n",
                path, err);
        abort();
    }
}

#endif /* SBMS_FUZZ_SUPPORT_H */
