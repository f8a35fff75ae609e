/*
 * pinocchio_bench.cpp - pinocchio-bench: the reference figure for sbms-bench.
 *
 *   pinocchio-bench [--check] [--unaligned] [--batches N] [--batch-ms X] [--count N]
 *                   [--out FILE] [--quiet] MODEL.json...
 *
 * Builds each sbms model as a Pinocchio model, programmatically: a free-flyer root joint
 * for the base, then one revolute joint per link (JointModelRX/RY/RZ where the axis is a
 * coordinate axis, JointModelRevoluteUnaligned otherwise or with --unaligned), with the
 * model's masses, inertias, CoM offsets and joint placements. sbms's conventions (body
 * frames at the CoMs, parallel to the base at q = 0; a_i joint i -> CoM i, b_i CoM i ->
 * joint i+1, b_0 base CoM -> joint 1; inertia about the CoM in the body frame) map to
 * Pinocchio's (joint frames at the joints, bodies attached with a CoM lever) as
 *   base:    free-flyer joint frame = base CoM frame, body inertia (m_0, c = 0, I_0);
 *   joint j: placement in the parent joint frame = (E, a_parent + b_parent) with a_0 = 0,
 *            axis k_j, body inertia (m_j, c = a_j, I_j).
 * Gravity is zero (free floating). The model file is read with sbms's loader, so both
 * programs start from the same numbers and draw the same states (bench_common.h).
 *
 * The timed computation is the same as sbms_dyn_eval's:
 *   crba                      full (6+n) x (6+n) mass matrix M (upper triangle)
 *   LLT of M_bb               6 x 6 base block, M_bb = U^T U
 *   H* = M_qq - M_qb M_bb^-1 M_bq   as M_qq - X^T X, X = U^-T M_bq
 *   base twist of zero total momentum   nu_b = -M_bb^-1 M_bq qd
 *   nonLinearEffects          full bias b at v = [nu_b; qd]
 *   c* = b_q - M_qb M_bb^-1 b_b       as b_q - X^T (U^-T b_b)
 * Pinocchio's free-flyer velocity is [v; w] of the base frame origin in the base frame,
 * which is sbms's [v0; w0]; its configuration holds the base position and a unit
 * quaternion (x, y, z, w), drawn at random here (H* and c* in the base frame do not
 * depend on the base pose, which the check confirms).
 *
 * crba runs with Pinocchio's default LOCAL convention (-DBENCH_CRBA_CONVENTION=... to
 * change it; WORLD measured slower here). Pinocchio is used header-only: its algorithms
 * are compiled in this file with the same flags as the sbms core.
 *
 * Before timing, every model is checked: at all benchmark states, H*, c* and the
 * zero-momentum twist, and c* at a given random twist, must agree with sbms's to a
 * relative 1e-12 (max |difference| / max |entry|), or nothing is timed. --check prints
 * the comparison for the first states.
 *
 * Exit status: 0 on success, 1 if the check failed, 2 for bad arguments or a bad model.
 */
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include <Eigen/Cholesky>
#include <Eigen/Core>

#include "pinocchio/algorithm/crba.hpp"
#include "pinocchio/algorithm/kinematics.hpp"
#include "pinocchio/algorithm/rnea.hpp"
#include "pinocchio/multibody.hpp"

extern "C" {
#include "sbms/dyn.h"
#include "sbms/model.h"
#include "sbms_model_json.h"
}

#include "bench_common.h"

#define PROG "pinocchio-bench"

#ifndef BENCH_CRBA_CONVENTION
#define BENCH_CRBA_CONVENTION pin::Convention::LOCAL
#endif

#ifndef BENCH_CXXFLAGS
#define BENCH_CXXFLAGS "unknown"
#endif

volatile double bench_sink;

namespace {

namespace pin = pinocchio;

const double CHECK_TOL = 1e-12;
const int NFIG = 5;
const char *const fig_key[NFIG] = {"eval", "kin", "crba", "nle", "schur"};
const char *const fig_what[NFIG] = {
    "crba + LLT(M_bb) + Schur H* + zero-momentum twist + nonLinearEffects + reduced c*",
    "forwardKinematics (q)",
    "crba: full (6+n) mass matrix",
    "nonLinearEffects at the zero-momentum velocity",
    "the Eigen part of eval: LLT(M_bb), H*, zero-momentum twist, c* from M and b",
};

typedef Eigen::Matrix<double, 6, 1> Vec6;
typedef Eigen::Matrix<double, 6, 6> Mat6;
typedef Eigen::Matrix<double, 6, Eigen::Dynamic, 0, 6, SBMS_MAX_DOF> Mat6N;
typedef Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, SBMS_MAX_DOF, SBMS_MAX_DOF> MatNN;
typedef Eigen::Matrix<double, Eigen::Dynamic, 1, 0, SBMS_MAX_DOF, 1> VecN;

/* Preallocated workspace and outputs of one reduced evaluation (no heap in the loop). */
struct Reduced {
    Eigen::LLT<Mat6, Eigen::Upper> llt;  // M_bb = U^T U
    Mat6N X;                             // U^-T M_bq
    MatNN Hstar;                         // H*
    VecN cstar;                          // c*
    Vec6 twist;                          // [v0; w0] of zero total momentum
    Vec6 y;                              // U^-T b_b
    Eigen::VectorXd v;                   // [twist; qd]
    explicit Reduced(int n) : X(6, n), Hstar(n, n), cstar(n), v(6 + n) {}
};

/*
 * H* from data.M after crba (only its upper triangle is set). Small dynamic-size Eigen
 * products are written as lazy (coefficient-wise) products, which are the fastest
 * form at these sizes.
 */
void schur_mass(const Eigen::MatrixXd &M, int n, Reduced &r)
{
    r.llt.compute(M.topLeftCorner<6, 6>());
    r.X = M.topRightCorner(6, n);
    r.llt.matrixL().solveInPlace(r.X);
    r.Hstar = M.bottomRightCorner(n, n).selfadjointView<Eigen::Upper>();
    r.Hstar -= r.X.transpose().lazyProduct(r.X);
}

/* the base twist of zero total momentum: M_bb nu_b = -M_bq qd */
void zero_momentum_twist(const Eigen::MatrixXd &M, const VecN &qd, Reduced &r)
{
    r.twist = -(M.topRightCorner(6, qd.size()).lazyProduct(qd));
    r.llt.solveInPlace(r.twist);
}

/* c* = b_q - X^T U^-T b_b from the full bias b (data.nle) */
void schur_bias(const Eigen::VectorXd &nle, int n, Reduced &r)
{
    r.y = nle.head<6>();
    r.llt.matrixL().solveInPlace(r.y);
    r.cstar = nle.tail(n) - r.X.transpose().lazyProduct(r.y);
}

/* the whole computation at (q, qd), zero total momentum */
inline void reduced_eval(const pin::Model &pm, pin::Data &pd, const Eigen::VectorXd &q,
                         const VecN &qd, Reduced &r)
{
    const int n = static_cast<int>(qd.size());
    pin::crba(pm, pd, q, BENCH_CRBA_CONVENTION);
    schur_mass(pd.M, n, r);
    zero_momentum_twist(pd.M, qd, r);
    r.v.head<6>() = r.twist;
    r.v.tail(n) = qd;
    pin::nonLinearEffects(pm, pd, q, r.v);
    schur_bias(pd.nle, n, r);
}

Eigen::Vector3d vec3(const sbms_real v[3])
{
    return Eigen::Vector3d((double)v[0], (double)v[1], (double)v[2]);
}

Eigen::Matrix3d mat3(const sbms_real a[9])
{
    Eigen::Matrix3d m;
    for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) {
            m(r, c) = (double)a[3 * r + c];
        }
    }
    return m;
}

/* the sbms model as a Pinocchio model (see the top of this file); joints: what was used */
pin::Model build_model(const sbms_model_t &m, bool aligned, std::string &joints)
{
    pin::Model pm;
    pm.gravity.setZero();
    pin::JointIndex parent = pm.addJoint(0, pin::JointModelFreeFlyer(), pin::SE3::Identity(), "base");
    pm.appendBodyToJoint(parent, pin::Inertia(m.body_mass[0], Eigen::Vector3d::Zero(), mat3(m.body_inertia[0])),
                         pin::SE3::Identity());
    joints = "FreeFlyer";
    Eigen::Vector3d offset = vec3(m.body_b[0]); /* parent joint frame -> this joint */
    for (int j = 0; j < m.n; ++j) {
        const Eigen::Vector3d k = vec3(m.joint_axis[j]); /* unit (the loader normalized it) */
        const pin::SE3 placement(Eigen::Matrix3d::Identity(), offset);
        const std::string name = "joint" + std::to_string(j + 1);
        pin::JointIndex idx;
        if (aligned && k == Eigen::Vector3d::UnitX()) {
            idx = pm.addJoint(parent, pin::JointModelRX(), placement, name);
            joints += ",RX";
        } else if (aligned && k == Eigen::Vector3d::UnitY()) {
            idx = pm.addJoint(parent, pin::JointModelRY(), placement, name);
            joints += ",RY";
        } else if (aligned && k == Eigen::Vector3d::UnitZ()) {
            idx = pm.addJoint(parent, pin::JointModelRZ(), placement, name);
            joints += ",RZ";
        } else {
            idx = pm.addJoint(parent, pin::JointModelRevoluteUnaligned(k), placement, name);
            joints += ",RevoluteUnaligned";
        }
        pm.appendBodyToJoint(idx, pin::Inertia(m.body_mass[j + 1], vec3(m.body_a[j + 1]),
                                               mat3(m.body_inertia[j + 1])),
                             pin::SE3::Identity());
        offset = vec3(m.body_a[j + 1]) + vec3(m.body_b[j + 1]);
        parent = idx;
    }
    return pm;
}

/* One model: both descriptions, the states in both forms, results. */
struct BenchModel {
    const char *path = nullptr;
    sbms_model_t model;
    pin::Model pm;
    std::string joints;
    bench_points_t pts;
    std::vector<Eigen::VectorXd> q;   // Pinocchio configurations (7 + n)
    std::vector<VecN> qd;             // joint rates
    std::vector<Eigen::VectorXd> v;   // zero-momentum velocities [nu_b; qd] (for "nle")
    std::vector<Eigen::MatrixXd> M;   // crba's M (for "schur")
    std::vector<Eigen::VectorXd> b;   // nonLinearEffects at v (for "schur")
    std::vector<Vec6> twist_given;    // random base twists for the check
    double err_H = 0, err_c = 0, err_twist = 0, err_c_given = 0; // check: relative errors
    bench_stats_t fig[NFIG];
};

/* the states as Pinocchio vectors, with a random base pose per state */
void make_states(BenchModel &bm)
{
    bench_ranges_t rg;
    const int n = bm.model.n;
    uint64_t s = BENCH_SEED ^ UINT64_C(0x0123456789abcdef); /* base poses and twists only */
    bench_ranges_from_model(&rg, &bm.model);
    bench_points_make(&bm.pts, &rg);
    bm.q.assign(BENCH_NPTS, Eigen::VectorXd(7 + n));
    bm.qd.assign(BENCH_NPTS, VecN(n));
    bm.v.assign(BENCH_NPTS, Eigen::VectorXd(6 + n));
    bm.M.assign(BENCH_NPTS, Eigen::MatrixXd(6 + n, 6 + n));
    bm.b.assign(BENCH_NPTS, Eigen::VectorXd(6 + n));
    bm.twist_given.assign(BENCH_NPTS, Vec6());
    for (int p = 0; p < BENCH_NPTS; ++p) {
        Eigen::Vector4d quat;
        for (int k = 0; k < 3; ++k) {
            bm.q[p][k] = bench_rand_uniform(&s, -1.0, 1.0);
        }
        for (int k = 0; k < 4; ++k) {
            quat[k] = bench_rand_uniform(&s, -1.0, 1.0);
        }
        bm.q[p].segment<4>(3) = quat.normalized(); /* (x, y, z, w) */
        for (int k = 0; k < 6; ++k) {
            bm.twist_given[p][k] = bench_rand_uniform(&s, -0.5, 0.5);
        }
        for (int j = 0; j < n; ++j) {
            bm.q[p][7 + j] = bm.pts.q[p][j];
            bm.qd[p][j] = bm.pts.qd[p][j];
        }
    }
}

double rel_err(const double *a, const double *b, int count)
{
    double d = 0, s = 0;
    for (int i = 0; i < count; ++i) {
        d = std::max(d, std::fabs(a[i] - b[i]));
        s = std::max(s, std::fabs(b[i]));
    }
    return d / (s > 0 ? s : 1.0);
}

/*
 * Compares with sbms at every state: H*, c* and the twist at zero momentum, and c* at a
 * given twist. Prints the first `verbose` states. Returns 0 if all agree to CHECK_TOL.
 */
int check_model(BenchModel &bm, int verbose, bool quiet)
{
    const int n = bm.model.n;
    pin::Data pd(bm.pm);
    Reduced r(n);
    static sbms_dyn_ws_t ws;
    sbms_real q[SBMS_MAX_DOF], qd[SBMS_MAX_DOF], tw[6];
    double a[SBMS_MAX_DOF * SBMS_MAX_DOF], b[SBMS_MAX_DOF * SBMS_MAX_DOF];

    bm.err_H = bm.err_c = bm.err_twist = bm.err_c_given = 0;
    for (int p = 0; p < BENCH_NPTS; ++p) {
        for (int j = 0; j < n; ++j) {
            q[j] = (sbms_real)bm.pts.q[p][j];
            qd[j] = (sbms_real)bm.pts.qd[p][j];
        }
        /* zero total momentum */
        if (sbms_dyn_eval(&bm.model, q, qd, NULL, &ws) != SBMS_OK) {
            std::fprintf(stderr, PROG ": %s: sbms_dyn_eval failed at state %d\n", bm.path, p);
            return -1;
        }
        reduced_eval(bm.pm, pd, bm.q[p], bm.qd[p], r);
        bm.v[p] = r.v;
        bm.M[p] = pd.M;
        bm.b[p] = pd.nle;
        for (int i = 0; i < n; ++i) {
            for (int j = 0; j < n; ++j) {
                a[i * n + j] = r.Hstar(i, j);
                b[i * n + j] = (double)ws.mass.Hstar[i][j];
            }
        }
        bm.err_H = std::max(bm.err_H, rel_err(a, b, n * n));
        for (int j = 0; j < n; ++j) {
            a[j] = r.cstar[j];
            b[j] = (double)ws.bias.cstar[j];
        }
        bm.err_c = std::max(bm.err_c, rel_err(a, b, n));
        for (int k = 0; k < 6; ++k) {
            a[k] = r.twist[k];
            b[k] = (double)ws.bias.base_twist[k];
        }
        bm.err_twist = std::max(bm.err_twist, rel_err(a, b, 6));
        if (p < verbose) {
            std::printf("%s state %d\n  q  =", bm.model.name, p);
            for (int j = 0; j < n; ++j) std::printf(" %+.6f", bm.pts.q[p][j]);
            std::printf("\n  qd =");
            for (int j = 0; j < n; ++j) std::printf(" %+.6f", bm.pts.qd[p][j]);
            std::printf("\n  H* row 0   sbms:");
            for (int j = 0; j < n; ++j) std::printf(" %+.15e", (double)ws.mass.Hstar[0][j]);
            std::printf("\n  H* row 0   pin :");
            for (int j = 0; j < n; ++j) std::printf(" %+.15e", r.Hstar(0, j));
            std::printf("\n  H* diag    sbms:");
            for (int j = 0; j < n; ++j) std::printf(" %+.15e", (double)ws.mass.Hstar[j][j]);
            std::printf("\n  H* diag    pin :");
            for (int j = 0; j < n; ++j) std::printf(" %+.15e", r.Hstar(j, j));
            std::printf("\n  c*         sbms:");
            for (int j = 0; j < n; ++j) std::printf(" %+.15e", (double)ws.bias.cstar[j]);
            std::printf("\n  c*         pin :");
            for (int j = 0; j < n; ++j) std::printf(" %+.15e", r.cstar[j]);
            std::printf("\n  [v0; w0]   sbms:");
            for (int k = 0; k < 6; ++k) std::printf(" %+.15e", (double)ws.bias.base_twist[k]);
            std::printf("\n  [v0; w0]   pin :");
            for (int k = 0; k < 6; ++k) std::printf(" %+.15e", r.twist[k]);
            std::printf("\n");
        }

        /* a given base twist: c* only (H* does not depend on it) */
        for (int k = 0; k < 6; ++k) {
            tw[k] = (sbms_real)bm.twist_given[p][k];
        }
        if (sbms_dyn_eval(&bm.model, q, qd, tw, &ws) != SBMS_OK) {
            std::fprintf(stderr, PROG ": %s: sbms_dyn_eval failed at state %d\n", bm.path, p);
            return -1;
        }
        r.v.head<6>() = bm.twist_given[p];
        r.v.tail(n) = bm.qd[p];
        pin::nonLinearEffects(bm.pm, pd, bm.q[p], r.v);
        schur_bias(pd.nle, n, r);
        for (int j = 0; j < n; ++j) {
            a[j] = r.cstar[j];
            b[j] = (double)ws.bias.cstar[j];
        }
        bm.err_c_given = std::max(bm.err_c_given, rel_err(a, b, n));
    }
    const bool ok = bm.err_H <= CHECK_TOL && bm.err_c <= CHECK_TOL && bm.err_twist <= CHECK_TOL
                    && bm.err_c_given <= CHECK_TOL;
    if (ok && quiet) {
        return 0;
    }
    std::fprintf(ok ? stdout : stderr,
                 "%s: check %s at %d states (joints %s): relative max |pin - sbms|: H* %.2e, c* %.2e, "
                 "zero-momentum twist %.2e, c* at a given twist %.2e (tolerance %.0e)\n",
                 bm.model.name, ok ? "passed" : "FAILED", BENCH_NPTS, bm.joints.c_str(), bm.err_H,
                 bm.err_c, bm.err_twist, bm.err_c_given, CHECK_TOL);
    return ok ? 0 : -1;
}

void run_model(BenchModel &bm, bench_cfg_t *cfg)
{
    const int n = bm.model.n;
    const pin::Model &pm = bm.pm;
    pin::Data pd(pm);
    Reduced r(n);
    const std::vector<Eigen::VectorXd> &q = bm.q;
    const std::vector<VecN> &qd = bm.qd;
    const std::vector<Eigen::VectorXd> &v = bm.v;
    const std::vector<Eigen::MatrixXd> &M = bm.M;
    const std::vector<Eigen::VectorXd> &b = bm.b;
    char label[64];

    if (cfg->count_reps == 0) {
        BENCH_TIME(&bm.fig[0], cfg, i, reduced_eval(pm, pd, q[i], qd[i], r);
                   bench_sink += r.cstar[0] + r.Hstar(n - 1, n - 1));
        BENCH_TIME(&bm.fig[1], cfg, i, pin::forwardKinematics(pm, pd, q[i]);
                   bench_sink += pd.oMi[n + 1].translation()[0]);
        BENCH_TIME(&bm.fig[2], cfg, i, pin::crba(pm, pd, q[i], BENCH_CRBA_CONVENTION); bench_sink += pd.M(n + 5, n + 5));
        BENCH_TIME(&bm.fig[3], cfg, i, pin::nonLinearEffects(pm, pd, q[i], v[i]);
                   bench_sink += pd.nle[n + 5]);
        BENCH_TIME(&bm.fig[4], cfg, i, schur_mass(M[i], n, r); zero_momentum_twist(M[i], qd[i], r);
                   schur_bias(b[i], n, r); bench_sink += r.cstar[0] + r.Hstar(n - 1, n - 1));
    } else {
#define LABEL(fig) (std::snprintf(label, sizeof label, "%.31s/%.24s", bm.model.name, (fig)), label)
        BENCH_COUNT(cfg, LABEL("loop"), i, bench_sink += qd[i][n - 1]);
        BENCH_COUNT(cfg, LABEL("eval"), i, reduced_eval(pm, pd, q[i], qd[i], r);
                    bench_sink += r.cstar[0] + r.Hstar(n - 1, n - 1));
        BENCH_COUNT(cfg, LABEL("kin"), i, pin::forwardKinematics(pm, pd, q[i]);
                    bench_sink += pd.oMi[n + 1].translation()[0]);
        BENCH_COUNT(cfg, LABEL("crba"), i, pin::crba(pm, pd, q[i], BENCH_CRBA_CONVENTION); bench_sink += pd.M(n + 5, n + 5));
        BENCH_COUNT(cfg, LABEL("nle"), i, pin::nonLinearEffects(pm, pd, q[i], v[i]);
                    bench_sink += pd.nle[n + 5]);
        BENCH_COUNT(cfg, LABEL("schur"), i, schur_mass(M[i], n, r); zero_momentum_twist(M[i], qd[i], r);
                    schur_bias(b[i], n, r); bench_sink += r.cstar[0] + r.Hstar(n - 1, n - 1));
#undef LABEL
    }
}

int write_json(const char *path, const bench_cfg_t *cfg, const std::vector<BenchModel> &models)
{
    char cpu[128];
    FILE *out = std::fopen(path, "w");
    if (out == nullptr) {
        std::perror(path);
        return -1;
    }
    bench_cpu_name(cpu, sizeof cpu);
    std::fprintf(out, "{\n  \"program\": \"pinocchio-bench\",\n  \"library\": \"pinocchio %s\",\n",
                 PINOCCHIO_VERSION);
    std::fprintf(out, "  \"eigen\": \"%d.%d.%d\",\n", EIGEN_WORLD_VERSION, EIGEN_MAJOR_VERSION,
                 EIGEN_MINOR_VERSION);
    std::fprintf(out, "  \"compiler\": ");
    bench_json_str(out, "g++ " __VERSION__);
    std::fprintf(out, ",\n  \"cflags\": ");
    bench_json_str(out, BENCH_CXXFLAGS);
    std::fprintf(out, ",\n  \"cpu\": ");
    bench_json_str(out, cpu);
    std::fprintf(out,
                 ",\n  \"clock\": \"CLOCK_MONOTONIC\",\n  \"states\": %d,\n  \"seed\": %llu,\n"
                 "  \"batches\": %d,\n  \"batch_ms\": %.3f,\n  \"check_tolerance\": %.0e,\n"
                 "  \"models\": [\n",
                 BENCH_NPTS, (unsigned long long)BENCH_SEED, cfg->batches, cfg->batch_ns * 1e-6,
                 CHECK_TOL);
    for (size_t k = 0; k < models.size(); ++k) {
        const BenchModel &bm = models[k];
        std::fprintf(out, "    {\"name\": ");
        bench_json_str(out, bm.model.name);
        std::fprintf(out, ", \"file\": ");
        bench_json_str(out, bm.path);
        std::fprintf(out, ", \"n\": %d, \"joints\": ", bm.model.n);
        bench_json_str(out, bm.joints.c_str());
        std::fprintf(out,
                     ",\n     \"check\": {\"passed\": true, \"states\": %d, \"rel_err_Hstar\": %.3e, "
                     "\"rel_err_cstar\": %.3e, \"rel_err_twist\": %.3e, \"rel_err_cstar_given_twist\": "
                     "%.3e},\n     \"figures\": {\n",
                     BENCH_NPTS, bm.err_H, bm.err_c, bm.err_twist, bm.err_c_given);
        for (int f = 0; f < NFIG; ++f) {
            bench_json_figure(out, fig_key[f], fig_what[f], &bm.fig[f], f == NFIG - 1);
        }
        std::fprintf(out, "    }}%s\n", k + 1 == models.size() ? "" : ",");
    }
    std::fprintf(out, "  ]\n}\n");
    if (std::fclose(out) != 0) {
        std::perror(path);
        return -1;
    }
    return 0;
}

void usage(FILE *f)
{
    std::fprintf(f,
                 "usage: " PROG " [--check] [--unaligned] [--batches N] [--batch-ms X] [--count N]\n"
                 "                       [--out FILE] [--quiet] MODEL.json...\n"
                 "Checks Pinocchio's reduced H* and c* against sbms's, then times them like\n"
                 "sbms-bench. --check: print the comparison for the first states and stop.\n"
                 "--unaligned: RevoluteUnaligned for every joint.\n");
}

} // namespace

int main(int argc, char **argv)
{
    bench_cfg_t cfg;
    const char *out_path = nullptr;
    int quiet = 0;
    bool check_only = false, aligned = true;
    std::vector<char *> args;
    char err[256];

    /* own options first, the shared ones after */
    args.push_back(argv[0]);
    for (int i = 1; i < argc; ++i) {
        if (std::strcmp(argv[i], "--check") == 0) {
            check_only = true;
        } else if (std::strcmp(argv[i], "--unaligned") == 0) {
            aligned = false;
        } else if (std::strcmp(argv[i], "-h") == 0 || std::strcmp(argv[i], "--help") == 0) {
            usage(stdout);
            return 0;
        } else {
            args.push_back(argv[i]);
        }
    }
    const int nargs = static_cast<int>(args.size());
    const int first = bench_parse_common(nargs, args.data(), &cfg, &out_path, &quiet, PROG);
    if (first < 0 || first >= nargs) {
        usage(stderr);
        return 2;
    }

    std::vector<BenchModel> models(static_cast<size_t>(nargs - first));
    for (size_t k = 0; k < models.size(); ++k) {
        BenchModel &bm = models[k];
        bm.path = args[static_cast<size_t>(first) + k];
        if (sbms_model_json_load(bm.path, &bm.model, err, sizeof err) != 0) {
            std::fprintf(stderr, PROG ": %s: %s\n", bm.path, err);
            return 2;
        }
        bm.pm = build_model(bm.model, aligned, bm.joints);
        make_states(bm);
        if (check_model(bm, check_only ? 2 : 0, quiet != 0) != 0) {
            return 1;
        }
    }
    if (check_only) {
        return 0;
    }

    for (BenchModel &bm : models) {
        run_model(bm, &cfg);
    }
    if (cfg.count_reps > 0) {
        return 0;
    }
    if (!quiet) {
        std::printf("\nPinocchio %s, ns per evaluation (%d batches, %d states, %s)\n\n",
                    PINOCCHIO_VERSION, cfg.batches, BENCH_NPTS, BENCH_CXXFLAGS);
        bench_md_header(stdout);
        for (const BenchModel &bm : models) {
            for (int f = 0; f < NFIG; ++f) {
                bench_md_row(stdout, bm.model.name, bm.model.n, fig_key[f], &bm.fig[f]);
            }
        }
        std::fflush(stdout);
    }
    if (out_path != nullptr && write_json(out_path, &cfg, models) != 0) {
        return 2;
    }
    return 0;
}
