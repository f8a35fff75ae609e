/**
 * @file sbms_eval_line.h
 * @brief The per-line handler of sbms-eval
 *        (docs/design.md#5-sbms-eval-the-core-as-a-command): one JSON request line
 *        in, one JSON answer line out. sbms_eval.c reads the lines and writes the answers;
 *        the fuzz target tests/fuzz/fuzz_eval_line.c calls the handler directly.
 *
 * Host only: uses the heap (cJSON, the answer text) and installs cJSON allocation hooks
 * that tell an out-of-memory parse from a syntax error.
 */
#ifndef SBMS_EVAL_LINE_H
#define SBMS_EVAL_LINE_H

#include <stddef.h>

#include "sbms/model.h"

/** Room for one error message of a line (bytes). */
#define SBMS_EVAL_ERR_MAX 256

/** An evaluator: the model, the result workspace and the answer text of the last line. */
typedef struct {
    const sbms_model_t *model;  /**< prepared model (not owned) */
    void *res;                  /**< result workspace (heap, owned) */
    char *s;                    /**< answer text of the last line, NUL-terminated, no line end */
    size_t len;                 /**< its length (bytes) */
    size_t cap;                 /**< size of s (bytes) */
    int oom;                    /**< 1 once an allocation of the answer failed */
} sbms_eval_t;

/**
 * Makes an evaluator for a prepared model and installs the cJSON hooks.
 * @return 0; -1 if out of memory (then nothing is held).
 */
int sbms_eval_init(sbms_eval_t *ev, const sbms_model_t *model);

/** Frees what sbms_eval_init allocated (safe to call twice). */
void sbms_eval_free(sbms_eval_t *ev);

/**
 * Answers one input line (len bytes at line, which must be NUL-terminated at line[len];
 * no line end): the result object, or {"error":"..."} for a line that cannot be evaluated
 * (invalid JSON, NUL byte or \u0000 escape, unknown or duplicate key, wrong size,
 * non-finite input, a core failure, a non-finite result). The answer is ev->s (one line, no line end, valid JSON).
 * @return 0 if evaluated; 1 if the answer is an error line; -1 if out of memory (ev->s
 *         is then not an answer).
 */
int sbms_eval_line(sbms_eval_t *ev, const char *line, size_t len);

/**
 * Writes {"error":"msg"} as the answer (msg escaped: every byte outside printable ASCII
 * as \u00XX).
 * @return 1; -1 if out of memory.
 */
int sbms_eval_error(sbms_eval_t *ev, const char *msg);

#endif /* SBMS_EVAL_LINE_H */
