/*
 * real_math.h - private: libm entry points and constants for the configured sbms_real.
 */
#ifndef SBMS_REAL_MATH_H
#define SBMS_REAL_MATH_H

#include <math.h>
#include "sbms/config.h"

#ifdef SBMS_REAL_FLOAT
#define SBMS_SQRT(x) sqrtf(x)
#define SBMS_SIN(x) sinf(x)
#define SBMS_COS(x) cosf(x)
#define SBMS_FABS(x) fabsf(x)
#define SBMS_ATAN2(y, x) atan2f(y, x)
#else
#define SBMS_SQRT(x) sqrt(x)
#define SBMS_SIN(x) sin(x)
#define SBMS_COS(x) cos(x)
#define SBMS_FABS(x) fabs(x)
#define SBMS_ATAN2(y, x) atan2(y, x)
#endif

#define SBMS_ZERO SBMS_R(0.0)
#define SBMS_ONE SBMS_R(1.0)
#define SBMS_HALF SBMS_R(0.5)

#endif /* SBMS_REAL_MATH_H */
