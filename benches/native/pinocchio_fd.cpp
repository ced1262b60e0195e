// Pinocchio's forward dynamics in C++ on given states, timed (benches/compare.py builds and runs
// this; a development benchmark, not part of the package).
//
//   pinocchio_fd MODEL.bin IN.bin OUT.bin N REPEATS
//
// MODEL.bin: the knee-locked model, saved by pinocchio's Python `Model.saveToBinary` (loading it
// here keeps every Eigen type compiled with this file's flags: the wheel's URDF parser is built
// for a baseline CPU, and handing its Model to AVX-compiled code breaks Eigen's alignment).
// IN.bin (float64): N rows of the model's q (11), v (10), tau (10). OUT.bin: N rows of ABA's v̇ (10), then N rows of
// CRBA + nonLinearEffects + Cholesky's (10). Prints the best per-state time over REPEATS passes
// through the N states, µs, of each: "aba <µs> crba_nle_cholesky <µs>".
#include <pinocchio/algorithm/aba.hpp>
#include <pinocchio/algorithm/cholesky.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/serialization.hpp>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <vector>

namespace pin = pinocchio;

int main(int argc, char** argv) {
  if (argc != 6) {
    std::cerr << "usage: pinocchio_fd MODEL.bin IN.bin OUT.bin N REPEATS\n";
    return 2;
  }
  const long n = std::atol(argv[4]);
  const int repeats = std::atoi(argv[5]);
  pin::Model model;
  model.loadFromBinary(argv[1]);
  pin::Data data(model);

  std::ifstream in(argv[2], std::ios::binary);
  std::vector<double> buf(n * 31);
  in.read(reinterpret_cast<char*>(buf.data()), static_cast<std::streamsize>(buf.size() * sizeof(double)));
  if (!in) {
    std::cerr << "short input\n";
    return 2;
  }

  std::vector<Eigen::VectorXd> q(n), v(n), tau(n);
  for (long i = 0; i < n; ++i) {
    const double* row = buf.data() + i * 31;
    q[i] = Eigen::Map<const Eigen::VectorXd>(row, 11);
    v[i] = Eigen::Map<const Eigen::VectorXd>(row + 11, 10);
    tau[i] = Eigen::Map<const Eigen::VectorXd>(row + 21, 10);
  }
  std::vector<Eigen::VectorXd> out_aba(n), out_chol(n);
  Eigen::VectorXd rhs(10);
  using clock = std::chrono::steady_clock;
  double best_aba = 1e30, best_chol = 1e30;
  for (int r = 0; r < repeats; ++r) {
    auto t0 = clock::now();
    for (long i = 0; i < n; ++i) {
      out_aba[i] = pin::aba(model, data, q[i], v[i], tau[i]);
    }
    auto t1 = clock::now();
    for (long i = 0; i < n; ++i) {
      pin::crba(model, data, q[i]);
      const Eigen::VectorXd& nle = pin::nonLinearEffects(model, data, q[i], v[i]);
      pin::cholesky::decompose(model, data);
      rhs = tau[i] - nle;
      pin::cholesky::solve(model, data, rhs);
      out_chol[i] = rhs;
    }
    auto t2 = clock::now();
    best_aba = std::min(best_aba, std::chrono::duration<double, std::micro>(t1 - t0).count() / n);
    best_chol = std::min(best_chol, std::chrono::duration<double, std::micro>(t2 - t1).count() / n);
  }
  std::ofstream out(argv[3], std::ios::binary);
  for (const auto* set : {&out_aba, &out_chol}) {
    for (const auto& a : *set) {
      out.write(reinterpret_cast<const char*>(a.data()), 10 * sizeof(double));
    }
  }
  std::printf("aba %.6f crba_nle_cholesky %.6f\n", best_aba, best_chol);
  return 0;
}
