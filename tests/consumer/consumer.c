/*
 * consumer.c - a program outside the sbms build that uses the installed core
 * (tests/consumer/run.sh builds it with pkg-config + make and with CMake).
 *
 * Evaluates H*_q of a compiled-in model (a C file written by python3 -m sbms_tools.model_c,
 * symbol consumer_model) at the fixed q of the paper's goal with q_dot = 0, and prints
 * {"real": "double"|"float", "n": n, "q": [...], "Hstar": [[...]]} with 17 significant
 * digits. Exit status 0, or 1 with a message if the model is rejected or the evaluation
 * fails. The same source builds against sbms (double) and sbms-float (float): which one is
 * decided by SBMS_REAL_FLOAT, which only the package's flags define.
 */
#include <stdio.h>

#include "sbms/dyn.h"

extern sbms_model_t consumer_model;

static sbms_dyn_ws_t ws;

int main(void)
{
    static const double q_goal[6] = {0.3, 0.2, 0.1, 0.6, 0.5, 0.4};
    sbms_real q[SBMS_MAX_DOF] = {0}, qd[SBMS_MAX_DOF] = {0};
    sbms_model_t model = consumer_model;
    sbms_model_issue_t issue;
    sbms_status_t st;
    int i, j;

    st = sbms_model_prepare(&model, &issue);
    if (st != SBMS_OK) {
        fprintf(stderr, "consumer: model rejected: %s: %s\n", sbms_model_field_str(issue.field),
                sbms_model_defect_str(issue.defect));
        return 1;
    }
    for (i = 0; i < model.n; i++) {
        q[i] = (sbms_real)q_goal[i % 6];
    }
    st = sbms_dyn_eval(&model, q, qd, NULL, &ws);
    if (st != SBMS_OK) {
        fprintf(stderr, "consumer: sbms_dyn_eval: status %d\n", (int)st);
        return 1;
    }
    printf("{\"real\": \"%s\", \"n\": %d, \"q\": [", sizeof(sbms_real) == sizeof(float) ? "float" : "double",
           model.n);
    for (i = 0; i < model.n; i++) {
        printf("%s%.17g", i ? ", " : "", (double)q[i]);
    }
    printf("], \"Hstar\": [");
    for (i = 0; i < model.n; i++) {
        printf("%s[", i ? ", " : "");
        for (j = 0; j < model.n; j++) {
            printf("%s%.17g", j ? ", " : "", (double)ws.mass.Hstar[i][j]);
        }
        printf("]");
    }
    printf("]}\n");
    return 0;
}
