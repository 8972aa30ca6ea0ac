// Pinocchio C++ rigid-body kernels on HOAP-2 (free flyer, nv 26), timed per call over the
// recorded states (out/bench/states.json). Output: out/bench/pinocchio_kernels.json + a table.
// The peer of the Rust criterion benches (benches/rbd.rs); see benches/peers/README.md.
#include "common.hpp"

#include <pinocchio/algorithm/center-of-mass.hpp>
#include <pinocchio/algorithm/centroidal.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/parsers/urdf.hpp>

#include <array>
#include <cstdio>
#include <exception>
#include <string>
#include <vector>

namespace pin = pinocchio;

static const std::array<const char *, 4> kFrames = {"r_sole", "l_sole", "r_hand_ee", "l_hand_ee"};

int main(int argc, char **argv) try {
  const peers::Options opt = peers::parse_options(argc, argv, "out/bench/pinocchio_kernels.json");
  pin::Model model;
  pin::urdf::buildModel(opt.model, pin::JointModelFreeFlyer(), model);
  pin::Data data(model);
  const peers::StatesFile sf = peers::read_states(opt.states, model.nq, model.nv);
  const auto &st = sf.states;
  const size_t ns = st.size();

  std::array<pin::FrameIndex, 4> fid{};
  for (size_t k = 0; k < kFrames.size(); ++k) {
    if (!model.existFrame(kFrames[k], pin::BODY))
      throw std::runtime_error(std::string("frame not in model: ") + kFrames[k]);
    fid[k] = model.getFrameId(kFrames[k], pin::BODY);
  }
  const Eigen::VectorXd a0 = Eigen::VectorXd::Zero(model.nv);
  std::array<pin::Data::Matrix6x, 4> jac;
  for (auto &j : jac) j = pin::Data::Matrix6x::Zero(6, model.nv);
  std::array<pin::Motion, 4> acc;
  const auto lwa = pin::LOCAL_WORLD_ALIGNED;

  auto frame_jacobians = [&]() {
    for (size_t k = 0; k < 4; ++k) pin::getFrameJacobian(model, data, fid[k], lwa, jac[k]);
  };
  auto frame_accelerations = [&]() {
    for (size_t k = 0; k < 4; ++k) acc[k] = pin::getFrameClassicalAcceleration(model, data, fid[k], lwa);
  };

  std::vector<peers::Stats> rows;
  auto run = [&](const std::string &name, auto &&f) {
    rows.push_back(peers::time_calls(name, ns, opt.reps, opt.warmup, f));
  };
  run("timer_overhead", [&](size_t) {});
  run("fk_q", [&](size_t i) { pin::forwardKinematics(model, data, st[i].q); });
  run("fk_qv", [&](size_t i) { pin::forwardKinematics(model, data, st[i].q, st[i].v); });
  run("fk_qva", [&](size_t i) { pin::forwardKinematics(model, data, st[i].q, st[i].v, st[i].a); });
  run("frame_jacobians_4", [&](size_t i) {
    pin::computeJointJacobians(model, data, st[i].q);
    frame_jacobians();
  });
  run("fk_qva_classical_acc_4", [&](size_t i) {
    pin::forwardKinematics(model, data, st[i].q, st[i].v, a0);
    frame_accelerations();
  });
  run("crba", [&](size_t i) { pin::crba(model, data, st[i].q); });
  run("rnea", [&](size_t i) { pin::rnea(model, data, st[i].q, st[i].v, st[i].a); });
  run("nle", [&](size_t i) { pin::nonLinearEffects(model, data, st[i].q, st[i].v); });
  run("ccrba", [&](size_t i) { pin::ccrba(model, data, st[i].q, st[i].v); });
  // dccrba, not computeCentroidalMapTimeVariation: in Pinocchio 4.1 the latter reads a stale
  // data.vcom[0] (it never computes it), so its Ȧ_G angular rows are wrong unless
  // centerOfMass(q, v) ran on the same state before (Ȧ_G v is unaffected only if vcom is current).
  run("dccrba", [&](size_t i) { pin::dccrba(model, data, st[i].q, st[i].v); });
  run("com_qv", [&](size_t i) { pin::centerOfMass(model, data, st[i].q, st[i].v); });
  // The per-tick set of a whole-body controller, each call as a user would write it.
  run("tick", [&](size_t i) {
    const auto &q = st[i].q;
    const auto &v = st[i].v;
    pin::forwardKinematics(model, data, q, v, a0);
    pin::computeJointJacobians(model, data, q);
    frame_jacobians();
    frame_accelerations();
    pin::crba(model, data, q);
    pin::nonLinearEffects(model, data, q, v);
    pin::ccrba(model, data, q, v);
    pin::dccrba(model, data, q, v);
    pin::centerOfMass(model, data, q, v);
  });
  // Same outputs with the redundant work removed: Jacobians from the FK placements, A_G with
  // Ȧ_G in one call, CoM and its velocity from that call (data.com[0], hg.linear / total mass;
  // dccrba does not set data.mass[0]).
  run("tick_reuse", [&](size_t i) {
    const auto &q = st[i].q;
    const auto &v = st[i].v;
    pin::forwardKinematics(model, data, q, v, a0);
    pin::computeJointJacobians(model, data);
    frame_jacobians();
    frame_accelerations();
    pin::crba(model, data, q);
    pin::nonLinearEffects(model, data, q, v);
    pin::dccrba(model, data, q, v);
  });

  peers::print_header("Pinocchio " PINOCCHIO_VERSION " C++ kernels, HOAP-2 free flyer (nv " +
                      std::to_string(model.nv) + "), " + std::to_string(ns) + " states, " +
                      std::to_string(opt.reps) + " calls each");
  for (const auto &r : rows) peers::print_row(r);

  std::string js = "{\n \"format\": \"dcmwalk-bench-peer/1\",\n \"peer\": \"pinocchio-cpp\",\n";
  js += " \"pinocchio_version\": \"" PINOCCHIO_VERSION "\",\n";
  js += " \"eigen_version\": \"" + std::to_string(EIGEN_WORLD_VERSION) + "." +
        std::to_string(EIGEN_MAJOR_VERSION) + "." + std::to_string(EIGEN_MINOR_VERSION) + "\",\n";
  js += " \"model\": \"" + opt.model + "\", \"nv\": " + std::to_string(model.nv) +
        ", \"states\": " + std::to_string(ns) + ", \"seed\": " + std::to_string(sf.seed) +
        ", \"reps\": " + std::to_string(opt.reps) + ",\n \"kernels\": [\n";
  for (size_t k = 0; k < rows.size(); ++k)
    js += "  " + peers::stats_json(rows[k]) + (k + 1 < rows.size() ? ",\n" : "\n");
  js += " ]\n}\n";
  peers::write_text(opt.out, js);
  std::printf("wrote %s\n", opt.out.c_str());

  if (!opt.dump.empty()) {
    // Outputs for state 0, so a test can compare them with Pinocchio's Python bindings.
    const auto &q = st[0].q;
    const auto &v = st[0].v;
    const auto &a = st[0].a;
    std::string d = "{\n";
    pin::forwardKinematics(model, data, q, v, a0);
    pin::computeJointJacobians(model, data, q);
    frame_jacobians();
    frame_accelerations();
    for (size_t k = 0; k < 4; ++k) {
      d += " \"jac_" + std::string(kFrames[k]) + "\": " + peers::json_mat(jac[k]) + ",\n";
      d += " \"jdv_" + std::string(kFrames[k]) + "\": " + peers::json_vec(acc[k].toVector()) + ",\n";
    }
    pin::crba(model, data, q);
    Eigen::MatrixXd m = data.M;
    m.triangularView<Eigen::StrictlyLower>() = m.transpose().triangularView<Eigen::StrictlyLower>();
    d += " \"M\": " + peers::json_mat(m) + ",\n";
    d += " \"nle\": " + peers::json_vec(pin::nonLinearEffects(model, data, q, v)) + ",\n";
    d += " \"rnea\": " + peers::json_vec(pin::rnea(model, data, q, v, a)) + ",\n";
    pin::dccrba(model, data, q, v);
    d += " \"Ag\": " + peers::json_mat(data.Ag) + ",\n";
    d += " \"dAg\": " + peers::json_mat(data.dAg) + ",\n";
    pin::centerOfMass(model, data, q, v);
    d += " \"com\": " + peers::json_vec(data.com[0]) + ",\n";
    d += " \"vcom\": " + peers::json_vec(data.vcom[0]) + "\n}\n";
    peers::write_text(opt.dump, d);
  }
  return 0;
} catch (const std::exception &e) {
  std::fprintf(stderr, "pin_kernels: %s\n", e.what());
  return 1;
}
