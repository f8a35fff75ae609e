/**
 * @file sbms_model_json.h
 * @brief Host-only loader of a model description (models/<name>.json,
 *        docs/design.md#3-model-files)
 *        into an sbms_model_t, with messages that name the faulty field.
 *
 * Format:
 *   { "name": "table1",
 *     "base":  { "mass": kg, "inertia": [[3x3]] kg m^2, "b": [3] m },
 *     "links": [ { "mass": kg, "inertia": [[3x3]], "axis": [3], "a": [3] m, "b": [3] m,
 *                  "limits": { "q": [min, max] rad, "qd": rad/s, "tau": N m } }, ... ] }
 *
 * Body 0 is the base; links[j] is body j+1 and carries joint j (its axis and limits).
 * "limits" is optional (joint_limited = 0 without it); inside it each of "q", "qd", "tau"
 * is optional and an omitted one means unbounded (the largest finite sbms_real). A
 * top-level "description" string is free text, ignored. Any key not named here is
 * refused, as the reference loader (tools/sbms_tools/model.py) refuses it:
 * "<path>.<key>: unknown key (known: ...)", and "parent", "joint", "ee" (keys of a tree
 * format) "<path>.<key>: unknown key (kinematic trees are not supported yet: ...)"; the key
 * is shown as printable ASCII, at most 32 bytes and "...", the empty key as "".
 *
 * The loader checks presence, types, sizes and finiteness itself, then passes the model to
 * sbms_model_prepare(), which checks the physics (positive masses, symmetric positive
 * definite inertias obeying the triangle inequality, non-zero axes, ordered limits) and
 * normalizes the axes. Every message has the form "<field path>: <reason>", with paths
 * "name", "base.mass", "base.inertia", "base.b", "links", "links[j].mass",
 * "links[j].inertia", "links[j].axis", "links[j].a", "links[j].b", "links[j].limits.q",
 * "links[j].limits.qd", "links[j].limits.tau" (j 0-based), and reasons that contain one of
 * the words: missing, size, finite, positive, symmetric, definite, triangle, zero,
 * too many, empty, order, parse, range (a magnitude outside the bounds of
 * models/README.md, "Bounds", checked before any arithmetic so nothing overflows). A JSON syntax error reads
 * "parse error at line L, column C: ..." (also a \u0000 escape in a string, which the
 * parser would cut the string at: a key "mass\u0000x" read as "mass"). A member of the wrong JSON type or given twice
 * is named by its path, also "base", "links[j]" and "links[j].limits", with a reason
 * containing object, array, string or duplicate.
 *
 * Not for the target: uses the heap (cJSON) and stdio.
 *
 * Platform layer (firmware/platform/README.md): libc and cJSON, for the nodes' start-up.
 * Cost: one parse of the text (cJSON's tree on the heap, freed before the return), O(size
 * of the text); never called from a loop. Errors: -1 with the message in err (above);
 * the model is then not to be used.
 */
#ifndef SBMS_MODEL_JSON_H
#define SBMS_MODEL_JSON_H

#include <stddef.h>

#include "sbms/model.h"

/**
 * Parses model JSON text, validates it and prepares the model.
 *
 * @param[in]  text     NUL-terminated JSON text
 * @param[out] model    the prepared model; written only on success
 * @param[out] err      message buffer ("<field path>: <reason>"), always NUL-terminated
 *                      when err_len > 0; may be NULL
 * @param[in]  err_len  size of err in bytes (messages are truncated to fit)
 * @return 0 on success; -1 if the text is not valid JSON or not a valid model (then
 *         *model is unchanged and err says why).
 */
int sbms_model_json_parse(const char *text, sbms_model_t *model, char *err, size_t err_len);

/**
 * Parses len bytes of model JSON text (not necessarily NUL-terminated; a NUL byte among
 * them is a parse error) as with sbms_model_json_parse(). For text from a buffer, e.g. a
 * message or a fuzzer's input.
 *
 * @return 0 on success; -1 if the text is not a valid model (err says why; "-: out of
 *         memory" if the copy could not be made); *model is then unchanged.
 */
int sbms_model_json_parse_buf(const char *text, size_t len, sbms_model_t *model, char *err,
                              size_t err_len);

/**
 * Reads the file at path and parses it as with sbms_model_json_parse().
 *
 * @return 0 on success; -1 if the file cannot be read (err is "cannot read: <system's
 *         reason>"; the caller names the file) or its content is not a valid model
 *         (*model is then unchanged).
 */
int sbms_model_json_load(const char *path, sbms_model_t *model, char *err, size_t err_len);

#endif /* SBMS_MODEL_JSON_H */
