// Pinocchio C++ rigid-body sequence per robot: the peer of the `rbd_sequence` rows of
// dcmwalk-bench-robots (src/bin/dcmwalk-bench-robots.rs). For each robot of the spec file:
// kinematics with velocities, CRBA, nonlinear effects, CoM and its Jacobian, the centroidal map
// and its time variation, the two feet's Jacobians and classical bias accelerations — timed per
// call over seeded random states inside the joint limits (the states differ from the Rust side's,
// the work does not: none of these kernels branches on the state).
//
// Usage: pin_robots --spec P --out P [--reps N] [--warmup N]
// Spec file (written by harness/bench_peers.py pin-robots), one robot per line, whitespace-separated:
//   NAME URDF R_FRAME R_PARENT X Y Z L_FRAME L_PARENT X Y Z
// A foot whose PARENT is "-" is a frame of the URDF itself; otherwise it is added as an operational
// frame on the body PARENT at the offset (X, Y, Z) m, as the robot description's `[[extra_frames]]`.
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
#include <cstdlib>
#include <exception>
#include <fstream>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace pin = pinocchio;

namespace {

struct Foot {
  std::string frame, parent;
  double x = 0, y = 0, z = 0;
};

struct RobotSpec {
  std::string name, urdf;
  std::array<Foot, 2> feet;
};

std::vector<RobotSpec> read_spec(const std::string &path) {
  std::ifstream f(path);
  if (!f) throw std::runtime_error("cannot read spec file " + path);
  std::vector<RobotSpec> out;
  std::string line;
  int n = 0;
  while (std::getline(f, line)) {
    ++n;
    if (line.empty() || line[0] == '#') continue;
    std::istringstream is(line);
    RobotSpec r;
    is >> r.name >> r.urdf;
    for (auto &ft : r.feet) is >> ft.frame >> ft.parent >> ft.x >> ft.y >> ft.z;
    if (!is) throw std::runtime_error(path + ":" + std::to_string(n) + ": expected 12 fields");
    out.push_back(r);
  }
  if (out.empty()) throw std::runtime_error(path + ": no robot");
  return out;
}

pin::FrameIndex foot_frame(pin::Model &model, const Foot &ft) {
  if (ft.parent == "-") {
    if (!model.existFrame(ft.frame)) throw std::runtime_error("frame not in model: " + ft.frame);
    return model.getFrameId(ft.frame);
  }
  if (!model.existFrame(ft.parent, pin::BODY))
    throw std::runtime_error("parent body not in model: " + ft.parent);
  const pin::FrameIndex parent = model.getFrameId(ft.parent, pin::BODY);
  const pin::Frame &pf = model.frames[parent];
  const pin::SE3 offset(Eigen::Matrix3d::Identity(), Eigen::Vector3d(ft.x, ft.y, ft.z));
  return model.addFrame(pin::Frame(ft.frame, pf.parentJoint, parent, pf.placement * offset, pin::OP_FRAME));
}

struct Row {
  std::string robot;
  int nv = 0;
  peers::Stats seq;
};

Row bench_robot(const RobotSpec &spec, size_t reps, size_t warmup) {
  pin::Model model;
  pin::urdf::buildModel(spec.urdf, pin::JointModelFreeFlyer(), model);
  std::array<pin::FrameIndex, 2> fid{};
  for (size_t k = 0; k < 2; ++k) fid[k] = foot_frame(model, spec.feet[k]);
  pin::Data data(model);

  // Seeded states: the base in a 0.5 m box with any orientation, joints inside their limits
  // (clamped to ±3 rad), velocities uniform in ±0.5 m/s, ±2 rad/s (base), ±3 rad/s (joints).
  std::mt19937_64 rng(20261215);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Eigen::VectorXd lo = model.lowerPositionLimit, hi = model.upperPositionLimit;
  lo.head<3>().setConstant(-0.5);
  hi.head<3>().setConstant(0.5);
  for (int k = 7; k < model.nq; ++k) {
    lo[k] = std::max(lo[k], -3.0);
    hi[k] = std::min(hi[k], 3.0);
  }
  constexpr size_t kStates = 64;
  std::vector<Eigen::VectorXd> qs, vs;
  for (size_t s = 0; s < kStates; ++s) {
    Eigen::VectorXd q(model.nq);
    for (int k = 0; k < model.nq; ++k) q[k] = lo[k] + (hi[k] - lo[k]) * 0.5 * (u(rng) + 1.0);
    Eigen::Vector4d quat(u(rng), u(rng), u(rng), u(rng));
    q.segment<4>(3) = quat.normalized();
    Eigen::VectorXd v(model.nv);
    for (int k = 0; k < model.nv; ++k) v[k] = (k < 3 ? 0.5 : k < 6 ? 2.0 : 3.0) * u(rng);
    qs.push_back(q);
    vs.push_back(v);
  }
  const Eigen::VectorXd a0 = Eigen::VectorXd::Zero(model.nv);
  std::array<pin::Data::Matrix6x, 2> jac;
  for (auto &j : jac) j = pin::Data::Matrix6x::Zero(6, model.nv);
  std::array<pin::Motion, 2> acc;
  const auto lwa = pin::LOCAL_WORLD_ALIGNED;

  // The calls as a user who avoids repeated passes writes them (as pin_kernels' `tick_reuse`,
  // plus the CoM Jacobian and without the hands).
  auto call = [&](size_t i) {
    const auto &q = qs[i];
    const auto &v = vs[i];
    pin::forwardKinematics(model, data, q, v, a0);
    pin::computeJointJacobians(model, data);
    for (size_t k = 0; k < 2; ++k) {
      pin::getFrameJacobian(model, data, fid[k], lwa, jac[k]);
      acc[k] = pin::getFrameClassicalAcceleration(model, data, fid[k], lwa);
    }
    pin::crba(model, data, q);
    pin::nonLinearEffects(model, data, q, v);
    pin::jacobianCenterOfMass(model, data, q);
    pin::dccrba(model, data, q, v);
  };
  Row r;
  r.robot = spec.name;
  r.nv = model.nv;
  r.seq = peers::time_calls("rbd_sequence", kStates, reps, warmup, call);
  return r;
}

}  // namespace

int main(int argc, char **argv) try {
  std::string spec_path, out = "out/bench/pinocchio_robots.json";
  size_t reps = 20000, warmup = 2000;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) throw std::runtime_error("missing value after " + a);
      return argv[++i];
    };
    if (a == "--spec") spec_path = next();
    else if (a == "--out") out = next();
    else if (a == "--reps") reps = std::stoul(next());
    else if (a == "--warmup") warmup = std::stoul(next());
    else throw std::runtime_error("unknown option " + a + " (expected --spec --out --reps --warmup)");
  }
  if (spec_path.empty()) throw std::runtime_error("--spec is required");
  if (reps == 0) throw std::runtime_error("--reps must be > 0");

  std::vector<Row> rows;
  for (const auto &spec : read_spec(spec_path)) rows.push_back(bench_robot(spec, reps, warmup));

  peers::print_header("Pinocchio " PINOCCHIO_VERSION " C++ rigid-body sequence per robot, " +
                      std::to_string(reps) + " calls each");
  std::string js = "{\n \"format\": \"dcmwalk-bench-peer/1\",\n \"peer\": \"pinocchio-cpp\",\n";
  js += " \"pinocchio_version\": \"" PINOCCHIO_VERSION "\",\n \"reps\": " + std::to_string(reps) +
        ",\n \"rows\": [\n";
  for (size_t k = 0; k < rows.size(); ++k) {
    peers::Stats s = rows[k].seq;
    s.name = rows[k].robot;
    peers::print_row(s);
    js += "  {\"robot\": \"" + rows[k].robot + "\", \"nv\": " + std::to_string(rows[k].nv) +
          ", \"rbd_sequence\": " + peers::stats_json(rows[k].seq) + "}" +
          (k + 1 < rows.size() ? ",\n" : "\n");
  }
  js += " ]\n}\n";
  peers::write_text(out, js);
  std::printf("wrote %s\n", out.c_str());
  return 0;
} catch (const std::exception &e) {
  std::fprintf(stderr, "pin_robots: %s\n", e.what());
  return 1;
}
