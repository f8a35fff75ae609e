/*
 * test_la.c - the core's small linear algebra against hand-derived cases and identities.
 */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>

#include <float.h>
#include <math.h>
#include <string.h>

#include "sbms/la.h"
#include "support/fixtures.h"

#define N_BIG (SBMS_MAX_DOF + 6)

/* random SPD matrix A = B B^T + n E */
static void random_spd(fx_rng_t *rng, double *A, int n)
{
    double B[N_BIG * N_BIG];
    int i, j, k;
    fx_uniform_vec(rng, B, n * n, -1.0, 1.0);
    for (i = 0; i < n; ++i) {
        for (j = 0; j < n; ++j) {
            double s = (i == j) ? (double)n : 0.0;
            for (k = 0; k < n; ++k) {
                s += B[i * n + k] * B[j * n + k];
            }
            A[i * n + j] = s;
        }
    }
}

/* Verifies: SBMS-CORE-005 */
static void test_la_all_finite_tells_every_nonfinite_entry_at_every_position(void **state)
{
    /* the check works on the bits: the largest finite value, the smallest subnormal and
     * both zeros are finite; +-inf and NaN of either sign (quiet and signalling, built
     * from their bits) are not, at each position of vectors of every length up to
     * N_BIG (the vectorized loop's body and its tail), and an empty vector is finite */
    const uint64_t snan_bits = 0x7FF0000000000001u, nnan_bits = 0xFFF8000000000000u;
    double snan, nnan, x[N_BIG];
    const double finite[6] = {DBL_MAX, -DBL_MAX, 0x1p-1074, -0.0, 0.0, 1e5};
    double bad[4];
    int n, i, b;
    (void)state;
    memcpy(&snan, &snan_bits, sizeof snan);
    memcpy(&nnan, &nnan_bits, sizeof nnan);
    bad[0] = INFINITY;
    bad[1] = -INFINITY;
    bad[2] = snan;
    bad[3] = nnan;
    memset(x, 0, sizeof x);
    assert_true(sbms_la_all_finite(x, 0));
    for (n = 1; n <= N_BIG; ++n) {
        for (i = 0; i < n; ++i) {
            x[i] = finite[i % 6];
        }
        assert_true(sbms_la_all_finite(x, n));
        for (i = 0; i < n; ++i) {
            for (b = 0; b < 4; ++b) {
                const double keep = x[i];
                x[i] = bad[b];
                assert_false(sbms_la_all_finite(x, n));
                /* an entry past n is not looked at */
                assert_true(i == 0 || sbms_la_all_finite(x, i));
                x[i] = keep;
            }
        }
    }
}

/* Verifies: SBMS-LA-001 */
static void test_la_chol_hand_case(void **state)
{
    /* A = L L^T with L = [2 0 0; 1 3 0; -1 1 sqrt(3)] */
    const double A[9] = {4, 2, -2, 2, 10, 2, -2, 2, 5};
    const double L_expected[9] = {2, 0, 0, 1, 3, 0, -1, 1, sqrt(3.0)};
    double L[9];
    int i;
    (void)state;
    fx_junk(L, sizeof L);

    assert_int_equal(sbms_la_chol(L, 3, A, 3, 3), SBMS_OK);

    for (i = 0; i < 9; ++i) {
        fx_assert_close(L[i], L_expected[i], 1e-15, 1e-15, "L", i);
    }
}

/* Verifies: SBMS-LA-001, SBMS-CORE-004 */
static void test_la_chol_rejects_indefinite_and_bad_size(void **state)
{
    const double A[4] = {1, 2, 2, 1}; /* eigenvalues 3, -1 */
    const double Z[4] = {0, 0, 0, 0};
    const double N[4] = {NAN, 0, 0, 1};
    double L[4];
    (void)state;

    assert_int_equal(sbms_la_chol(L, 2, A, 2, 2), SBMS_E_NOT_PD);
    assert_int_equal(sbms_la_chol(L, 2, Z, 2, 2), SBMS_E_NOT_PD);
    assert_int_equal(sbms_la_chol(L, 2, N, 2, 2), SBMS_E_NOT_PD);
    assert_int_equal(sbms_la_chol(L, 2, A, 2, 0), SBMS_E_SIZE);
    assert_int_equal(sbms_la_chol(L, 2, A, 2, N_BIG + 1), SBMS_E_SIZE);
}

/* Verifies: SBMS-LA-001 */
static void test_la_chol_solve_residual(void **state)
{
    double A[N_BIG * N_BIG], L[N_BIG * N_BIG], b[N_BIG], x[N_BIG];
    fx_rng_t rng;
    int n, i, k;
    (void)state;
    fx_rng_seed(&rng, 11);
    for (n = 1; n <= N_BIG; ++n) {
        random_spd(&rng, A, n);
        fx_uniform_vec(&rng, b, n, -1.0, 1.0);

        assert_int_equal(sbms_la_chol(L, n, A, n, n), SBMS_OK);
        sbms_la_chol_solve(x, L, n, b, n);

        for (i = 0; i < n; ++i) {
            double r = 0.0;
            for (k = 0; k < n; ++k) {
                r += A[i * n + k] * x[k];
            }
            fx_assert_close(r, b[i], 1e-12, 1e-12, "A x", i);
        }
    }
}

/* Verifies: SBMS-LA-002 */
static void test_la_sym_eig_reconstructs_and_is_orthonormal(void **state)
{
    double A[SBMS_MAX_DOF * SBMS_MAX_DOF], V[SBMS_MAX_DOF * SBMS_MAX_DOF], w[SBMS_MAX_DOF];
    fx_rng_t rng;
    int n, i, j, k;
    (void)state;
    fx_rng_seed(&rng, 12);
    for (n = 1; n <= SBMS_MAX_DOF; ++n) {
        fx_uniform_vec(&rng, A, n * n, -1.0, 1.0);
        for (i = 0; i < n; ++i) {
            for (j = 0; j < i; ++j) {
                A[i * n + j] = A[j * n + i];
            }
        }
        fx_junk(V, sizeof V);

        assert_int_equal(sbms_la_sym_eig(w, V, n, A, n, n), SBMS_OK);

        for (i = 0; i + 1 < n; ++i) {
            assert_true(w[i] <= w[i + 1]);
        }
        for (i = 0; i < n; ++i) {
            for (j = 0; j < n; ++j) {
                double rec = 0.0, dot = 0.0;
                for (k = 0; k < n; ++k) {
                    rec += V[i * n + k] * w[k] * V[j * n + k];
                    dot += V[k * n + i] * V[k * n + j];
                }
                fx_assert_close(rec, A[i * n + j], 0.0, 1e-13, "V w V^T", i * n + j);
                fx_assert_close(dot, (i == j) ? 1.0 : 0.0, 0.0, 1e-13, "V^T V", i * n + j);
            }
        }
    }
}

/* Verifies: SBMS-LA-002 */
static void test_la_sym_eig_known_spectrum(void **state)
{
    /* [2 1; 1 2] has eigenvalues 1 and 3 with vectors (1,-1)/sqrt2 and (1,1)/sqrt2 */
    const double A[4] = {2, 1, 1, 2};
    double w[2], V[4];
    (void)state;

    assert_int_equal(sbms_la_sym_eig(w, V, 2, A, 2, 2), SBMS_OK);

    fx_assert_close(w[0], 1.0, 1e-15, 0.0, "w", 0);
    fx_assert_close(w[1], 3.0, 1e-15, 0.0, "w", 1);
    fx_assert_close(fabs(V[0 * 2 + 1]), sqrt(0.5), 1e-15, 0.0, "V", 1);
    fx_assert_close(V[0 * 2 + 0] * V[1 * 2 + 0], -0.5, 1e-15, 0.0, "V0 sign", 0);
}

/* Verifies: SBMS-LA-003 */
static void test_la_svd_left_matches_hand_cases(void **state)
{
    /* rows e1*3, e2*1 in R^4 plus a zero row: singular values 0, 1, 3 */
    const double A[12] = {3, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0};
    /* rank one: every row a multiple of (1, 2, 2) -> one value 3 |(1,1,1)| */
    const double R1[9] = {1, 2, 2, 1, 2, 2, 1, 2, 2};
    double s[3], U[9];
    (void)state;

    assert_int_equal(sbms_la_svd_left(s, U, 3, A, 4, 3, 4), SBMS_OK);
    fx_assert_close(s[0], 0.0, 0.0, 1e-16, "s", 0);
    fx_assert_close(s[1], 1.0, 1e-15, 0.0, "s", 1);
    fx_assert_close(s[2], 3.0, 1e-15, 0.0, "s", 2);
    fx_assert_close(fabs(U[0 * 3 + 2]), 1.0, 1e-15, 0.0, "U axis of 3", 0);

    assert_int_equal(sbms_la_svd_left(s, U, 3, R1, 3, 3, 3), SBMS_OK);
    fx_assert_close(s[0], 0.0, 0.0, 1e-15, "rank-1 s", 0);
    fx_assert_close(s[1], 0.0, 0.0, 1e-15, "rank-1 s", 1);
    fx_assert_close(s[2], 3.0 * sqrt(3.0), 1e-15, 0.0, "rank-1 s", 2);
    fx_assert_close(fabs(U[0 * 3 + 2]), 1.0 / sqrt(3.0), 1e-15, 0.0, "rank-1 U", 0);
}

/* random orthogonal k x k matrix (row-major) as a product of 3 k^2 random Givens rotations */
static void random_orthogonal(fx_rng_t *rng, double *Q, int k)
{
    int i, j, r;
    for (i = 0; i < k * k; ++i) {
        Q[i] = (i % (k + 1) == 0) ? 1.0 : 0.0;
    }
    for (r = 0; r < 3 * k * k && k > 1; ++r) {
        const int a = (int)fx_uniform(rng, 0.0, (double)k) % k;
        const int b = (a + 1 + (int)fx_uniform(rng, 0.0, (double)(k - 1)) % (k - 1)) % k;
        const double th = fx_uniform(rng, -FX_PI, FX_PI), c = cos(th), sn = sin(th);
        for (j = 0; j < k; ++j) {
            const double qa = Q[a * k + j], qb = Q[b * k + j];
            Q[a * k + j] = c * qa - sn * qb;
            Q[b * k + j] = sn * qa + c * qb;
        }
    }
}

/* Verifies: SBMS-LA-003 */
static void test_la_svd_left_known_spectrum_at_every_scale(void **state)
{
    /* A = Q [diag(sv) 0] P with random orthogonal Q (m x m) and P (n x n): its singular
     * values are sv by construction (hand-derived, no second SVD). Well-conditioned
     * (sv in [1, 2]), ill-conditioned (1 .. 1e-12, geometric) and rank-deficient (a zero
     * value) spectra of 1..6 x n matrices, and the same matrices scaled by 2^e: the
     * values must scale exactly (a power of two is exact) at any e where the entries are
     * normal numbers. Before the scaling fix, 2^-300 gave SBMS_E_NOT_CONVERGED (alpha beta
     * underflowed to 0, no pair ever passed the test) and 2^300 gave SBMS_OK with the
     * unrotated row norms (alpha beta overflowed, every pair passed). */
    static const int exps[] = {-900, -300, -100, 0, 100, 300, 900};
    double Q[36], P[SBMS_MAX_DOF * SBMS_MAX_DOF], A[6 * SBMS_MAX_DOF], As[6 * SBMS_MAX_DOF];
    double sv[6], s0[6], s[6], U[36], UtU;
    fx_rng_t rng;
    int m, n, kind, e, i, j, k, checked = 0;
    (void)state;
    fx_rng_seed(&rng, 2026);
    for (m = 1; m <= 6; ++m) {
        for (n = m; n <= SBMS_MAX_DOF; n += 3) {
            for (kind = 0; kind < 3; ++kind) {
                for (i = 0; i < m; ++i) {   /* ascending */
                    sv[i] = (kind == 0) ? 1.0 + (double)i / 6.0 : pow(10.0, -12.0 * (double)(m - 1 - i) / 5.0);
                }
                if (kind == 2) {
                    sv[0] = 0.0;
                }
                random_orthogonal(&rng, Q, m);
                random_orthogonal(&rng, P, n);
                for (i = 0; i < m; ++i) {
                    for (k = 0; k < n; ++k) {
                        double acc = 0.0;
                        for (j = 0; j < m; ++j) {
                            acc += Q[i * m + j] * sv[j] * P[j * n + k];
                        }
                        A[i * n + k] = acc;
                    }
                }
                assert_int_equal(sbms_la_svd_left(s0, U, 6, A, n, m, n), SBMS_OK);
                for (i = 0; i < m; ++i) {
                    fx_assert_close(s0[i], sv[i], 0.0, 1e-14 * sv[m - 1] * (double)n, "s vs constructed", i);
                    for (j = 0; j < m; ++j) {   /* U orthonormal */
                        UtU = 0.0;
                        for (k = 0; k < m; ++k) {
                            UtU += U[k * 6 + i] * U[k * 6 + j];
                        }
                        fx_assert_close(UtU, i == j ? 1.0 : 0.0, 0.0, 1e-13, "U^T U", i * 6 + j);
                    }
                }
                for (e = 0; e < (int)(sizeof exps / sizeof exps[0]); ++e) {
                    const double c = ldexp(1.0, exps[e]);
                    for (k = 0; k < m * n; ++k) {
                        As[k] = c * A[k];
                    }
                    if (!(fx_max_abs(As, m * n) * 0x1.0p-52 >= 0x1.0p-1022)) {
                        continue;   /* entries would be subnormal: not an exact scaling */
                    }
                    assert_int_equal(sbms_la_svd_left(s, U, 6, As, n, m, n), SBMS_OK);
                    for (i = 0; i < m; ++i) {
                        if (!(s[i] == c * s0[i])) {
                            fail_msg("m %d n %d kind %d scale 2^%d: s[%d] = %.17g, want 2^%d x %.17g",
                                     m, n, kind, exps[e], i, s[i], exps[e], s0[i]);
                        }
                    }
                    ++checked;
                }
            }
        }
    }
    assert_true(checked > 200);
    /* subnormal entries (below 2^-1022): scaled up by at most 2^1000, still exact for
     * powers of two: diag(2^-1060, 2^-1064) has exactly those values */
    {
        const double D[4] = {0x1.0p-1060, 0.0, 0.0, 0x1.0p-1064};
        assert_int_equal(sbms_la_svd_left(s, U, 2, D, 2, 2, 2), SBMS_OK);
        assert_true(s[0] == 0x1.0p-1064 && s[1] == 0x1.0p-1060);
    }
}

/* Verifies: SBMS-LA-003 */
static void test_la_svd_left_converges_where_rounding_hides_orthogonality(void **state)
{
    /* a well-conditioned random 6 x 11 matrix (first three columns scaled by 1e-3, as
     * J* H*^-1 mixes units) on which the rounding-level test at SBMS_EPS was never met:
     * 60 sweeps, SBMS_E_NOT_CONVERGED (1 in 65 000 such matrices). With the test at
     * n u (the accuracy of a computed dot product) it converges; the values against
     * numpy.linalg.svd of the same matrix */
    static const double A[66] = {
        0x1.c49389d6ceb27p-12, -0x1.20cec19763135p-11, 0x1.334a3a8666c29p-14, 0x1.048f29d9f0948p-1, -0x1.e4416bd1bd12cp-1, -0x1.930326a4c7448p-3, 0x1.c659b1555fb28p-3, -0x1.79a040f08d1ep-2, -0x1.ae83e2ba496dp-3, 0x1.e2787110ac484p-2, 0x1.a491fa653dceap-1,
        -0x1.b414377fd7b94p-11, 0x1.6afc29c27ef6dp-11, -0x1.2c580dbfaa3d1p-11, -0x1.4271da16c87d8p-3, -0x1.2100196362068p-2, 0x1.73fbfe7ec44b8p-2, -0x1.6aa702bac1c08p-2, -0x1.0275de6e5b2dp-2, 0x1.7488ceaeb0178p-2, -0x1.be84c1dd5c54p-3, 0x1.477d472d88c6ap-1,
        0x1.6a7468886a74cp-11, 0x1.213254a72a35cp-11, -0x1.052ff758ccefap-10, -0x1.dc653c0a948ap-4, 0x1.41b3d3ab3de9ep-1, 0x1.4b4d676af08a6p-1, -0x1.ef8212e7a3cf8p-1, -0x1.c7b88e7fa84ccp-2, 0x1.f8da3491a1c88p-2, 0x1.c933afe5f2088p-1, -0x1.5f4627db03fe6p-1,
        0x1.f28c8828161aep-11, 0x1.044537143fac5p-11, -0x1.8b88aa1a91d6p-13, -0x1.60c9890323e1ap-1, 0x1.400f08aef1cp-4, -0x1.d73a12a02ee3cp-1, -0x1.fa3ce597c8398p-2, 0x1.8c420a4f0974p-4, 0x1.40ffed3b3af6ep-1, -0x1.353f9c8833fcap-1, 0x1.48a75d4ca0876p-1,
        0x1.c546d1155c20cp-16, -0x1.2558e0e0bec0cp-12, -0x1.55ea771e76f0cp-11, -0x1.b1337f1ff4488p-2, -0x1.33dcb8dea0124p-1, -0x1.3cf74e716f5ep-2, 0x1.f028de1ddd9p-2, -0x1.398527c2c4186p-1, -0x1.6ec6e5da9de3p-1, -0x1.a1e550edbe6dp-2, 0x1.9219ef1d5be52p-1,
        0x1.da975a08ed113p-11, 0x1.6025a64bf1621p-12, 0x1.c3de0feefdd2fp-14, 0x1.fc794cc532034p-1, -0x1.791573f67feb2p-1, 0x1.02237d79241dp-1, -0x1.63a5974115ecp-5, -0x1.4583fce1cf7c6p-1, -0x1.369cb463ff9bep-1, -0x1.1540b875528d4p-2, -0x1.f5da022023284p-1};
    static const double s_numpy[6] = {0.64116212606285605, 0.84954876170584603, 1.069520245570271,
                                      1.3759598953790022, 2.3048858418555036, 2.4917199894059179};
    double s[6], U[36];
    int i;
    (void)state;
    assert_int_equal(sbms_la_svd_left(s, U, 6, A, 11, 6, 11), SBMS_OK);
    for (i = 0; i < 6; ++i) {
        fx_assert_close(s[i], s_numpy[i], 0.0, 4e-15, "s vs numpy", i);
    }
}

/* Verifies: SBMS-LA-003 */
static void test_la_svd_left_agrees_with_eig_of_gram(void **state)
{
    double A[3 * SBMS_MAX_DOF], G[9], w[3], V[9], s[3], U[9];
    fx_rng_t rng;
    int n, i, j, k;
    (void)state;
    fx_rng_seed(&rng, 13);
    for (n = 3; n <= SBMS_MAX_DOF; ++n) {
        fx_uniform_vec(&rng, A, 3 * n, -1.0, 1.0);
        for (i = 0; i < 3; ++i) {
            for (j = 0; j < 3; ++j) {
                G[3 * i + j] = 0.0;
                for (k = 0; k < n; ++k) {
                    G[3 * i + j] += A[i * n + k] * A[j * n + k];
                }
            }
        }

        assert_int_equal(sbms_la_svd_left(s, U, 3, A, n, 3, n), SBMS_OK);
        assert_int_equal(sbms_la_sym_eig(w, V, 3, G, 3, 3), SBMS_OK);

        for (i = 0; i < 3; ++i) {
            double gu[3];
            fx_assert_close(s[i] * s[i], w[i], 1e-12, 1e-14, "s^2 vs eig(A A^T)", i);
            /* U column i is an eigenvector of A A^T for s_i^2 */
            for (j = 0; j < 3; ++j) {
                gu[j] = G[3 * j] * U[i] + G[3 * j + 1] * U[3 + i] + G[3 * j + 2] * U[6 + i];
                fx_assert_close(gu[j], s[i] * s[i] * U[3 * j + i], 1e-11, 1e-13, "A A^T u", j);
            }
        }
    }
}

/* Verifies: SBMS-LA-004 */
static void test_la_rotation_is_proper_and_keeps_axis(void **state)
{
    double k[3] = {1.0, -2.0, 0.5};
    double R[9], Rk[3], RRt[9];
    const double nk = sqrt(1.0 + 4.0 + 0.25);
    double det;
    int i, j;
    (void)state;
    for (i = 0; i < 3; ++i) {
        k[i] /= nk;
    }

    sbms_la_rot_axis_angle(R, k, 0.7);

    sbms_la_mat3_vec(Rk, R, k);
    for (i = 0; i < 3; ++i) {
        fx_assert_close(Rk[i], k[i], 0.0, 1e-15, "R k", i);
    }
    for (i = 0; i < 3; ++i) {
        for (j = 0; j < 3; ++j) {
            RRt[3 * i + j] = R[3 * i] * R[3 * j] + R[3 * i + 1] * R[3 * j + 1] + R[3 * i + 2] * R[3 * j + 2];
            fx_assert_close(RRt[3 * i + j], (i == j) ? 1.0 : 0.0, 0.0, 1e-15, "R R^T", 3 * i + j);
        }
    }
    det = R[0] * (R[4] * R[8] - R[5] * R[7]) - R[1] * (R[3] * R[8] - R[5] * R[6]) + R[2] * (R[3] * R[7] - R[4] * R[6]);
    fx_assert_close(det, 1.0, 0.0, 1e-15, "det R", 0);
    /* trace = 1 + 2 cos(angle) */
    fx_assert_close(R[0] + R[4] + R[8], 1.0 + 2.0 * cos(0.7), 0.0, 1e-15, "trace R", 0);
}

/* Verifies: SBMS-LA-004 */
static void test_la_rotation_quarter_turn_about_z(void **state)
{
    const double z[3] = {0, 0, 1};
    const double x[3] = {1, 0, 0};
    double R[9], Rx[3];
    (void)state;

    sbms_la_rot_axis_angle(R, z, FX_PI / 2.0);
    sbms_la_mat3_vec(Rx, R, x);

    fx_assert_close(Rx[0], 0.0, 0.0, 1e-16, "Rx", 0);
    fx_assert_close(Rx[1], 1.0, 0.0, 1e-16, "Rx", 1);
    fx_assert_close(Rx[2], 0.0, 0.0, 1e-16, "Rx", 2);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_la_chol_hand_case),
        cmocka_unit_test(test_la_chol_rejects_indefinite_and_bad_size),
        cmocka_unit_test(test_la_chol_solve_residual),
        cmocka_unit_test(test_la_sym_eig_reconstructs_and_is_orthonormal),
        cmocka_unit_test(test_la_sym_eig_known_spectrum),
        cmocka_unit_test(test_la_svd_left_matches_hand_cases),
        cmocka_unit_test(test_la_svd_left_agrees_with_eig_of_gram),
        cmocka_unit_test(test_la_svd_left_known_spectrum_at_every_scale),
        cmocka_unit_test(test_la_svd_left_converges_where_rounding_hides_orthogonality),
        cmocka_unit_test(test_la_rotation_is_proper_and_keeps_axis),
        cmocka_unit_test(test_la_rotation_quarter_turn_about_z),
        cmocka_unit_test(test_la_all_finite_tells_every_nonfinite_entry_at_every_position),
    };
    return cmocka_run_group_tests_name("la", tests, NULL, NULL);
}
