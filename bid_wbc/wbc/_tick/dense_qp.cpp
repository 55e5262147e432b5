// ProxQP's dense solver from its headers, compiled for generic x86-64 (no AVX: the portable
// build that bid_wbc.wbc.proxsuite_build loads for the Python path).
#include "dense_qp.hpp"

#include <proxsuite/proxqp/dense/dense.hpp>

namespace bid_wbc_tick {

namespace pqp = proxsuite::proxqp;

std::string proxsuite_version() { return PROXSUITE_VERSION; }

struct DenseQp::Impl {
  Impl(int n, int n_eq, int n_in) : qp(n, n_eq, n_in), n_in(n_in) {}
  pqp::dense::QP<double> qp;
  int n_in;
};

DenseQp::DenseQp(int n, int n_eq, int n_in) : impl_(new Impl(n, n_eq, n_in)) {}
DenseQp::~DenseQp() = default;

void DenseQp::configure(double eps_abs) {
  auto& s = impl_->qp.settings;
  s.eps_abs = eps_abs;
  s.eps_rel = 0.0;
  s.verbose = false;
  s.check_duality_gap = true;
  s.eps_duality_gap_abs = eps_abs;
  s.eps_duality_gap_rel = 0.0;
  s.initial_guess = pqp::InitialGuessStatus::WARM_START_WITH_PREVIOUS_RESULT;
}

void DenseQp::set_limits(long max_iter, long max_iter_in) {
  impl_->qp.settings.max_iter = max_iter;
  impl_->qp.settings.max_iter_in = max_iter_in;
}

void DenseQp::set_cold(bool cold) {
  impl_->qp.settings.initial_guess =
      cold ? pqp::InitialGuessStatus::EQUALITY_CONSTRAINED_INITIAL_GUESS
           : pqp::InitialGuessStatus::WARM_START_WITH_PREVIOUS_RESULT;
}

using OptMat = proxsuite::optional<pqp::dense::MatRef<double>>;
using OptVec = proxsuite::optional<pqp::dense::VecRef<double>>;

void DenseQp::init(const Eigen::MatrixXd& H, const Eigen::VectorXd& g, const Eigen::MatrixXd& A,
                   const Eigen::VectorXd& b, const Eigen::MatrixXd& C, const Eigen::VectorXd& l,
                   const Eigen::VectorXd& u) {
  const bool in = impl_->n_in > 0;
  impl_->qp.init(H, g, A, b, in ? OptMat(C) : OptMat(proxsuite::nullopt),
                 in ? OptVec(l) : OptVec(proxsuite::nullopt),
                 in ? OptVec(u) : OptVec(proxsuite::nullopt), true);
}

void DenseQp::update(const Eigen::MatrixXd& H, const Eigen::VectorXd& g, const Eigen::MatrixXd& A,
                     const Eigen::VectorXd& b, const Eigen::MatrixXd& C, const Eigen::VectorXd& l,
                     const Eigen::VectorXd& u) {
  const bool in = impl_->n_in > 0;
  impl_->qp.update(H, g, A, b, in ? OptMat(C) : OptMat(proxsuite::nullopt),
                   in ? OptVec(l) : OptVec(proxsuite::nullopt),
                   in ? OptVec(u) : OptVec(proxsuite::nullopt), false);
}

void DenseQp::solve() { impl_->qp.solve(); }

bool DenseQp::solved() const {
  return impl_->qp.results.info.status == pqp::QPSolverOutput::PROXQP_SOLVED;
}

std::string DenseQp::status() const {
  switch (impl_->qp.results.info.status) {
    case pqp::QPSolverOutput::PROXQP_SOLVED: return "PROXQP_SOLVED";
    case pqp::QPSolverOutput::PROXQP_MAX_ITER_REACHED: return "PROXQP_MAX_ITER_REACHED";
    case pqp::QPSolverOutput::PROXQP_PRIMAL_INFEASIBLE: return "PROXQP_PRIMAL_INFEASIBLE";
    case pqp::QPSolverOutput::PROXQP_SOLVED_CLOSEST_PRIMAL_FEASIBLE:
      return "PROXQP_SOLVED_CLOSEST_PRIMAL_FEASIBLE";
    case pqp::QPSolverOutput::PROXQP_DUAL_INFEASIBLE: return "PROXQP_DUAL_INFEASIBLE";
    default: return "PROXQP_NOT_RUN";
  }
}

long DenseQp::iterations() const { return impl_->qp.results.info.iter; }
const Eigen::VectorXd& DenseQp::x() const { return impl_->qp.results.x; }
const Eigen::VectorXd& DenseQp::z() const { return impl_->qp.results.z; }

}  // namespace bid_wbc_tick
