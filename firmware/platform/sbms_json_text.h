/**
 * @file sbms_json_text.h
 * @brief Host-only check of JSON text before cJSON parses it.
 *
 * Platform layer (firmware/platform/README.md): no library, no allocation. Cost: one pass
 * over the text, O(length). Errors: none (text and pos must not be NULL).
 */
#ifndef SBMS_JSON_TEXT_H
#define SBMS_JSON_TEXT_H

#include <stddef.h>

/**
 * Finds a \u0000 escape inside a JSON string of text (NUL-terminated). cJSON ends a
 * string there, so a key "mass\u0000x" would be read as "mass", a key the reader knows,
 * and the rest of a string would be lost: readers that refuse what they do not
 * understand refuse such a text (sbms_model_json.h, sbms_eval_line.h).
 *
 * @param[in]  text  the JSON text
 * @param[out] pos   the offset of the escape's backslash, when found
 * @return 1 if found, else 0 (an escaped backslash, "\\u0000", is text, not an escape)
 */
int sbms_json_nul_escape(const char *text, size_t *pos);

#endif /* SBMS_JSON_TEXT_H */
