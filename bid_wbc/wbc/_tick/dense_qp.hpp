// ProxQP's dense solver (proxsuite::proxqp::dense::QP<double>) behind a header that includes
// Eigen only: dense_qp.cpp is the one translation unit that includes ProxSuite.
#pragma once
#include <memory>
#include <string>

#include <Eigen/Core>

namespace bid_wbc_tick {

std::string proxsuite_version();  // of the headers compiled in

class DenseQp {
 public:
  DenseQp(int n, int n_eq, int n_in);
  ~DenseQp();
  DenseQp(const DenseQp&) = delete;
  DenseQp& operator=(const DenseQp&) = delete;

  // the settings of bid_wbc.wbc.solver.QpSolver (eps_rel 0, the duality gap checked)
  void configure(double eps_abs);
  void set_limits(long max_iter, long max_iter_in);
  void set_cold(bool cold);  // the initial guess of the next solve: cold or the previous result
  void init(const Eigen::MatrixXd& H, const Eigen::VectorXd& g, const Eigen::MatrixXd& A,
            const Eigen::VectorXd& b, const Eigen::MatrixXd& C, const Eigen::VectorXd& l,
            const Eigen::VectorXd& u);
  void update(const Eigen::MatrixXd& H, const Eigen::VectorXd& g, const Eigen::MatrixXd& A,
              const Eigen::VectorXd& b, const Eigen::MatrixXd& C, const Eigen::VectorXd& l,
              const Eigen::VectorXd& u);
  void solve();
  bool solved() const;
  std::string status() const;
  long iterations() const;
  const Eigen::VectorXd& x() const;
  const Eigen::VectorXd& z() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace bid_wbc_tick
