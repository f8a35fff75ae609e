/**
 * @file config.h
 * @brief Compile-time configuration of the sbms core: scalar type and size bounds.
 *
 * Every array in the core is bounded by these maxima, so no object is ever allocated
 * at run time. Override SBMS_MAX_DOF with -DSBMS_MAX_DOF=N (1 <= N <= 32).
 */
#ifndef SBMS_CONFIG_H
#define SBMS_CONFIG_H

#ifdef SBMS_REAL_FLOAT
/** Scalar type of the core (float build: -DSBMS_REAL_FLOAT). */
typedef float sbms_real;
#define SBMS_R(x) (x##f)
#define SBMS_EPS 1.1920929e-07f
#else
/** Scalar type of the core (double by default). */
typedef double sbms_real;
#define SBMS_R(x) (x)
#define SBMS_EPS 2.220446049250313e-16
#endif

#ifndef SBMS_MAX_DOF
/** Maximum number of joints (links) of a model. */
#define SBMS_MAX_DOF 12
#endif

/** Maximum number of bodies: the base plus one per link. */
#define SBMS_MAX_BODIES (SBMS_MAX_DOF + 1)

#if SBMS_MAX_DOF < 1 || SBMS_MAX_DOF > 32
#error "SBMS_MAX_DOF must be in 1..32"
#endif

#endif /* SBMS_CONFIG_H */
