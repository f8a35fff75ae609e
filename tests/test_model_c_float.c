/**
 * @file test_model_c_float.c
 * @brief tests/test_model_c.c compiled with -DSBMS_REAL_FLOAT (mk/model_c.mk) and linked
 *        with the float core and loader: compiled-in models equal the loaded ones bit for
 *        bit in single precision too (tests/models/float_tie.json is the case that float
 *        literals would get wrong).
 */
#include "test_model_c.c"
