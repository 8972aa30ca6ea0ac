// Peer whole-body controller: TSID-style task-space inverse dynamics as one weighted QP,
// Pinocchio C++ for the rigid-body terms, ProxSuite dense for the solve. Mirrors
// harness/dcmwalk_harness/bench_qp.py (the reference the tests check); formulation in
// benches/peers/README.md. Timed per tick over the recorded states, double and single support.
// Output: out/bench/qp_wbc.json + a table.
#include "common.hpp"

#include <pinocchio/algorithm/center-of-mass.hpp>
#include <pinocchio/algorithm/centroidal.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/parsers/urdf.hpp>
#include <pinocchio/spatial.hpp>

#include <proxsuite/proxqp/dense/dense.hpp>

#include <array>
#include <cmath>
#include <cstdio>
#include <exception>
#include <map>
#include <string>
#include <vector>

namespace pin = pinocchio;
namespace pqp = proxsuite::proxqp;
using Eigen::MatrixXd;
using Eigen::VectorXd;

// Same constants as bench_qp.py.
constexpr double kMu = 1.0;
constexpr double kCopXMin = -0.040, kCopXMax = 0.058, kCopYMin = -0.0315, kCopYMax = 0.0315;
constexpr double kInf = 1e20;
constexpr double kKpCom = 50.0, kKdCom = 10.0, kKAngMomentum = 10.0;
constexpr double kKpBase = 100.0, kKdBase = 20.0;
constexpr double kKpSwing = 100.0, kKdSwing = 20.0;
constexpr double kKpPosture = 25.0, kKdPosture = 10.0;
constexpr double kWMomentum = 1.0, kWBase = 10.0, kWSwing = 10.0, kWPosture = 0.1;
constexpr double kWRegA = 1e-6, kWRegF = 1e-5;
const Eigen::Vector3d kComOffset(0.005, 0.0, 0.0);
const Eigen::Vector3d kSwingLift(0.0, 0.0, 0.01);
constexpr double kEpsAbs = 1e-9;
constexpr double kEpsPrimalInf = 1e-8;  // default 1e-4 gave a false "infeasible" in the Python wheel

static double deg(double x) { return x * M_PI / 180.0; }

/// θ_ref in Pinocchio joint order: the paper's initial posture by joint-name suffix.
static VectorXd posture_ref(const std::vector<std::string> &names) {
  const std::map<std::string, double> ref = {{"hip_pitch", -deg(30)}, {"knee", deg(60)},
                                             {"ankle_pitch", -deg(30)}, {"shoulder_pitch", deg(100)},
                                             {"elbow_pitch", -deg(30)}};
  VectorXd out = VectorXd::Zero(static_cast<Eigen::Index>(names.size()));
  for (size_t i = 0; i < names.size(); ++i) {
    auto it = ref.find(names[i].substr(2));
    if (it != ref.end()) out[static_cast<Eigen::Index>(i)] = it->second;
  }
  return out;
}

/// 9×6 rows with C_loc [f; m]_sole ≤ 0: pyramid sides, f_z ≥ 0, CoP sides.
static Eigen::Matrix<double, 9, 6> contact_rows() {
  Eigen::Matrix<double, 9, 6> c = Eigen::Matrix<double, 9, 6>::Zero();
  c(0, 0) = 1;  c(0, 2) = -kMu;
  c(1, 0) = -1; c(1, 2) = -kMu;
  c(2, 1) = 1;  c(2, 2) = -kMu;
  c(3, 1) = -1; c(3, 2) = -kMu;
  c(4, 2) = -1;
  c(5, 4) = -1; c(5, 2) = -kCopXMax;
  c(6, 4) = 1;  c(6, 2) = kCopXMin;
  c(7, 3) = 1;  c(7, 2) = -kCopYMax;
  c(8, 3) = -1; c(8, 2) = kCopYMin;
  return c;
}

/// Rigid-body terms of one tick (Pinocchio).
struct Terms {
  std::array<pin::Data::Matrix6x, 2> jac;  // r_sole, l_sole, LOCAL_WORLD_ALIGNED
  std::array<Eigen::Matrix<double, 6, 1>, 2> jdv;
  std::array<Eigen::Matrix3d, 2> rot;
  MatrixXd m;
  VectorXd h;
};

struct Problem {
  int nc, n, n_eq, n_in;
  MatrixXd H, A, C;
  VectorXd g, b, l, u;
  Problem(int nc_, int nv)
      : nc(nc_), n(nv + 6 * nc_), n_eq(6 + 6 * nc_), n_in(9 * nc_), H(n, n), A(n_eq, n),
        C(n_in, n), g(n), b(n_eq), l(n_in), u(n_in) {}
};

struct Wbc {
  const pin::Model &model;
  pin::Data data;
  std::array<pin::FrameIndex, 2> fid;
  VectorXd th_ref, a0;
  Terms t;
  Eigen::Matrix<double, 9, 6> c_loc = contact_rows();
  MatrixXd h_aa;
  VectorXd g_a;

  Wbc(const pin::Model &m, const std::vector<std::string> &pin_names)
      : model(m), data(m), th_ref(posture_ref(pin_names)), a0(VectorXd::Zero(m.nv)),
        h_aa(m.nv, m.nv), g_a(m.nv) {
    const char *names[2] = {"r_sole", "l_sole"};
    for (int k = 0; k < 2; ++k) {
      if (!model.existFrame(names[k], pin::BODY))
        throw std::runtime_error(std::string("frame not in model: ") + names[k]);
      fid[k] = model.getFrameId(names[k], pin::BODY);
      t.jac[k] = pin::Data::Matrix6x::Zero(6, m.nv);
    }
    t.m.resize(m.nv, m.nv);
  }

  /// Pinocchio quantities: FK (a = 0), sole Jacobians and J̇v, M, h, A_G, Ȧ_G, CoM velocity.
  void rbd(const VectorXd &q, const VectorXd &v) {
    const auto lwa = pin::LOCAL_WORLD_ALIGNED;
    pin::forwardKinematics(model, data, q, v, a0);
    pin::computeJointJacobians(model, data);
    pin::updateFramePlacements(model, data);
    for (int k = 0; k < 2; ++k) {
      pin::getFrameJacobian(model, data, fid[k], lwa, t.jac[k]);
      t.jdv[k] = pin::getFrameClassicalAcceleration(model, data, fid[k], lwa).toVector();
      t.rot[k] = data.oMf[fid[k]].rotation();
    }
    pin::crba(model, data, q);
    t.m = data.M;
    t.m.triangularView<Eigen::StrictlyLower>() = t.m.transpose().triangularView<Eigen::StrictlyLower>();
    t.h = pin::nonLinearEffects(model, data, q, v);
    pin::dccrba(model, data, q, v);  // Ag, dAg, hg, com[0]
    pin::centerOfMass(model, data, q, v);                       // vcom[0]
  }

  template <class J, class B, class R>
  void add_task(const J &jt, const B &bt, const R &at, double w) {
    h_aa.noalias() += w * jt.transpose() * jt;
    g_a.noalias() += w * jt.transpose() * (bt - at);
  }

  /// Assembles the QP from the terms of rbd(); single support: r_sole stance, l_sole swings.
  void setup(Problem &p, const VectorXd &q, const VectorXd &v) {
    const int nv = model.nv;
    const bool single = p.nc == 1;
    h_aa.setZero();
    g_a.setZero();
    // Centroidal momentum.
    Eigen::Matrix<double, 6, 1> hdot_ref;
    hdot_ref.head<3>() = data.mass[0] * (kKpCom * kComOffset - kKdCom * data.vcom[0]);
    hdot_ref.tail<3>() = -kKAngMomentum * data.hg.angular();
    add_task(data.Ag, data.dAg * v, hdot_ref, kWMomentum);
    // Base orientation to upright: ω̇_w = R a[3:6] (block task, only columns 3..5).
    const Eigen::Matrix3d rot = data.oMi[1].rotation();
    const Eigen::Vector3d e_w = pin::log3(Eigen::Matrix3d(rot.transpose()));
    const Eigen::Vector3d a_base = kKpBase * e_w - kKdBase * (rot * v.segment<3>(3));
    h_aa.block<3, 3>(3, 3).noalias() += kWBase * rot.transpose() * rot;
    g_a.segment<3>(3).noalias() += kWBase * rot.transpose() * (-a_base);
    // Swing sole: lift, hold orientation.
    if (single) {
      const auto &js = t.jac[1];
      const Eigen::Matrix<double, 6, 1> twist = js * v;
      Eigen::Matrix<double, 6, 1> a_ref;
      a_ref.head<3>() = kKpSwing * kSwingLift - kKdSwing * twist.head<3>();
      a_ref.tail<3>() = -kKdSwing * twist.tail<3>();
      add_task(js, t.jdv[1], a_ref, kWSwing);
    }
    // Posture (identity on the joint block).
    const int nj = nv - 6;
    h_aa.bottomRightCorner(nj, nj).diagonal().array() += kWPosture;
    g_a.tail(nj).noalias() -= kWPosture * (kKpPosture * (th_ref - q.tail(nj)) - kKdPosture * v.tail(nj));

    p.H.setZero();
    p.H.topLeftCorner(nv, nv) = h_aa;
    p.H.topLeftCorner(nv, nv).diagonal().array() += kWRegA;
    p.H.bottomRightCorner(6 * p.nc, 6 * p.nc).diagonal().setConstant(kWRegF);
    p.g.setZero();
    p.g.head(nv) = g_a;
    p.A.setZero();
    p.C.setZero();
    p.A.topLeftCorner(6, nv) = t.m.topRows(6);
    p.b.head<6>() = -t.h.head<6>();
    for (int k = 0; k < p.nc; ++k) {
      const int col = nv + 6 * k;
      p.A.block(0, col, 6, 6) = -t.jac[k].leftCols<6>().transpose();
      p.A.block(6 + 6 * k, 0, 6, nv) = t.jac[k];
      p.b.segment<6>(6 + 6 * k) = -t.jdv[k];
      p.C.block<9, 3>(9 * k, col).noalias() = c_loc.leftCols<3>() * t.rot[k].transpose();
      p.C.block<9, 3>(9 * k, col + 3).noalias() = c_loc.rightCols<3>() * t.rot[k].transpose();
    }
    p.l.setConstant(-kInf);
    p.u.setZero();
  }
};

struct Residuals {
  double dyn = 0, contact = 0, ineq = 0;
};

static Residuals residuals(const Problem &p, const VectorXd &x) {
  Residuals r;
  const VectorXd req = p.A * x - p.b;
  r.dyn = req.head<6>().cwiseAbs().maxCoeff();
  r.contact = req.tail(p.n_eq - 6).cwiseAbs().maxCoeff();
  const VectorXd cx = p.C * x;
  r.ineq = std::max(0.0, std::max((cx - p.u).maxCoeff(), (p.l - cx).maxCoeff()));
  return r;
}

int main(int argc, char **argv) try {
  peers::Options opt = peers::parse_options(argc, argv, "out/bench/qp_wbc.json");
  pin::Model model;
  pin::urdf::buildModel(opt.model, pin::JointModelFreeFlyer(), model);
  const peers::StatesFile sf = peers::read_states(opt.states, model.nq, model.nv);
  const auto &st = sf.states;
  const size_t ns = st.size();
  Wbc wbc(model, sf.pin_joint_names);

  std::string js = "{\n \"format\": \"dcmwalk-bench-peer/1\",\n \"peer\": \"tsid-style-qp-cpp\",\n";
  js += " \"pinocchio_version\": \"" PINOCCHIO_VERSION "\", \"proxsuite_version\": \"" PROXSUITE_VERSION "\",\n";
  js += " \"solver\": \"proxsuite dense, init + solve per tick, eps_abs 1e-9, eps_rel 0, eps_primal_inf 1e-8\",\n";
  js += " \"states\": " + std::to_string(ns) + ", \"seed\": " + std::to_string(sf.seed) +
        ", \"reps\": " + std::to_string(opt.reps) + ",\n \"modes\": {\n";
  std::string dump = "{\n";

  const size_t reps = opt.reps;
  for (int nc : {2, 1}) {
    const std::string mode = nc == 2 ? "double_support" : "single_support";
    Problem p(nc, model.nv);
    pqp::dense::QP<double> qp(p.n, p.n_eq, p.n_in);
    qp.settings.eps_abs = kEpsAbs;
    qp.settings.eps_rel = 0.0;
    qp.settings.eps_primal_inf = kEpsPrimalInf;
    qp.settings.verbose = false;
    std::vector<double> t_rbd(reps), t_setup(reps), t_init(reps), t_solve(reps), t_total(reps),
        iters(reps);
    Residuals worst;
    size_t unsolved = 0;
    bool dumped = false;
    const size_t total = opt.warmup + reps;
    for (size_t k = 0; k < total; ++k) {
      const auto &s = st[k % ns];
      const double t0 = peers::now_ns();
      wbc.rbd(s.q, s.v);
      const double t1 = peers::now_ns();
      wbc.setup(p, s.q, s.v);
      const double t2 = peers::now_ns();
      qp.init(p.H, p.g, p.A, p.b, p.C, p.l, p.u);
      const double t2b = peers::now_ns();
      qp.solve();
      const double t3 = peers::now_ns();
      if (k < opt.warmup) continue;
      const size_t i = k - opt.warmup;
      t_rbd[i] = t1 - t0;
      t_setup[i] = t2 - t1;
      t_solve[i] = t3 - t2;
      t_init[i] = t2b - t2;
      t_total[i] = t3 - t0;
      iters[i] = static_cast<double>(qp.results.info.iter);
      if (qp.results.info.status != pqp::QPSolverOutput::PROXQP_SOLVED) ++unsolved;
      if (i < ns) {  // residuals once per state (outside the timed region)
        const Residuals r = residuals(p, qp.results.x);
        worst.dyn = std::max(worst.dyn, r.dyn);
        worst.contact = std::max(worst.contact, r.contact);
        worst.ineq = std::max(worst.ineq, r.ineq);
      }
      if (!dumped && k % ns == 0) {  // state 0: solution and torques for the tests
        dumped = true;
        const VectorXd &x = qp.results.x;
        VectorXd tau = wbc.t.m.bottomRows(model.nv - 6) * x.head(model.nv) + wbc.t.h.tail(model.nv - 6);
        for (int c = 0; c < nc; ++c)
          tau -= wbc.t.jac[c].rightCols(model.nv - 6).transpose() * x.segment<6>(model.nv + 6 * c);
        const Residuals r = residuals(p, x);
        char buf[200];
        std::snprintf(buf, sizeof buf, "\"status_solved\": %s, \"iter\": %lld, \"dyn\": %.3e, "
                      "\"contact\": %.3e, \"ineq\": %.3e",
                      qp.results.info.status == pqp::QPSolverOutput::PROXQP_SOLVED ? "true" : "false",
                      static_cast<long long>(qp.results.info.iter), r.dyn, r.contact, r.ineq);
        dump += " \"" + mode + "\": {\"state\": " + std::to_string(k % ns) + ", " + buf +
                ", \"x\": " + peers::json_vec(x) + ", \"tau\": " + peers::json_vec(tau) + "},\n";
      }
    }
    const peers::Stats s_rbd = peers::summarize("rbd (pinocchio terms)", t_rbd);
    const peers::Stats s_setup = peers::summarize("setup (assemble QP)", t_setup);
    const peers::Stats s_init = peers::summarize("  of which init (Ruiz scaling)", t_init);
    const peers::Stats s_solve = peers::summarize("solve (proxsuite init+solve)", t_solve);
    const peers::Stats s_total = peers::summarize("total per tick", t_total);
    const peers::Stats s_iter = peers::summarize("iterations", iters);
    peers::print_header("TSID-style QP WBC (C++), " + mode + ": n " + std::to_string(p.n) +
                        ", n_eq " + std::to_string(p.n_eq) + ", n_in " + std::to_string(p.n_in) +
                        ", " + std::to_string(reps) + " ticks over " + std::to_string(ns) + " states");
    for (const auto *s : {&s_rbd, &s_setup, &s_solve, &s_init, &s_total}) peers::print_row(*s);
    std::printf("iterations median %.0f, p99 %.0f, max %.0f; unsolved %zu; max residuals: "
                "dynamics base rows %.2e, contact acc %.2e, inequality violation %.2e\n",
                s_iter.median_ns, s_iter.p99_ns, s_iter.max_ns, unsolved, worst.dyn, worst.contact,
                worst.ineq);
    char buf[400];
    std::snprintf(buf, sizeof buf,
                  "\"n\": %d, \"n_eq\": %d, \"n_in\": %d, \"unsolved\": %zu, "
                  "\"iterations\": {\"median\": %.0f, \"p99\": %.0f, \"max\": %.0f},\n"
                  "   \"max_residuals\": {\"dynamics_base_rows\": %.3e, \"contact_acceleration\": "
                  "%.3e, \"inequality_violation\": %.3e},\n",
                  p.n, p.n_eq, p.n_in, unsolved, s_iter.median_ns, s_iter.p99_ns, s_iter.max_ns,
                  worst.dyn, worst.contact, worst.ineq);
    js += "  \"" + mode + "\": {" + buf;
    js += "   \"rbd\": " + peers::stats_json(s_rbd) + ",\n";
    js += "   \"setup\": " + peers::stats_json(s_setup) + ",\n";
    js += "   \"solve\": " + peers::stats_json(s_solve) + ",\n";
    js += "   \"solve_init_part\": " + peers::stats_json(s_init) + ",\n";
    js += "   \"total\": " + peers::stats_json(s_total) + "}" + (nc == 2 ? ",\n" : "\n");
  }
  js += " }\n}\n";
  peers::write_text(opt.out, js);
  std::printf("wrote %s\n", opt.out.c_str());
  if (!opt.dump.empty()) {
    dump.resize(dump.size() - 2);
    peers::write_text(opt.dump, dump + "\n}\n");
  }
  return 0;
} catch (const std::exception &e) {
  std::fprintf(stderr, "qp_wbc: %s\n", e.what());
  return 1;
}
