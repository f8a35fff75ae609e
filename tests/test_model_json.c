/**
 * @file test_model_json.c
 * @brief The model loader: every bad model is rejected with a message that names the
 *        field and the defect, every good model loads, and table1 holds the paper's values.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <cjson/cJSON.h>
#include <dirent.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "sbms/dyn.h"
#include "sbms/kin.h"
#include "sbms_model_json.h"
#include "support/fixtures.h"
#include "sbms_file.h"
#include "support/sbms_test.h"

#define ERR_LEN 256

/* A valid two-link model that the inline cases below break one field at a time. */
static const char GOOD_MODEL[] =
    "{\"name\":\"two\","
    " \"base\":{\"mass\":50,\"inertia\":[[5,0,0],[0,5,0],[0,0,5]],\"b\":[0,0,0.5]},"
    " \"links\":["
    "  {\"mass\":5,\"inertia\":[[1,0,0],[0,1,0],[0,0,0.1]],\"axis\":[0,0,1],"
    "   \"a\":[0,0,0.5],\"b\":[0,0,0.5],\"limits\":{\"q\":[-3,3],\"qd\":1,\"tau\":10}},"
    "  {\"mass\":5,\"inertia\":[[1,0,0],[0,1,0],[0,0,0.1]],\"axis\":[0,2,0],"
    "   \"a\":[0,0,0.5],\"b\":[0,0,0.5]}]}";

/* Loads models/<name>.json; fails the test with the loader's message. */
static void load_model(const char *name, sbms_model_t *model)
{
    char rel[128], path[512], err[ERR_LEN];
    snprintf(rel, sizeof rel, "models/%s.json", name);
    if (sbms_model_json_load(sbms_test_path(path, sizeof path, rel), model, err, sizeof err) != 0) {
        fail_msg("cannot load %s: %s", path, err);
    }
}

/* Asserts x[i] == expected[i] for i < n: values read from the file, so exactly. */
static void assert_exactly(const sbms_real *x, const double *expected, int n, const char *what)
{
    int i;
    for (i = 0; i < n; i++) {
        if (!((double)x[i] == expected[i])) {
            fail_msg("%s[%d] = %.17g, expected %.17g", what, i, (double)x[i], expected[i]);
        }
    }
}

/* Asserts |x - 1| <= 4 eps for the length of a unit 3-vector. */
static void assert_unit(const sbms_real k[3], const char *what)
{
    double norm = sqrt((double)(k[0] * k[0] + k[1] * k[1] + k[2] * k[2]));
    if (!(fabs(norm - 1.0) <= 4 * SBMS_EPS)) {
        fail_msg("%s has length %.17g, expected 1", what, norm);
    }
}

/* Returns the object at where ("", "base", "links[1]", "links[0].limits") in root. */
static cJSON *resolve(cJSON *root, const char *where)
{
    char buf[64];
    char *part, *save = NULL;
    cJSON *node = root;
    snprintf(buf, sizeof buf, "%s", where);
    for (part = strtok_r(buf, ".", &save); part != NULL; part = strtok_r(NULL, ".", &save)) {
        char *br = strchr(part, '[');
        int index = -1;
        if (br != NULL) {
            index = atoi(br + 1);
            *br = '\0';
        }
        node = cJSON_GetObjectItemCaseSensitive(node, part);
        if (node != NULL && index >= 0) {
            node = cJSON_GetArrayItem(node, index);
        }
        assert_non_null(node);
    }
    return node;
}

/* GOOD_MODEL with key of the object at where set to value_json (NULL: key removed). */
static char *mutate(const char *where, const char *key, const char *value_json)
{
    cJSON *root = cJSON_Parse(GOOD_MODEL);
    cJSON *obj;
    char *text;
    assert_non_null(root);
    obj = resolve(root, where);
    cJSON_DeleteItemFromObjectCaseSensitive(obj, key);
    if (value_json != NULL) {
        cJSON *value = cJSON_Parse(value_json);
        assert_non_null(value);
        cJSON_AddItemToObject(obj, key, value);
    }
    text = cJSON_PrintUnformatted(root);
    cJSON_Delete(root);
    assert_non_null(text);
    return text;
}

/*
 * Checks that text is rejected, the message contains path (unless "-") and keyword, and
 * the model was not written. Returns 1 if all holds, else prints why and returns 0.
 */
static int rejected_as(const char *label, const char *text, const char *path,
                       const char *keyword)
{
    sbms_model_t model;
    char err[ERR_LEN];
    int rc;

    fx_junk(&model, sizeof model);
    rc = sbms_model_json_parse(text, &model, err, sizeof err);
    if (rc == 0) {
        print_error("%s: accepted, expected \"%s: ... %s\"\n", label, path, keyword);
        return 0;
    }
    if ((strcmp(path, "-") != 0 && !sbms_test_contains(err, path)) ||
        !sbms_test_contains(err, keyword)) {
        print_error("%s: message \"%s\" lacks \"%s\" or \"%s\"\n", label, err, path, keyword);
        return 0;
    }
    if (!sbms_test_is_junk(&model, sizeof model)) {
        print_error("%s: rejected, but the model was written\n", label);
        return 0;
    }
    return 1;
}

/* Verifies: SBMS-MOD-002 */
static void test_model_json_rejects_every_listed_bad_file(void **state)
{
    char path[512], file[512], *tsv, *line, *save = NULL;
    int rows = 0, bad = 0;
    (void)state;

    /* arrange */
    tsv = sbms_file_read(sbms_test_path(path, sizeof path, "models/bad/EXPECTED.tsv"),
                              NULL);
    assert_non_null(tsv);

    for (line = strtok_r(tsv, "\n", &save); line != NULL; line = strtok_r(NULL, "\n", &save)) {
        char *name, *field, *keyword, *s2 = NULL, *text, rel[300];
        if (line[0] == '#' || line[0] == '\0') {
            continue;
        }
        name = strtok_r(line, "\t", &s2);
        field = strtok_r(NULL, "\t", &s2);
        keyword = strtok_r(NULL, "\t\r", &s2);
        assert_non_null(name);
        assert_non_null(field);
        assert_non_null(keyword);
        snprintf(rel, sizeof rel, "models/bad/%s", name);
        sbms_test_path(file, sizeof file, rel);
        text = sbms_file_read(file, NULL);
        if (text == NULL) {
            print_error("%s: listed in EXPECTED.tsv but cannot be read\n", name);
            bad++;
            continue;
        }
        rows++;

        /* act + assert, through the file loader and the text parser alike */
        bad += !rejected_as(name, text, field, keyword);
        {
            sbms_model_t model;
            char err[ERR_LEN];
            fx_junk(&model, sizeof model);
            if (sbms_model_json_load(file, &model, err, sizeof err) == 0 ||
                !sbms_test_contains(err, keyword) || !sbms_test_is_junk(&model, sizeof model)) {
                print_error("%s: sbms_model_json_load did not reject it as \"%s\"\n", name,
                            keyword);
                bad++;
            }
        }
        free(text);
    }
    free(tsv);

    assert_true(rows > 0);
    assert_int_equal(bad, 0);
}

/* Verifies: SBMS-MOD-002 */
static void test_model_json_every_bad_file_is_listed(void **state)
{
    char path[512], *tsv;
    DIR *dir;
    struct dirent *de;
    int files = 0;
    (void)state;

    tsv = sbms_file_read(sbms_test_path(path, sizeof path, "models/bad/EXPECTED.tsv"),
                              NULL);
    assert_non_null(tsv);
    dir = opendir(sbms_test_path(path, sizeof path, "models/bad"));
    assert_non_null(dir);
    while ((de = readdir(dir)) != NULL) {
        size_t n = strlen(de->d_name);
        char row_start[300];
        if (n < 5 || strcmp(de->d_name + n - 5, ".json") != 0) {
            continue;
        }
        files++;
        /* a row starts at the beginning of a line with the name and a TAB */
        snprintf(row_start, sizeof row_start, "\n%s\t", de->d_name);
        if (!sbms_test_contains(tsv, row_start) &&
            !(strncmp(tsv, row_start + 1, strlen(row_start + 1)) == 0)) {
            print_error("models/bad/%s is not in EXPECTED.tsv\n", de->d_name);
            fail();
        }
    }
    closedir(dir);
    free(tsv);
    assert_true(files > 0);
}

/* Verifies: SBMS-MOD-001 */
static void test_model_json_loads_every_good_model(void **state)
{
    char path[512], file[768], err[ERR_LEN];
    DIR *dir;
    struct dirent *de;
    int files = 0;
    (void)state;

    dir = opendir(sbms_test_path(path, sizeof path, "models"));
    assert_non_null(dir);
    while ((de = readdir(dir)) != NULL) {
        sbms_model_t model;
        size_t n = strlen(de->d_name);
        double total = 0;
        int b, j;
        if (n < 5 || strcmp(de->d_name + n - 5, ".json") != 0) {
            continue;
        }
        files++;
        snprintf(file, sizeof file, "%s/%s", path, de->d_name);
        fx_junk(&model, sizeof model);

        if (sbms_model_json_load(file, &model, err, sizeof err) != 0) {
            print_error("%s: %s\n", file, err);
            fail();
        }

        assert_in_range(model.n, 1, SBMS_MAX_DOF);
        for (b = 0; b <= model.n; b++) {
            total += model.body_mass[b];
        }
        assert_true(fabs(model.mass_total_kg - total) <= 1e-12 * total);
        for (j = 0; j < model.n; j++) {
            assert_unit(model.joint_axis[j], de->d_name);
        }
    }
    closedir(dir);
    assert_true(files > 0);
}

/* Verifies: SBMS-MOD-001 */
static void test_model_json_table1_holds_the_paper_values(void **state)
{
    sbms_model_t m;
    static const double z[3] = {0, 0, 1}, y[3] = {0, 1, 0}, x[3] = {1, 0, 0};
    static const double I_base[9] = {10, 0, 0, 0, 10, 0, 0, 0, 10};
    static const double I_link1[9] = {1, 0, 0, 0, 1, 0, 0, 0, 0.1};
    static const double b0[3] = {0, 0, 0.5};
    static const double ten = 10.0;
    static const double limits[4] = {-3.1, 3.1, 1.0, 20.0};
    int j;
    (void)state;

    fx_junk(&m, sizeof m);
    load_model("table1", &m);

    assert_string_equal(m.name, "table1");
    assert_int_equal(m.n, 6);
    assert_true(m.body_mass[0] == 100.0);
    for (j = 1; j <= 6; j++) {
        assert_exactly(&m.body_mass[j], &ten, 1, "body_mass");
    }
    assert_true(m.mass_total_kg == 160.0);
    assert_exactly(m.body_inertia[0], I_base, 9, "body_inertia[0]");
    assert_exactly(m.body_inertia[1], I_link1, 9, "body_inertia[1]");
    assert_exactly(m.body_b[0], b0, 3, "body_b[0]");
    assert_exactly(m.joint_axis[0], z, 3, "joint_axis[0]");
    assert_exactly(m.joint_axis[1], y, 3, "joint_axis[1]");
    assert_exactly(m.joint_axis[2], x, 3, "joint_axis[2]");
    for (j = 0; j < 6; j++) {
        const sbms_real got[4] = {m.joint_q_min_rad[j], m.joint_q_max_rad[j],
                                  m.joint_qd_max_rad_s[j], m.joint_tau_max_Nm[j]};
        assert_int_equal(m.joint_limited[j], 1);
        assert_exactly(got, limits, 4, "q_min, q_max, qd_max, tau_max");
    }
}

/* Verifies: SBMS-MOD-004 */
static void test_model_json_normalizes_axes(void **state)
{
    sbms_model_t m;
    char err[ERR_LEN];
    static const double y[3] = {0, 1, 0};
    (void)state;

    /* GOOD_MODEL's second axis is [0, 2, 0] */
    assert_int_equal(sbms_model_json_parse(GOOD_MODEL, &m, err, sizeof err), 0);
    assert_exactly(m.joint_axis[1], y, 3, "joint_axis[1]");
    /* skew3 has [1, 1, 0] as its second axis */
    load_model("skew3", &m);
    assert_unit(m.joint_axis[1], "skew3 joint_axis[1]");
    assert_true(fabs(m.joint_axis[1][0] - sqrt(0.5)) <= 4 * SBMS_EPS);
    assert_true(m.joint_axis[1][0] == m.joint_axis[1][1]);
    assert_true(m.joint_axis[1][2] == 0.0);
}

/* Verifies: SBMS-MOD-005 */
static void test_model_json_limits_are_optional(void **state)
{
    sbms_model_t m;
    char err[ERR_LEN], *text;
    (void)state;

    /* link 1 has no limits at all */
    assert_int_equal(sbms_model_json_parse(GOOD_MODEL, &m, err, sizeof err), 0);
    assert_int_equal(m.joint_limited[0], 1);
    assert_int_equal(m.joint_limited[1], 0);

    /* limits with only q: qd and tau unbounded but finite */
    text = mutate("links[0]", "limits", "{\"q\":[-1,1]}");
    assert_int_equal(sbms_model_json_parse(text, &m, err, sizeof err), 0);
    free(text);
    assert_int_equal(m.joint_limited[0], 1);
    assert_true(m.joint_q_min_rad[0] == -1.0);
    assert_true(isfinite(m.joint_qd_max_rad_s[0]) && m.joint_qd_max_rad_s[0] > 1e300);
    assert_true(isfinite(m.joint_tau_max_Nm[0]) && m.joint_tau_max_Nm[0] > 1e300);
}

/* One field broken in GOOD_MODEL, and what the message must name. */
typedef struct {
    const char *where, *key, *value; /* value NULL: key removed */
    const char *path, *keyword;
} defect_case_t;

static const defect_case_t DEFECTS[] = {
    {"", "name", NULL, "name", "missing"},
    {"", "name", "42", "name", "string"},
    {"", "name", "\"a-name-much-longer-than-the-31-characters-allowed\"", "name", "size"},
    {"", "base", NULL, "base", "missing"},
    {"", "base", "[1]", "base", "object"},
    {"", "links", NULL, "links", "missing"},
    {"", "links", "{}", "links", "array"},
    {"", "links", "[]", "links", "empty"},
    {"base", "mass", NULL, "base.mass", "missing"},
    {"base", "mass", "\"100\"", "base.mass", "finite"},
    {"base", "mass", "true", "base.mass", "finite"},
    {"base", "mass", "null", "base.mass", "finite"},
    {"base", "mass", "1e999", "base.mass", "finite"},
    {"base", "mass", "-1e999", "base.mass", "finite"},
    {"base", "mass", "0", "base.mass", "positive"},
    {"base", "mass", "-3", "base.mass", "positive"},
    {"base", "inertia", NULL, "base.inertia", "missing"},
    {"base", "inertia", "[[5,0,0],[0,5,0]]", "base.inertia", "size"},
    {"base", "inertia", "[[5,0,0],[0,5,0],[0,0]]", "base.inertia", "size"},
    {"base", "inertia", "[5,0,0,0,5,0,0,0,5]", "base.inertia", "size"},
    {"base", "inertia", "[[5,0,0],[0,5,0],[0,0,\"5\"]]", "base.inertia", "finite"},
    {"base", "inertia", "[[5,0,0],[0,5,0],[0,0,1e999]]", "base.inertia", "finite"},
    {"base", "inertia", "[[5,1,0],[0,5,0],[0,0,5]]", "base.inertia", "symmetric"},
    {"base", "inertia", "[[-5,0,0],[0,5,0],[0,0,5]]", "base.inertia", "definite"},
    {"base", "inertia", "[[5,5,0],[5,5,0],[0,0,10]]", "base.inertia", "definite"},
    {"base", "inertia", "[[1,0,0],[0,1,0],[0,0,5]]", "base.inertia", "triangle"},
    {"base", "b", NULL, "base.b", "missing"},
    {"base", "b", "[0,0]", "base.b", "size"},
    {"base", "b", "[0,0,0,0]", "base.b", "size"},
    {"base", "b", "[[0],0,0]", "base.b", "size"},
    {"base", "b", "{\"x\":0}", "base.b", "size"},
    {"base", "b", "[0,null,0]", "base.b", "finite"},
    {"links[1]", "mass", "-5", "links[1].mass", "positive"},
    {"links[1]", "inertia", "[[1,0,0],[0,1,0],[0,0,3]]", "links[1].inertia", "triangle"},
    {"links[1]", "axis", NULL, "links[1].axis", "missing"},
    {"links[1]", "axis", "[0,0,0]", "links[1].axis", "zero"},
    {"links[1]", "axis", "[0,0,1e-12]", "links[1].axis", "zero"},
    {"links[1]", "axis", "[0,1]", "links[1].axis", "size"},
    {"links[0]", "a", NULL, "links[0].a", "missing"},
    {"links[0]", "a", "[0,0,1e999]", "links[0].a", "finite"},
    {"links[1]", "b", "[0,0,0.5,0]", "links[1].b", "size"},
    {"links[0]", "limits", "[1]", "links[0].limits", "object"},
    {"links[0].limits", "q", "[3,-3]", "links[0].limits.q", "order"},
    {"links[0].limits", "q", "[3,3]", "links[0].limits.q", "order"},
    {"links[0].limits", "q", "[1,2,3]", "links[0].limits.q", "size"},
    {"links[0].limits", "q", "[-1e999,0]", "links[0].limits.q", "finite"},
    {"links[0].limits", "qd", "0", "links[0].limits.qd", "positive"},
    {"links[0].limits", "tau", "-1", "links[0].limits.tau", "positive"},
    {"links[0].limits", "tau", "1e999", "links[0].limits.tau", "finite"},
};

/* Verifies: SBMS-MOD-002, SBMS-ERR-001 */
static void test_model_json_names_field_and_defect_inline(void **state)
{
    size_t i;
    int bad = 0;
    (void)state;

    for (i = 0; i < sizeof DEFECTS / sizeof DEFECTS[0]; i++) {
        const defect_case_t *c = &DEFECTS[i];
        char label[160], *text = mutate(c->where, c->key, c->value);
        snprintf(label, sizeof label, "%s%s%s = %s", c->where, c->where[0] ? "." : "", c->key,
                 c->value != NULL ? c->value : "(removed)");
        bad += !rejected_as(label, text, c->path, c->keyword);
        free(text);
    }
    assert_int_equal(bad, 0);
}

/*
 * Magnitudes that would overflow the dynamics (or leave nothing of a float's 7 digits)
 * are rejected naming the field and the bound (models/README.md, "Bounds"), one bound
 * per row, just outside it.
 */
static const defect_case_t OUT_OF_BOUNDS[] = {
    {"base", "mass", "1e300", "base.mass", "outside the range [1e-06, 1e+06] kg"},
    {"links[1]", "mass", "1.000001e6", "links[1].mass", "outside the range [1e-06, 1e+06] kg"},
    {"links[0]", "mass", "1e-300", "links[0].mass", "outside the range"},
    {"base", "inertia", "[[1e300,0,0],[0,1e300,0],[0,0,1e300]]", "base.inertia",
     "element [0][0]: 1e+300 outside the range [-1e+12, 1e+12] kg m^2"},
    {"links[1]", "inertia", "[[1,0,0],[0,1,0],[0,0,1e-7]]", "links[1].inertia", "ratio"},
    {"links[0]", "inertia", "[[1e-13,0,0],[0,1e-13,0],[0,0,1e-13]]", "links[0].inertia",
     "principal moments 1e-13 .. 1e-13 outside the range [1e-12, 1e+12]"},
    {"base", "b", "[0,0,1e300]", "base.b", "element 2: 1e+300 outside the range [-1000, 1000] m"},
    {"links[1]", "a", "[-1000.001,0,0]", "links[1].a", "element 0: -1000.001 outside the range"},
    {"links[0]", "b", "[0,1e300,0]", "links[0].b", "element 1: 1e+300 outside the range"},
    {"links[0]", "axis", "[0,0,1e300]", "links[0].axis", "element 2: 1e+300 outside the range [-1e+06, 1e+06]"},
    {"links[0].limits", "q", "[-1e300,0]", "links[0].limits.q", "element 0: -1e+300 outside the range [-1000, 1000] rad"},
    {"links[0].limits", "qd", "1e300", "links[0].limits.qd", "1e+300 outside the range [1e-09, 1000] rad/s"},
    {"links[0].limits", "tau", "1e300", "links[0].limits.tau", "1e+300 outside the range [1e-09, 1e+09] N m"},
};

/* Verifies: SBMS-MOD-003 */
static void test_model_json_rejects_magnitudes_outside_the_bounds(void **state)
{
    size_t i;
    int bad = 0;
    (void)state;

    for (i = 0; i < sizeof OUT_OF_BOUNDS / sizeof OUT_OF_BOUNDS[0]; i++) {
        const defect_case_t *c = &OUT_OF_BOUNDS[i];
        char label[160], *text = mutate(c->where, c->key, c->value);
        snprintf(label, sizeof label, "%s.%s = %s", c->where, c->key, c->value);
        bad += !rejected_as(label, text, c->path, c->keyword);
        free(text);
    }
    assert_int_equal(bad, 0);
}

/*
 * A model with every magnitude at its bound loads, and the core's mass matrix of it is
 * finite and positive definite (its Cholesky factor exists): the bounds are where the
 * dynamics still work, not merely where the loader stops.
 */
/* Verifies: SBMS-MOD-003 */
static void test_model_json_bounds_leave_the_dynamics_finite(void **state)
{
    static const char EXTREME[] =
        "{\"name\":\"extreme\","
        " \"base\":{\"mass\":1e6,\"inertia\":[[1e12,0,0],[0,1e12,0],[0,0,1e12]],"
        "  \"b\":[1000,-1000,1000]},"
        " \"links\":["
        "  {\"mass\":1e6,\"inertia\":[[1e12,0,0],[0,1e12,0],[0,0,1e6]],\"axis\":[1e6,0,1],"
        "   \"a\":[1000,1000,-1000],\"b\":[-1000,1000,1000],"
        "   \"limits\":{\"q\":[-1000,1000],\"qd\":1000,\"tau\":1e9}},"
        "  {\"mass\":1e-6,\"inertia\":[[1e-12,0,0],[0,1e-12,0],[0,0,1e-12]],\"axis\":[0,1e-6,0],"
        "   \"a\":[1000,0,0],\"b\":[0,0,1000]}]}";
    static sbms_model_t m;
    static sbms_kin_t kin;
    static sbms_mass_t mass;
    static sbms_bias_t bias;
    const sbms_real q[2] = {1000, -1000}, qd[2] = {1000, -1000};
    char err[ERR_LEN];
    int i, j;
    (void)state;

    if (sbms_model_json_parse(EXTREME, &m, err, sizeof err) != 0) {
        fail_msg("the model at the bounds is rejected: %s", err);
    }
    assert_int_equal(sbms_kin_forward(&m, q, &kin), SBMS_OK);
    assert_int_equal(sbms_dyn_mass(&m, &kin, &mass), SBMS_OK);
    assert_int_equal(sbms_dyn_factor(&mass), SBMS_OK);
    assert_int_equal(sbms_dyn_bias(&m, &kin, &mass, qd, NULL, &bias), SBMS_OK);
    for (i = 0; i < 2; i++) {
        assert_true(isfinite(bias.cstar[i]));
        for (j = 0; j < 2; j++) {
            assert_true(isfinite(mass.Hstar[i][j]));
        }
    }
    /* symmetric, positive diagonal */
    assert_true(mass.Hstar[0][0] > 0 && mass.Hstar[1][1] > 0);
    assert_true(fabs(mass.Hstar[0][1] - mass.Hstar[1][0]) <= 1e-12 * fabs(mass.Hstar[0][0]));
}

/* Verifies: SBMS-MOD-002 */
static void test_model_json_rejects_too_many_links(void **state)
{
    cJSON *root = cJSON_Parse(GOOD_MODEL);
    cJSON *links = cJSON_GetObjectItemCaseSensitive(root, "links");
    char *text;
    (void)state;

    /* arrange: SBMS_MAX_DOF + 1 copies of a valid link */
    while (cJSON_GetArraySize(links) < SBMS_MAX_DOF + 1) {
        cJSON_AddItemToArray(links, cJSON_Duplicate(cJSON_GetArrayItem(links, 0), 1));
    }
    text = cJSON_PrintUnformatted(root);
    cJSON_Delete(root);

    /* act + assert */
    assert_true(rejected_as("13 links", text, "links", "too many"));
    free(text);
}

/* Verifies: SBMS-MOD-002 */
static void test_model_json_rejects_duplicate_keys(void **state)
{
    (void)state;
    assert_true(rejected_as("duplicate", "{\"name\":\"a\",\"name\":\"b\"}", "name", "duplicate"));
}

/*
 * Every object of the format has its list of keys; any other key is refused with its
 * path (a loader that skipped it would compute from another model than the file's), and
 * the keys of a kinematic tree (parent, joint, ee) with a message of their own. A key is
 * shown as printable ASCII, at most 32 bytes, then "...".
 */
static const defect_case_t UNKNOWN_KEYS[] = {
    {"", "gravity", "[0,0,-9.81]", "gravity", "unknown key (known: name, description, base, links)"},
    {"", "ee", "[{\"link\":1,\"point\":[0,0,0.5]}]", "ee", "unknown key (kinematic trees are not supported yet"},
    {"base", "com", "[0,0,0]", "base.com", "unknown key (known: mass, inertia, b)"},
    {"base", "parent", "0", "base.parent", "kinematic trees are not supported yet"},
    {"links[1]", "parent", "0", "links[1].parent", "unknown key (kinematic trees are not supported yet"},
    {"links[0]", "joint", "{\"type\":\"revolute\"}", "links[0].joint", "kinematic trees are not supported yet"},
    {"links[1]", "ee", "[0,0,0.5]", "links[1].ee", "kinematic trees are not supported yet"},
    {"links[0]", "Mass", "5", "links[0].Mass", "unknown key (known: mass, inertia, axis, a, b, limits)"},
    {"links[1]", "damping", "null", "links[1].damping", "unknown key (known: mass, inertia, axis, a, b, limits)"},
    {"links[0].limits", "effort", "10", "links[0].limits.effort", "unknown key (known: q, qd, tau)"},
    {"links[1]", "", "1", "links[1].\"\"", "unknown key"},
    {"", "", "1", "\"\"", "unknown key (known: name, description, base, links)"},
    {"links[1]", "\xc3\xa9t\x7f", "1", "links[1].??t?", "unknown key"},
    {"links[1]", "abcdefghijklmnopqrstuvwxyz0123456789", "1",
     "links[1].abcdefghijklmnopqrstuvwxyz012345...", "unknown key"},
    {"", "description", "5", "description", "must be a string"},
};

/* Verifies: SBMS-MOD-013, SBMS-MOD-014, SBMS-ERR-001 */
static void test_model_json_refuses_unknown_keys_with_their_path(void **state)
{
    size_t i;
    int bad = 0;
    (void)state;

    for (i = 0; i < sizeof UNKNOWN_KEYS / sizeof UNKNOWN_KEYS[0]; i++) {
        const defect_case_t *c = &UNKNOWN_KEYS[i];
        sbms_model_t model;
        char err[ERR_LEN], head[96], *text = mutate(c->where, c->key, c->value);
        fx_junk(&model, sizeof model);
        snprintf(head, sizeof head, "%s: ", c->path);
        if (sbms_model_json_parse(text, &model, err, sizeof err) == 0) {
            print_error("%s.%s: accepted\n", c->where, c->key);
            bad++;
        } else if (strncmp(err, head, strlen(head)) != 0 || !sbms_test_contains(err, c->keyword) ||
                   !sbms_test_is_junk(&model, sizeof model)) {
            print_error("%s.%s: \"%s\", expected \"%s... %s\" and the model untouched\n", c->where,
                        c->key, err, head, c->keyword);
            bad++;
        }
        free(text);
    }
    assert_int_equal(bad, 0);
}

/* Verifies: SBMS-MOD-013, SBMS-MOD-015 */
static void test_model_json_unknown_key_comes_before_a_missing_field(void **state)
{
    char text[sizeof GOOD_MODEL], *at;
    (void)state;

    /* a misspelt "name": the unknown key is the defect to name, not the missing name */
    memcpy(text, GOOD_MODEL, sizeof GOOD_MODEL);
    at = strstr(text, "\"name\"");
    assert_non_null(at);
    memcpy(at, "\"nmae\"", 6);
    assert_true(rejected_as("nmae", text, "nmae", "unknown key"));
}

/* GOOD_MODEL with its first occurrence of from replaced by to (the caller frees it). */
static char *replaced(const char *from, const char *to)
{
    const char *at = strstr(GOOD_MODEL, from);
    size_t head, n = sizeof GOOD_MODEL + strlen(to);
    char *text = malloc(n);
    assert_non_null(at);
    assert_non_null(text);
    head = (size_t)(at - GOOD_MODEL);
    snprintf(text, n, "%.*s%s%s", (int)head, GOOD_MODEL, to, at + strlen(from));
    return text;
}

/* Verifies: SBMS-MOD-013, SBMS-MOD-009 */
static void test_model_json_refuses_a_nul_escape_in_a_string(void **state)
{
    sbms_model_t m;
    char err[ERR_LEN], *text;
    (void)state;

    /* the parser ends a string at \u0000: "mass\u0000x" would be read as "mass" */
    text = replaced("{\"mass\":5,", "{\"mass\\u0000x\":5,");
    assert_true(rejected_as("key mass\\u0000x", text, "-", "\\u0000 escape"));
    free(text);
    text = replaced("\"name\":\"two\"", "\"name\":\"tw\\u0000o\"");
    assert_true(rejected_as("name tw\\u0000o", text, "-", "parse error at line 1, column 12"));
    free(text);
    /* an escaped backslash before u0000 is six characters of text, and \" does not end it */
    text = replaced("\"name\":\"two\"", "\"name\":\"t\\\"w\\\\u0000o\"");
    if (sbms_model_json_parse(text, &m, err, sizeof err) != 0) {
        fail_msg("refused: %s", err);
    }
    assert_string_equal(m.name, "t\"w\\u0000o");
    free(text);
}

/* Verifies: SBMS-MOD-015 */
static void test_model_json_description_is_free_text(void **state)
{
    sbms_model_t plain, described;
    char err[ERR_LEN], *text = mutate("", "description", "\"two links; \\\"parent\\\": not a key here\"");
    (void)state;

    /* a description string is read and ignored: the same model bit for bit */
    memset(&plain, 0, sizeof plain);
    memset(&described, 0xa5, sizeof described);
    assert_int_equal(sbms_model_json_parse(GOOD_MODEL, &plain, err, sizeof err), 0);
    if (sbms_model_json_parse(text, &described, err, sizeof err) != 0) {
        fail_msg("a description was refused: %s", err);
    }
    free(text);
    assert_int_equal(described.n, 2);
    assert_memory_equal(&described, &plain, sizeof plain);

    /* given twice it is a duplicate like any key */
    assert_true(rejected_as("two descriptions",
                            "{\"name\":\"a\",\"description\":\"x\",\"description\":\"y\"}",
                            "description", "duplicate"));
}

/* Verifies: SBMS-MOD-002 */
static void test_model_json_reports_parse_errors_with_line(void **state)
{
    sbms_model_t m;
    char err[ERR_LEN];
    (void)state;

    assert_true(rejected_as("empty text", "", "-", "parse"));
    assert_true(rejected_as("open brace", "{", "-", "parse"));
    assert_true(rejected_as("array", "[1, 2]", "-", "parse"));
    assert_true(rejected_as("trailing text", "{} x", "-", "parse"));
    assert_true(rejected_as("NaN literal", "{\"name\": NaN}", "-", "parse"));

    /* the defect is on line 3 */
    assert_int_not_equal(sbms_model_json_parse("{\n  \"name\": \"x\",\n  \"base\": ?\n}", &m, err,
                                               sizeof err),
                         0);
    assert_true(sbms_test_contains(err, "parse error at line 3"));
}

/* Verifies: SBMS-MOD-006 */
static void test_model_json_load_reports_unreadable_and_nul_files(void **state)
{
    sbms_model_t m;
    char err[ERR_LEN], tmp[] = "/tmp/sbms-model-XXXXXX";
    static const char with_nul[] = "{\"name\":\"a\"\0}";
    FILE *f;
    int fd;
    (void)state;

    /* a file that is not there: the system's reason (the caller names the file) */
    fx_junk(&m, sizeof m);
    assert_int_not_equal(sbms_model_json_load("/nonexistent/model.json", &m, err, sizeof err), 0);
    assert_string_equal(err, "cannot read: No such file or directory");
    assert_true(sbms_test_is_junk(&m, sizeof m));

    /* a NUL byte inside the text is a parse error, not a shorter text */
    fd = mkstemp(tmp);
    assert_true(fd >= 0);
    f = fdopen(fd, "wb");
    assert_non_null(f);
    assert_int_equal(fwrite(with_nul, 1, sizeof with_nul - 1, f), sizeof with_nul - 1);
    fclose(f);
    assert_int_not_equal(sbms_model_json_load(tmp, &m, err, sizeof err), 0);
    unlink(tmp);
    assert_true(sbms_test_contains(err, "parse"));
    assert_true(sbms_test_contains(err, "NUL"));
}

/* Verifies: SBMS-MOD-002 */
static void test_model_json_error_buffer_is_optional_and_bounded(void **state)
{
    sbms_model_t m;
    char small[8];
    (void)state;

    /* no buffer: still rejected, nothing written */
    assert_int_not_equal(sbms_model_json_parse("{", &m, NULL, 0), 0);
    /* a short buffer gets a truncated, terminated message */
    memset(small, 'x', sizeof small);
    assert_int_not_equal(sbms_model_json_parse("{", &m, small, sizeof small), 0);
    assert_int_equal(small[sizeof small - 1], '\0');
    assert_int_equal(strlen(small), sizeof small - 1);
    /* NULL arguments are rejected, not dereferenced */
    assert_int_not_equal(sbms_model_json_parse(NULL, &m, small, sizeof small), 0);
    assert_int_not_equal(sbms_model_json_parse(GOOD_MODEL, NULL, small, sizeof small), 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_model_json_rejects_every_listed_bad_file),
        cmocka_unit_test(test_model_json_every_bad_file_is_listed),
        cmocka_unit_test(test_model_json_loads_every_good_model),
        cmocka_unit_test(test_model_json_table1_holds_the_paper_values),
        cmocka_unit_test(test_model_json_normalizes_axes),
        cmocka_unit_test(test_model_json_limits_are_optional),
        cmocka_unit_test(test_model_json_names_field_and_defect_inline),
        cmocka_unit_test(test_model_json_rejects_magnitudes_outside_the_bounds),
        cmocka_unit_test(test_model_json_bounds_leave_the_dynamics_finite),
        cmocka_unit_test(test_model_json_rejects_too_many_links),
        cmocka_unit_test(test_model_json_rejects_duplicate_keys),
        cmocka_unit_test(test_model_json_refuses_unknown_keys_with_their_path),
        cmocka_unit_test(test_model_json_unknown_key_comes_before_a_missing_field),
        cmocka_unit_test(test_model_json_description_is_free_text),
        cmocka_unit_test(test_model_json_refuses_a_nul_escape_in_a_string),
        cmocka_unit_test(test_model_json_reports_parse_errors_with_line),
        cmocka_unit_test(test_model_json_load_reports_unreadable_and_nul_files),
        cmocka_unit_test(test_model_json_error_buffer_is_optional_and_bounded),
    };
    return cmocka_run_group_tests_name("model_json", tests, NULL, NULL);
}
