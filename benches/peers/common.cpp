// Implementation of common.hpp (Boost.JSON, header-only mode, compiled once here).
#include "common.hpp"

#include <boost/json/src.hpp>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace peers {

namespace json = boost::json;

static Eigen::VectorXd to_vec(const json::value &val, int n, const std::string &what) {
  const json::array &arr = val.as_array();
  if (static_cast<int>(arr.size()) != n)
    throw std::runtime_error(what + ": length " + std::to_string(arr.size()) + ", expected " +
                             std::to_string(n));
  Eigen::VectorXd out(n);
  for (int i = 0; i < n; ++i) out[i] = arr[i].to_number<double>();
  return out;
}

StatesFile read_states(const std::string &path, int nq, int nv) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot open states file " + path +
                                    " (run: harness/bench_peers.py gen-states)");
  std::stringstream buf;
  buf << in.rdbuf();
  json::value doc = json::parse(buf.str());
  const json::object &obj = doc.as_object();
  if (!obj.contains("format") || obj.at("format").as_string() != "dcmwalk-bench-states/1")
    throw std::runtime_error(path + ": format is not dcmwalk-bench-states/1");
  StatesFile out;
  out.seed = obj.at("seed").to_number<uint64_t>();
  for (const auto &n : obj.at("pin_joint_names").as_array())
    out.pin_joint_names.emplace_back(n.as_string().c_str());
  size_t k = 0;
  for (const auto &s : obj.at("states").as_array()) {
    const json::object &so = s.as_object();
    const std::string tag = path + ": states[" + std::to_string(k++) + "].";
    out.states.push_back({to_vec(so.at("pin_q"), nq, tag + "pin_q"),
                          to_vec(so.at("pin_v"), nv, tag + "pin_v"),
                          to_vec(so.at("pin_a"), nv, tag + "pin_a")});
  }
  if (out.states.empty()) throw std::runtime_error(path + ": no states");
  return out;
}

Stats summarize(const std::string &name, std::vector<double> &ns) {
  Stats s;
  s.name = name;
  s.samples = ns.size();
  if (ns.empty()) return s;
  std::sort(ns.begin(), ns.end());
  auto pct = [&](double p) {
    size_t i = static_cast<size_t>(std::ceil(p * static_cast<double>(ns.size()))) - 1;
    return ns[std::min(i, ns.size() - 1)];
  };
  double sum = 0;
  for (double x : ns) sum += x;
  s.median_ns = pct(0.5);
  s.p99_ns = pct(0.99);
  s.p999_ns = pct(0.999);
  s.mean_ns = sum / static_cast<double>(ns.size());
  s.min_ns = ns.front();
  s.max_ns = ns.back();
  return s;
}

std::string stats_json(const Stats &s) {
  char buf[512];
  std::snprintf(buf, sizeof buf,
                "{\"name\": \"%s\", \"samples\": %zu, \"median_ns\": %.1f, \"p99_ns\": %.1f, "
                "\"p999_ns\": %.1f, \"mean_ns\": %.1f, \"min_ns\": %.1f, \"max_ns\": %.1f}",
                s.name.c_str(), s.samples, s.median_ns, s.p99_ns, s.p999_ns, s.mean_ns, s.min_ns,
                s.max_ns);
  return buf;
}

void print_header(const std::string &title) {
  std::printf("%s\n%-34s %10s %10s %10s %10s\n", title.c_str(), "kernel", "median µs", "p99 µs",
              "mean µs", "min µs");
}

void print_row(const Stats &s) {
  std::printf("%-34s %10.3f %10.3f %10.3f %10.3f\n", s.name.c_str(), s.median_ns * 1e-3,
              s.p99_ns * 1e-3, s.mean_ns * 1e-3, s.min_ns * 1e-3);
}

void write_text(const std::string &path, const std::string &text) {
  std::filesystem::path p(path);
  if (p.has_parent_path()) std::filesystem::create_directories(p.parent_path());
  std::ofstream out(path);
  if (!out) throw std::runtime_error("cannot write " + path);
  out << text;
}

std::string json_vec(const Eigen::Ref<const Eigen::VectorXd> &v) {
  std::string s = "[";
  char buf[40];
  for (Eigen::Index i = 0; i < v.size(); ++i) {
    std::snprintf(buf, sizeof buf, "%s%.17g", i ? ", " : "", v[i]);
    s += buf;
  }
  return s + "]";
}

std::string json_mat(const Eigen::Ref<const Eigen::MatrixXd> &m) {
  std::string s = "[";
  for (Eigen::Index r = 0; r < m.rows(); ++r) {
    if (r) s += ", ";
    s += json_vec(m.row(r).transpose());
  }
  return s + "]";
}

Options parse_options(int argc, char **argv, const std::string &default_out) {
  Options o;
  o.out = default_out;
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) throw std::runtime_error("option " + a + " needs a value");
      return argv[++i];
    };
    if (a == "--states") o.states = next();
    else if (a == "--model") o.model = next();
    else if (a == "--out") o.out = next();
    else if (a == "--dump") o.dump = next();
    else if (a == "--reps") o.reps = std::stoul(next());
    else if (a == "--warmup") o.warmup = std::stoul(next());
    else throw std::runtime_error("unknown option " + a);
  }
  if (o.reps == 0) throw std::runtime_error("--reps must be > 0");
  return o;
}

}  // namespace peers
