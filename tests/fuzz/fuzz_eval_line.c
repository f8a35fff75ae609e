/**
 * @file fuzz_eval_line.c
 * @brief libFuzzer target: bytes -> sbms-eval's line handler (sbms_eval_line) with the
 *        model models/table1.json.
 *
 * The input is one line's bytes (as sbms-eval's reader gives them: no line end). The
 * handler's answer must be exactly one line (no line end, no other control byte), valid
 * JSON (cJSON parses all of it), with no bare NaN or Infinity (every number finite, and
 * no nan/inf token outside a string); an answer that is not an error has every output
 * of docs/design.md#5-sbms-eval-the-core-as-a-command with its size; the return value
 * says which kind it is.
 */
#include <cjson/cJSON.h>
#include <math.h>
#include <stdint.h>
#include <string.h>

#include "fuzz_support.h"
#include "sbms_eval_line.h"

static sbms_model_t g_model;
static sbms_eval_t g_ev;

int LLVMFuzzerInitialize(int *argc, char ***argv);
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerInitialize(int *argc, char ***argv)
{
    (void)argc;
    (void)argv;
    fuzz_load_model("table1.json", &g_model);
    if (sbms_eval_init(&g_ev, &g_model) != 0) {
        abort();
    }
    return 0;
}

/* every number in the tree is finite */
static int all_finite(const cJSON *it)
{
    for (; it != NULL; it = it->next) {
        if (cJSON_IsNumber(it) && !isfinite(it->valuedouble)) {
            return 0;
        }
        if (it->child != NULL && !all_finite(it->child)) {
            return 0;
        }
    }
    return 1;
}

/* no letter token outside strings other than true/false/null */
static int no_bare_words(const char *s)
{
    int in_str = 0;
    for (; *s != '\0'; s++) {
        if (in_str) {
            if (*s == '\\' && s[1] != '\0') {
                s++;
            } else if (*s == '"') {
                in_str = 0;
            }
        } else if (*s == '"') {
            in_str = 1;
        } else if (*s == 'n' || *s == 'N' || *s == 'i' || *s == 'I') {
            if (strncmp(s, "null", 4) != 0) {
                return 0;
            }
            s += 3;
        }
    }
    return 1;
}

/* obj[key] is rows x cols numbers (rows 0: a vector of cols) */
static int has_block(const cJSON *obj, const char *key, int rows, int cols)
{
    const cJSON *v = cJSON_GetObjectItemCaseSensitive(obj, key);
    const cJSON *row;
    if (!cJSON_IsArray(v)) {
        return 0;
    }
    if (rows == 0) {
        return cJSON_GetArraySize(v) == cols;
    }
    if (cJSON_GetArraySize(v) != rows) {
        return 0;
    }
    cJSON_ArrayForEach(row, v)
    {
        if (!cJSON_IsArray(row) || cJSON_GetArraySize(row) != cols) {
            return 0;
        }
    }
    return 1;
}

/* Verifies: SBMS-QA-004, SBMS-IF-002 */
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    const int n = g_model.n;
    char *line = malloc(size + 1);
    cJSON *root;
    const char *end = NULL;
    size_t k;
    int rc;

    if (line == NULL) {
        return 0;
    }
    memcpy(line, data, size);
    line[size] = '\0';
    rc = sbms_eval_line(&g_ev, line, size);
    free(line);
    FUZZ_CHECK(rc == 0 || rc == 1, "rc %d", rc);
    FUZZ_CHECK(strlen(g_ev.s) == g_ev.len, "answer length %zu, text %zu", g_ev.len, strlen(g_ev.s));
    for (k = 0; k < g_ev.len; ++k) {
        FUZZ_CHECK((unsigned char)g_ev.s[k] >= 0x20, "control byte 0x%02x at %zu in the answer",
                   (unsigned)(unsigned char)g_ev.s[k], k);
    }
    FUZZ_CHECK(no_bare_words(g_ev.s), "a bare word in %s", g_ev.s);
    root = cJSON_ParseWithOpts(g_ev.s, &end, 1);
    FUZZ_CHECK(root != NULL, "not JSON at %td: %s", end != NULL ? end - g_ev.s : -1, g_ev.s);
    FUZZ_CHECK(cJSON_IsObject(root), "not an object: %s", g_ev.s);
    FUZZ_CHECK(all_finite(root->child), "a non-finite number: %s", g_ev.s);
    if (rc == 1) {
        const cJSON *e = cJSON_GetObjectItemCaseSensitive(root, "error");
        FUZZ_CHECK(cJSON_IsString(e) && e->valuestring[0] != '\0'
                       && cJSON_GetArraySize(root) == 1,
                   "an error answer is not {\"error\":\"...\"}: %s", g_ev.s);
    } else {
        FUZZ_CHECK(has_block(root, "Hstar", n, n) && has_block(root, "cstar", 0, n)
                       && has_block(root, "Hb", 3, 3) && has_block(root, "Hbq", 3, n)
                       && has_block(root, "JTb", 3, n) && has_block(root, "r0g", 0, 3)
                       && has_block(root, "base_twist", 0, 6) && has_block(root, "J", 6, n)
                       && has_block(root, "Jstar", 6, n) && has_block(root, "ee", 0, 3)
                       && has_block(root, "radii", 0, 3) && has_block(root, "radii_fixed", 0, 3)
                       && (cJSON_GetArraySize(root) == 12
                           || (cJSON_GetArraySize(root) == 16 && has_block(root, "ee_I", 0, 3)
                               && has_block(root, "quat_I_ee", 0, 4) && has_block(root, "Jstar_I", 6, n)
                               && has_block(root, "Jstar_dot_qd", 0, 6))),
                   "a result without every output: %s", g_ev.s);
    }
    cJSON_Delete(root);
    return 0;
}
