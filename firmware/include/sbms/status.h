/**
 * @file status.h
 * @brief The one status type returned by every fallible sbms function.
 */
#ifndef SBMS_STATUS_H
#define SBMS_STATUS_H

/** Result of an sbms call: SBMS_OK (zero) or a negative error code. */
typedef enum {
    SBMS_OK = 0,                 /**< success; all outputs written */
    SBMS_E_ARG = -1,             /**< a required pointer is NULL or an argument is out of its domain */
    SBMS_E_SIZE = -2,            /**< a size (n, number of links) is outside 1..SBMS_MAX_DOF */
    SBMS_E_NONFINITE = -3,       /**< an input (or a computed intermediate) is NaN or infinite */
    SBMS_E_NOT_PD = -4,          /**< a matrix that must be symmetric positive definite is not */
    SBMS_E_MODEL = -5,           /**< the model failed validation (see sbms_model_validate) */
    SBMS_E_NOT_CONVERGED = -6    /**< an iterative method did not meet its tolerance */
} sbms_status_t;

/** Returns a static, human-readable name for a status code (never NULL). */
const char *sbms_status_str(sbms_status_t status);

#endif /* SBMS_STATUS_H */
