/**
 * @file json_text.c
 * @brief Host-only check of JSON text before cJSON parses it (see sbms_json_text.h).
 */
#include "sbms_json_text.h"

#include <string.h>

int sbms_json_nul_escape(const char *text, size_t *pos)
{
    size_t i;
    int in_string = 0;
    for (i = 0; text[i] != '\0'; i++) {
        if (!in_string) {
            in_string = text[i] == '"';
        } else if (text[i] == '"') {
            in_string = 0;
        } else if (text[i] == '\\') {
            if (strncmp(text + i + 1, "u0000", 5) == 0) {
                *pos = i;
                return 1;
            }
            if (text[i + 1] != '\0') {
                i++; /* the escaped character, e.g. \" or \\ */
            }
        }
    }
    return 0;
}
