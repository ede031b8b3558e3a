/* Forward dynamics per call, side by side in one program: flexjoint's serial arm (fj_arm_forward, csrc/dyn/
 * fj_serial.c, the ABA) against Pinocchio's pinocchio::aba in C++ (docs/serial.md §4).
 *
 *   usage: pin_aba MODEL.txt [n_states = 1000] [passes = 50] [rounds = 7]
 *
 * MODEL.txt comes from bench/export_arm.py: flexjoint's arm (the fj_arm arrays Python fills) and Pinocchio's model
 * built by its Python binding from the same URDF (buildReducedModel for locked joints), each joint's type, axis,
 * parent, placement and inertia. The pin wheel ships no urdfdom headers, so the C++ URDF parser is not used: the
 * pinocchio::Model is rebuilt here with Model::addJoint and Model::appendBodyToJoint.
 *
 * n_states random states (q uniform in [-pi, pi], q_dot in [-2, 2] rad/s, tau in [-20, 20] N m; fixed seed) are
 * drawn once; both libraries must give the same q_ddot on every state to 1e-9 (max |difference| / max(1, |q_ddot|)),
 * else the program exits with status 1. Then each round times `passes` sweeps over the states for each library in
 * turn (std::chrono::steady_clock around the sweeps only); the best round of each is reported in ns per call, and
 * the ratio flexjoint / Pinocchio. Wall time on a shared machine is noisy: the best of the rounds is the least
 * disturbed. Timed: fj_arm_forward with the ABA (the arm's default) and with CRBA + Cholesky, and pinocchio::aba in
 * both its conventions (LOCAL, the default, and WORLD); the ratio is taken against Pinocchio's faster one. Output:
 *
 *   panda: max |q_ddot flexjoint - q_ddot Pinocchio| / max(1, |q_ddot|) over 1000 states: 2.94e-13
 *   panda: n = 7, 1000 states x 50 passes, best of 7 rounds [ns per call]: flexjoint ABA 627.1, CRBA+Cholesky 911.1;
 *          Pinocchio aba LOCAL 1837.4, WORLD ...; ratio ABA / Pinocchio 0.34     (one line)
 *
 * Built by `make pin-bench` (Makefile) with g++ and these flags, every one needed for this reason:
 *   -std=c++17        Pinocchio 4's headers use C++17 (if constexpr, std::optional)
 *   -O3               the optimisation level of flexjoint's core (CMakeLists.txt FJ_COPTS), for both libraries
 *   -fno-math-errno   as flexjoint's core: sin/cos/sqrt need not set errno (no -ffast-math in either)
 *   -DNDEBUG          Release: Eigen's and Pinocchio's run-time assertions (argument size checks) off
 *   -DBOOST_MPL_LIMIT_LIST_SIZE=30 -DBOOST_MPL_LIMIT_VECTOR_SIZE=30 -DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS
 *   -DBOOST_FUSION_INVOKE_MAX_ARITY=12
 *                     the compile definitions of Pinocchio's CMake target pinocchio::pinocchio_headers
 *                     (lib/cmake/pinocchio/pinocchioTargets.cmake): its joint variant has more than Boost.MPL's
 *                     default 20 types, and its visitors take up to 12 arguments
 *   -isystem $(CMEEL)/include   Pinocchio's and Boost's headers from the pin wheel (cmeel.prefix in site-packages);
 *                     -isystem keeps their warnings out of ours
 *   -isystem /usr/include/eigen3   Eigen's headers from Debian's libeigen3-dev
 *   -Icsrc/dyn        flexjoint's public header fj_dyn.h (fj_arm, fj_arm_init, fj_arm_forward)
 *   -Lbuild/bench -lflexjoint -Wl,-rpath,...   link the same shared core Python loads, found at run time
 * Pinocchio is used header-only (its templates instantiated here with these flags, the way its own benchmarks
 * build); no Pinocchio or Boost library is linked. Neither side gets -march=native: both run baseline x86-64. */
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <pinocchio/multibody.hpp>
#include <pinocchio/multibody/joint.hpp>
#include <pinocchio/algorithm/aba.hpp>

extern "C" {
#include "fj_dyn.h"
}

namespace {

[[noreturn]] void die(const std::string &msg) {
    std::fprintf(stderr, "pin_aba: %s\n", msg.c_str());
    std::exit(2);
}

struct Reader {
    std::ifstream in;
    std::string path;
    explicit Reader(const std::string &p) : in(p), path(p) {
        if (!in) die("cannot open " + p);
    }
    std::string line(const std::string &key) {  // next line, which must start with key
        std::string l;
        if (!std::getline(in, l) || l.compare(0, key.size(), key) != 0)
            die(path + ": expected a line starting with '" + key + "', got '" + l + "'");
        return l.substr(key.size());
    }
    std::vector<double> nums(const std::string &key, size_t count) {
        std::istringstream s(line(key));
        std::vector<double> v(count);
        for (auto &x : v)
            if (!(s >> x)) die(path + ": too few numbers after '" + key + "'");
        return v;
    }
};

struct Models {
    std::string robot;
    int n = 0;
    fj_arm arm{};
    pinocchio::Model model;
};

Models load(const std::string &path) {
    Reader r(path);
    Models m;
    m.robot = r.line("robot ");
    m.n = static_cast<int>(r.nums("n", 1)[0]);
    if (m.n < 1 || m.n > FJ_MAX_JOINTS) die(path + ": n out of range");
    const int n = m.n;
    fj_arm &a = m.arm;
    a.kind = FJ_ARM_SERIAL;
    a.n = n;
    a.algo = FJ_SERIAL_ABA;
    a.eps_c = r.nums("eps_c", 1)[0];
    const auto g = r.nums("gravity", 3);
    std::copy(g.begin(), g.end(), a.gravity);
    r.line("fj ");
    for (int i = 0; i < n; ++i) {
        const auto v = r.nums("", 9 + 3 + 3 + 1 + 3 + 6);
        std::copy(v.begin(), v.begin() + 9, a.R0[i]);
        std::copy(v.begin() + 9, v.begin() + 12, a.p0[i]);
        std::copy(v.begin() + 12, v.begin() + 15, a.axis[i]);
        a.mass[i] = v[15];
        std::copy(v.begin() + 16, v.begin() + 19, a.com[i]);
        std::copy(v.begin() + 19, v.begin() + 25, a.inertia[i]);
    }
    fj_error err{};
    if (fj_arm_init(&a, &err) != FJ_OK) die(path + ": fj_arm_init: " + err.field);

    const auto pg = r.nums("gravity", 3);
    m.model.gravity.linear(Eigen::Vector3d(pg[0], pg[1], pg[2]));
    r.line("pin ");
    for (int j = 1; j <= n; ++j) {
        std::istringstream s(r.line(""));
        std::string type;
        double x[3 + 1 + 9 + 3 + 1 + 3 + 6];
        s >> type;
        for (auto &v : x)
            if (!(s >> v)) die(path + ": pin joint " + std::to_string(j) + ": too few numbers");
        Eigen::Matrix3d R;
        R << x[4], x[5], x[6], x[7], x[8], x[9], x[10], x[11], x[12];
        const pinocchio::SE3 placement(R, Eigen::Vector3d(x[13], x[14], x[15]));
        const auto parent = static_cast<pinocchio::JointIndex>(x[3]);
        const std::string name = "j" + std::to_string(j);
        pinocchio::JointIndex id;
        if (type == "RX") id = m.model.addJoint(parent, pinocchio::JointModelRX(), placement, name);
        else if (type == "RY") id = m.model.addJoint(parent, pinocchio::JointModelRY(), placement, name);
        else if (type == "RZ") id = m.model.addJoint(parent, pinocchio::JointModelRZ(), placement, name);
        else if (type == "RU")
            id = m.model.addJoint(parent, pinocchio::JointModelRevoluteUnaligned(x[0], x[1], x[2]), placement, name);
        else die(path + ": pin joint type '" + type + "' (must be RX, RY, RZ or RU)");
        Eigen::Matrix3d I;
        I << x[20], x[21], x[22], x[21], x[23], x[24], x[22], x[24], x[25];
        m.model.appendBodyToJoint(id, pinocchio::Inertia(x[16], Eigen::Vector3d(x[17], x[18], x[19]), I));
    }
    if (m.model.nv != n) die(path + ": Pinocchio's model has nv != n");
    return m;
}

using clk = std::chrono::steady_clock;

}  // namespace

int main(int argc, char **argv) {
    if (argc < 2) die("usage: pin_aba MODEL.txt [n_states = 1000] [passes = 50] [rounds = 7]");
    const int n_states = argc > 2 ? std::atoi(argv[2]) : 1000;
    const int passes = argc > 3 ? std::atoi(argv[3]) : 50;
    const int rounds = argc > 4 ? std::atoi(argv[4]) : 7;
    if (n_states < 1 || passes < 1 || rounds < 1) die("n_states, passes and rounds must be >= 1");
    Models m = load(argv[1]);
    const int n = m.n;
    pinocchio::Data data(m.model);

    // the states, rows (q, q_dot, tau) for flexjoint and the same numbers as Eigen vectors for Pinocchio
    std::mt19937_64 rng(1);
    std::uniform_real_distribution<double> uq(-M_PI, M_PI), uv(-2.0, 2.0), ut(-20.0, 20.0);
    std::vector<double> rows(static_cast<size_t>(n_states) * 3 * n);
    std::vector<Eigen::VectorXd> Q(n_states), V(n_states), T(n_states);
    for (int k = 0; k < n_states; ++k) {
        double *r = &rows[static_cast<size_t>(k) * 3 * n];
        for (int i = 0; i < n; ++i) r[i] = uq(rng);
        for (int i = 0; i < n; ++i) r[n + i] = uv(rng);
        for (int i = 0; i < n; ++i) r[2 * n + i] = ut(rng);
        Q[k] = Eigen::Map<Eigen::VectorXd>(r, n);
        V[k] = Eigen::Map<Eigen::VectorXd>(r + n, n);
        T[k] = Eigen::Map<Eigen::VectorXd>(r + 2 * n, n);
    }

    // the same q_ddot from both, on every state
    double worst = 0.0;
    for (int k = 0; k < n_states; ++k) {
        const double *r = &rows[static_cast<size_t>(k) * 3 * n];
        double qdd[FJ_MAX_JOINTS];
        if (fj_arm_forward(&m.arm, r, r + n, r + 2 * n, qdd) != FJ_OK) die("fj_arm_forward failed");
        for (auto conv : {pinocchio::Convention::LOCAL, pinocchio::Convention::WORLD}) {
            const Eigen::VectorXd &a = pinocchio::aba(m.model, data, Q[k], V[k], T[k], conv);
            for (int i = 0; i < n; ++i)
                worst = std::max(worst, std::fabs(qdd[i] - a[i]) / std::max(1.0, std::fabs(a[i])));
        }
    }
    std::printf("%s: max |q_ddot flexjoint - q_ddot Pinocchio| / max(1, |q_ddot|) over %d states: %.2e%s\n",
                m.robot.c_str(), n_states, worst, worst <= 1e-9 ? "" : " > 1e-9: FAIL");
    if (!(worst <= 1e-9)) return 1;

    // timing: rounds alternate between the libraries so that both see the same machine load
    const int algos[2] = {FJ_SERIAL_ABA, FJ_SERIAL_CRBA};
    const pinocchio::Convention convs[2] = {pinocchio::Convention::LOCAL, pinocchio::Convention::WORLD};
    double best_fj[2] = {1e300, 1e300}, best_pin[2] = {1e300, 1e300}, sink = 0.0;
    const double calls = static_cast<double>(n_states) * passes;
    for (int round = 0; round < rounds; ++round) {
        for (int al = 0; al < 2; ++al) {
            m.arm.algo = algos[al];
            double qdd[FJ_MAX_JOINTS];
            const auto t0 = clk::now();
            for (int p = 0; p < passes; ++p)
                for (int k = 0; k < n_states; ++k) {
                    const double *r = &rows[static_cast<size_t>(k) * 3 * n];
                    fj_arm_forward(&m.arm, r, r + n, r + 2 * n, qdd);
                    sink += qdd[n - 1];
                }
            best_fj[al] = std::min(best_fj[al], std::chrono::duration<double>(clk::now() - t0).count());
        }
        for (int c = 0; c < 2; ++c) {
            const auto t0 = clk::now();
            for (int p = 0; p < passes; ++p)
                for (int k = 0; k < n_states; ++k)
                    sink += pinocchio::aba(m.model, data, Q[k], V[k], T[k], convs[c])[n - 1];
            best_pin[c] = std::min(best_pin[c], std::chrono::duration<double>(clk::now() - t0).count());
        }
    }
    m.arm.algo = FJ_SERIAL_ABA;
    const double ns_aba = best_fj[0] / calls * 1e9, ns_crba = best_fj[1] / calls * 1e9,
                 ns_local = best_pin[0] / calls * 1e9, ns_world = best_pin[1] / calls * 1e9;
    // the ratio against Pinocchio's faster convention: the comparison least favourable to flexjoint
    std::printf("%s: n = %d, %d states x %d passes, best of %d rounds [ns per call]: flexjoint ABA %.1f, "
                "CRBA+Cholesky %.1f; Pinocchio aba LOCAL %.1f, WORLD %.1f; ratio ABA / Pinocchio %.2f\n",
                m.robot.c_str(), n, n_states, passes, rounds, ns_aba, ns_crba, ns_local, ns_world,
                ns_aba / std::min(ns_local, ns_world));
    std::fflush(stdout);  // the results first, then the checksum that keeps the timed calls from being optimised away
    std::fprintf(stderr, "(checksum %.6e)\n", sink);
    return 0;
}
