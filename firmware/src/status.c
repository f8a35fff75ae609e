/*
 * status.c - names of status codes.
 */
#include "sbms/status.h"

const char *sbms_status_str(sbms_status_t status)
{
    switch (status) {
    case SBMS_OK: return "ok";
    case SBMS_E_ARG: return "bad argument";
    case SBMS_E_SIZE: return "size out of range";
    case SBMS_E_NONFINITE: return "non-finite value";
    case SBMS_E_NOT_PD: return "matrix not positive definite";
    case SBMS_E_MODEL: return "invalid model";
    case SBMS_E_NOT_CONVERGED: return "not converged";
    default: return "unknown status";
    }
}
