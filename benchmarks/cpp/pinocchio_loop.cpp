// The compiled ceiling: the bare loop of benchmarks/simulate_panda.py written in C++ over Pinocchio's C++ API.
//
// No Python anywhere in the loop: the same sampled-data run as ``bare_loop`` (one RK4 step per control
// period with the torque held, 4 aba per step), the same law (computed torque through rnea plus the
// robot's joint damping B qd, or PD + gravity), the same torque clipping and the same logging of q, qd
// and u into preallocated arrays. benchmarks/run_all.py compiles it, writes its input file and checks
// that it computes the trajectory of the Python loop before quoting its speed.
//
//     pinocchio_loop INPUT [--dump FILE]
//
// INPUT is a text file of "key value..." lines (written by run_all.py):
//
//     urdf PATH                     the robot description
//     lock JOINT VALUE              a joint locked at VALUE (repeatable; buildReducedModel)
//     gravity GX GY GZ              [m/s^2]
//     armature A1 .. An             rotor inertias on the diagonal of M
//     damping B1 .. Bn              viscous damping B's diagonal [N m s/rad] (all zero: undamped)
//     limits L1 .. Ln               torque limits [N m] (inf: none)
//     q0 Q1 .. Qn                   initial pose (qd0 = 0)
//     amplitude A1 .. An            reference q_j(t) = offset_j + A_j sin(2 pi f_j t)
//     frequency F1 .. Fn            [Hz]
//     offset C1 .. Cn
//     law computed-torque OMEGA     qdd_des - OMEGA^2 e - 2 OMEGA edot through rnea (+ B qd)
//     law pd-gravity KP1..KPn KD1..KDn
//     period T                      control period [s]
//     t_final TF                    [s]
//     repeats R                     timed runs; the median and the best are printed
//     warmup W                      untimed runs before them (optional, default 0)
//
// Without TL_HEADER_ONLY the model is read from the URDF and the given joints are locked (Pinocchio's
// parsers and its precompiled algorithms from the wheel's libpinocchio_parsers/_default, the code the
// Python bindings call). With -DTL_HEADER_ONLY no library is linked: the model comes from "joint"
// lines instead (see below) and rnea/aba are compiled here from Pinocchio's headers, so that
// -march=native reaches them. (The wheel's libraries are built for the baseline x86-64 ISA: code built
// with -march=native, or only -mavx, crashed in buildModel when linked with them, an ABI mismatch of
// the Eigen types they share; so the linked build keeps the baseline ISA.)
//
//     joint TYPE PARENT R11..R33 PX PY PZ MASS CX CY CZ I11..I33
//         one line per joint, in order: TYPE 0..5 = RX RY RZ PX PY PZ, PARENT its parent's index
//         (0: the universe), the joint placement in its parent (rotation row-major, translation) and
//         the joint's total inertia (mass, centre of mass, rotational inertia about it, row-major)
//
// Prints "key value..." lines: nv, repeats, seconds (each timed run), median_s, best_s, steps,
// steps_per_s (from the median), best_steps_per_s, final_q, checksum. --dump FILE writes the logs of
// the first run as raw float64 in the machine's byte order: q (K x n), then qd (K x n), then u (K x n),
// K = t_final / T + 1.

#include <pinocchio/multibody.hpp>
#include <pinocchio/algorithm/aba.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pinocchio/algorithm/model.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#ifndef TL_HEADER_ONLY
#include <pinocchio/parsers/urdf.hpp>
#endif

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <limits>
#include <map>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace {

using Eigen::VectorXd;
using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

struct Input {
  std::string urdf;
  std::vector<std::pair<std::string, double>> locks;
  std::vector<std::vector<double>> joints;
  std::map<std::string, std::vector<std::string>> fields;

  std::vector<double> numbers(const std::string& key) const {
    auto it = fields.find(key);
    if (it == fields.end()) throw std::runtime_error("input: missing key '" + key + "'");
    std::vector<double> out;
    for (const auto& word : it->second) out.push_back(std::stod(word));  // stod reads "inf"
    return out;
  }
  VectorXd vector(const std::string& key, Eigen::Index n) const {
    std::vector<double> x = numbers(key);
    if (static_cast<Eigen::Index>(x.size()) != n)
      throw std::runtime_error("input: '" + key + "' has " + std::to_string(x.size()) + " numbers, expected " +
                               std::to_string(n));
    return Eigen::Map<VectorXd>(x.data(), n);
  }
  double scalar(const std::string& key) const {
    std::vector<double> x = numbers(key);
    if (x.size() != 1) throw std::runtime_error("input: '" + key + "' expects one number");
    return x[0];
  }
};

Input read_input(const char* path) {
  std::ifstream file(path);
  if (!file) throw std::runtime_error(std::string("cannot open input file ") + path);
  Input in;
  std::string line;
  while (std::getline(file, line)) {
    std::istringstream words(line);
    std::string key, word;
    if (!(words >> key) || key[0] == '#') continue;
    std::vector<std::string> rest;
    while (words >> word) rest.push_back(word);
    if (key == "urdf") {
      if (rest.size() != 1) throw std::runtime_error("input: urdf expects one path (no spaces)");
      in.urdf = rest[0];
    } else if (key == "joint") {
      std::vector<double> x;
      for (const auto& w : rest) x.push_back(std::stod(w));
      in.joints.push_back(x);
    } else if (key == "lock") {
      if (rest.size() != 2) throw std::runtime_error("input: lock expects JOINT VALUE");
      in.locks.emplace_back(rest[0], std::stod(rest[1]));
    } else {
      in.fields[key] = rest;
    }
  }
  return in;
}

struct Run {
  double seconds;
  VectorXd q_final;
};

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2 && !(argc == 4 && std::string(argv[2]) == "--dump")) {
    std::cerr << "usage: " << argv[0] << " INPUT [--dump FILE]\n";
    return 2;
  }
  try {
    const Input in = read_input(argv[1]);

    pinocchio::Model model;
#ifdef TL_HEADER_ONLY
    if (in.joints.empty()) throw std::runtime_error("built header-only (TL_HEADER_ONLY): the input needs 'joint' lines");
    for (const std::vector<double>& x : in.joints) {
      // type parent R (9, row-major) p (3) mass lever (3) inertia about the centre of mass (9, row-major)
      if (x.size() != 27) throw std::runtime_error("input: joint expects TYPE and 26 numbers");
      const int type = static_cast<int>(x[0]);
      const auto parent = static_cast<pinocchio::JointIndex>(x[1]);
      Eigen::Matrix3d R, I;
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) R(r, c) = x[2 + 3 * r + c], I(r, c) = x[18 + 3 * r + c];
      const pinocchio::SE3 placement(R, Eigen::Vector3d(x[11], x[12], x[13]));
      const pinocchio::Inertia inertia(x[14], Eigen::Vector3d(x[15], x[16], x[17]), pinocchio::Symmetric3(I));
      const std::string name = "joint" + std::to_string(model.njoints);
      pinocchio::JointIndex id;
      switch (type) {
        case 0: id = model.addJoint(parent, pinocchio::JointModelRX(), placement, name); break;
        case 1: id = model.addJoint(parent, pinocchio::JointModelRY(), placement, name); break;
        case 2: id = model.addJoint(parent, pinocchio::JointModelRZ(), placement, name); break;
        case 3: id = model.addJoint(parent, pinocchio::JointModelPX(), placement, name); break;
        case 4: id = model.addJoint(parent, pinocchio::JointModelPY(), placement, name); break;
        case 5: id = model.addJoint(parent, pinocchio::JointModelPZ(), placement, name); break;
        default: throw std::runtime_error("input: joint type must be 0..5 (RX RY RZ PX PY PZ)");
      }
      model.appendBodyToJoint(id, inertia, pinocchio::SE3::Identity());
      model.inertias[id] = inertia;  // exactly the given numbers (appending adds them to a zero inertia)
    }
#else
    if (in.urdf.empty()) throw std::runtime_error("input: missing key 'urdf'");
    pinocchio::Model full;
    pinocchio::urdf::buildModel(in.urdf, full);
    if (in.locks.empty()) {
      model = full;
    } else {
      Eigen::VectorXd q_ref = pinocchio::neutral(full);
      std::vector<pinocchio::JointIndex> locked;
      for (const auto& [name, value] : in.locks) {
        if (!full.existJointName(name)) throw std::runtime_error("lock: no joint named " + name);
        const pinocchio::JointIndex id = full.getJointId(name);
        q_ref[full.joints[id].idx_q()] = value;
        locked.push_back(id);
      }
      pinocchio::buildReducedModel(full, locked, q_ref, model);
    }
#endif
    const Eigen::Index n = model.nv;
    if (model.nq != n) throw std::runtime_error("expected nq == nv (revolute/prismatic joints only)");
    const VectorXd g = in.vector("gravity", 3);
    model.gravity.linear(g);
    model.armature = in.vector("armature", n);
    pinocchio::Data data(model);

    const VectorXd b = in.vector("damping", n);
    const VectorXd limits = in.vector("limits", n);
    const VectorXd q0 = in.vector("q0", n);
    const VectorXd amp = in.vector("amplitude", n);
    const VectorXd freq = in.vector("frequency", n);
    const VectorXd offset = in.vector("offset", n);
    const double T = in.scalar("period");
    const double t_final = in.scalar("t_final");
    const int repeats = static_cast<int>(in.scalar("repeats"));
    const int warmup = in.fields.count("warmup") ? static_cast<int>(in.scalar("warmup")) : 0;
    if (repeats < 1 || warmup < 0) throw std::runtime_error("repeats: expected >= 1, warmup >= 0");

    const auto law_words = in.fields.count("law") ? in.fields.at("law") : std::vector<std::string>{};
    if (law_words.empty()) throw std::runtime_error("input: missing key 'law'");
    const bool computed_torque = law_words[0] == "computed-torque";
    double k0 = 0.0, k1 = 0.0;
    VectorXd KP = VectorXd::Zero(n), KD = VectorXd::Zero(n);
    if (computed_torque) {
      if (law_words.size() != 2) throw std::runtime_error("law computed-torque expects OMEGA");
      const double omega = std::stod(law_words[1]);
      k0 = omega * omega;
      k1 = 2.0 * omega;
    } else if (law_words[0] == "pd-gravity") {
      if (static_cast<Eigen::Index>(law_words.size()) != 1 + 2 * n)
        throw std::runtime_error("law pd-gravity expects n KP then n KD");
      for (Eigen::Index j = 0; j < n; ++j) {
        KP[j] = std::stod(law_words[1 + j]);
        KD[j] = std::stod(law_words[1 + n + j]);
      }
    } else {
      throw std::runtime_error("law: expected computed-torque or pd-gravity, got " + law_words[0]);
    }

    // the reference as torquelab's Sinusoid evaluates it: gain * sin(omega t + phase) + bias, rows q, qd, qdd
    const VectorXd w = 2.0 * M_PI * freq;
    const VectorXd g_q = amp, g_qd = amp.cwiseProduct(w), g_qdd = amp.cwiseProduct(w).cwiseProduct(w);
    const double half_pi = 0.5 * M_PI;

    const bool limited = (limits.array().abs() < std::numeric_limits<double>::infinity()).any();
    const bool damped = (b.array() != 0.0).any();
    const long K = std::lround(t_final / T) + 1;
    const double h = T, h2 = T / 2.0, h6 = T / 6.0;

    RowMatrix q_log(K, n), v_log(K, n), u_log(K, n);
    VectorXd q(n), v(n), u(n), a(n), qr(n), vr(n), ar(n);
    VectorXd a1(n), a2(n), a3(n), a4(n), q2(n), v2(n), q3(n), v3(n), q4(n), v4(n), tau(n);

    auto run_once = [&]() -> Run {
      const auto t0 = std::chrono::steady_clock::now();
      q = q0;
      v.setZero();
      for (long k = 0; k < K; ++k) {
        const double t = static_cast<double>(k) * T;
        for (Eigen::Index j = 0; j < n; ++j) {
          const double wt = w[j] * t;
          qr[j] = g_q[j] * std::sin(wt + 0.0) + offset[j];
          vr[j] = g_qd[j] * std::sin(wt + half_pi);
          ar[j] = g_qdd[j] * std::sin(wt + M_PI);
        }
        if (computed_torque) {
          a.noalias() = ar - k0 * (q - qr) - k1 * (v - vr);
          u = pinocchio::rnea(model, data, q, v, a);
          if (damped) u += b.cwiseProduct(v);
        } else {
          u = -KP.cwiseProduct(q - qr) - KD.cwiseProduct(v - vr) +
              pinocchio::computeGeneralizedGravity(model, data, q);
        }
        if (limited) u = u.cwiseMax(-limits).cwiseMin(limits);
        q_log.row(k) = q.transpose();
        v_log.row(k) = v.transpose();
        u_log.row(k) = u.transpose();
        if (k == K - 1) break;
        if (damped) {
          tau = u - b.cwiseProduct(v);
          a1 = pinocchio::aba(model, data, q, v, tau);
          q2 = q + h2 * v;
          v2 = v + h2 * a1;
          tau = u - b.cwiseProduct(v2);
          a2 = pinocchio::aba(model, data, q2, v2, tau);
          q3 = q + h2 * v2;
          v3 = v + h2 * a2;
          tau = u - b.cwiseProduct(v3);
          a3 = pinocchio::aba(model, data, q3, v3, tau);
          q4 = q + h * v3;
          v4 = v + h * a3;
          tau = u - b.cwiseProduct(v4);
          a4 = pinocchio::aba(model, data, q4, v4, tau);
        } else {
          a1 = pinocchio::aba(model, data, q, v, u);
          q2 = q + h2 * v;
          v2 = v + h2 * a1;
          a2 = pinocchio::aba(model, data, q2, v2, u);
          q3 = q + h2 * v2;
          v3 = v + h2 * a2;
          a3 = pinocchio::aba(model, data, q3, v3, u);
          q4 = q + h * v3;
          v4 = v + h * a3;
          a4 = pinocchio::aba(model, data, q4, v4, u);
        }
        q = q + h6 * (v + 2.0 * (v2 + v3) + v4);
        v = v + h6 * (a1 + 2.0 * (a2 + a3) + a4);
      }
      const auto t1 = std::chrono::steady_clock::now();
      return {std::chrono::duration<double>(t1 - t0).count(), q_log.row(K - 1).transpose()};
    };

    std::vector<double> seconds;
    VectorXd q_final;
    for (int r = 0; r < warmup + repeats; ++r) {
      Run run = run_once();
      if (r >= warmup) seconds.push_back(run.seconds);
      if (r == 0) {
        q_final = run.q_final;
        if (argc == 4) {
          std::ofstream dump(argv[3], std::ios::binary);
          for (const RowMatrix* m : {&q_log, &v_log, &u_log})
            dump.write(reinterpret_cast<const char*>(m->data()), static_cast<std::streamsize>(m->size() * sizeof(double)));
          if (!dump) throw std::runtime_error(std::string("cannot write ") + argv[3]);
        }
      }
    }
    std::vector<double> sorted = seconds;
    std::sort(sorted.begin(), sorted.end());
    const double median = repeats % 2 ? sorted[repeats / 2] : 0.5 * (sorted[repeats / 2 - 1] + sorted[repeats / 2]);
    const long steps = K - 1;
    // a sum over every log, so that no part of the loop's work can be dropped as unused
    const double checksum = q_log.sum() + v_log.sum() + u_log.sum();

    std::printf("nv %ld\nrepeats %d\nseconds", static_cast<long>(n), repeats);
    for (double s : seconds) std::printf(" %.9g", s);
    std::printf("\nmedian_s %.9g\nbest_s %.9g\nsteps %ld\nsteps_per_s %.9g\nbest_steps_per_s %.9g\nfinal_q", median,
                sorted[0], steps, steps / median, steps / sorted[0]);
    for (Eigen::Index j = 0; j < n; ++j) std::printf(" %.17g", q_final[j]);
    std::printf("\nchecksum %.17g\n", checksum);
    return 0;
  } catch (const std::exception& exc) {
    std::cerr << "pinocchio_loop: " << exc.what() << "\n";
    return 1;
  }
}
