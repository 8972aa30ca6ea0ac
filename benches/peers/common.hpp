// Shared helpers of the peer benchmarks: states file, per-call timing statistics, JSON output.
// Format of the states file: benches/peers/README.md (written by harness/bench_peers.py gen-states).
#pragma once

#include <Eigen/Core>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <string>
#include <vector>

namespace peers {

/// One recorded state in Pinocchio coordinates (free flyer; v, a in the base frame).
struct PinState {
  Eigen::VectorXd q, v, a;
};

/// The states file: Pinocchio joint order and the states.
struct StatesFile {
  std::vector<std::string> pin_joint_names;
  std::vector<PinState> states;
  uint64_t seed = 0;
};

/// Reads `path` (format dcmwalk-bench-states/1); throws std::runtime_error naming the cause.
StatesFile read_states(const std::string &path, int nq, int nv);

/// Per-call timing summary in nanoseconds.
struct Stats {
  std::string name;
  size_t samples = 0;
  double median_ns = 0, p99_ns = 0, p999_ns = 0, mean_ns = 0, min_ns = 0, max_ns = 0;
};

/// Summary of `ns` (sorted in place).
Stats summarize(const std::string &name, std::vector<double> &ns);

inline double now_ns() {
  return static_cast<double>(std::chrono::duration_cast<std::chrono::nanoseconds>(
                                 std::chrono::steady_clock::now().time_since_epoch())
                                 .count());
}

/// Times `reps` calls of `f(i)` with `i` cycling over `n_states`, after `warmup` untimed calls.
template <class F>
Stats time_calls(const std::string &name, size_t n_states, size_t reps, size_t warmup, F &&f) {
  for (size_t k = 0; k < warmup; ++k) f(k % n_states);
  std::vector<double> ns(reps);
  for (size_t k = 0; k < reps; ++k) {
    const double t0 = now_ns();
    f(k % n_states);
    ns[k] = now_ns() - t0;
  }
  return summarize(name, ns);
}

/// JSON object text of a Stats (µs-free: all fields in ns).
std::string stats_json(const Stats &s);

/// Prints a table row (µs, 3 decimals).
void print_row(const Stats &s);
void print_header(const std::string &title);

/// Writes `text` to `path`, creating parent directories; throws on failure.
void write_text(const std::string &path, const std::string &text);

/// JSON array text of a vector / of a row-major matrix.
std::string json_vec(const Eigen::Ref<const Eigen::VectorXd> &v);
std::string json_mat(const Eigen::Ref<const Eigen::MatrixXd> &m);

/// Command-line options shared by the binaries: --states P --out P --reps N --warmup N --dump P --model P.
struct Options {
  std::string states = "out/bench/states.json";
  std::string model = "models/hoap2.urdf";
  std::string out;
  std::string dump;
  size_t reps = 50000;
  size_t warmup = 2000;
};
Options parse_options(int argc, char **argv, const std::string &default_out);

}  // namespace peers
