// Pinocchio's algorithms, through the explicit instantiations of libpinocchio_default (the
// code the Python bindings run): PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION declares them extern,
// and every call passes the Eigen::Ref types they were instantiated for.
#include "pin_state.hpp"

#include <pinocchio/algorithm/centroidal.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/multibody.hpp>
#include <pinocchio/spatial.hpp>

#include "load_model.hpp"

namespace bid_wbc_tick {

using Ref = Eigen::Ref<const Eigen::VectorXd>;
constexpr auto LWA = pinocchio::LOCAL_WORLD_ALIGNED;

struct PinState::Impl {
  pinocchio::Model model;
  pinocchio::Data data;
  Eigen::VectorXd q, v, zero;
  pinocchio::Data::Matrix6x J;
};

std::string pinocchio_version() { return PINOCCHIO_VERSION; }

PinState::PinState(const std::string& model_text, const std::vector<FrameSpec>& frame_specs)
    : specs(frame_specs), impl_(new Impl) {
  load_model(impl_->model, model_text);
  impl_->data = pinocchio::Data(impl_->model);
  nq = impl_->model.nq;
  nv = impl_->model.nv;
  impl_->q = pinocchio::neutral(impl_->model);
  impl_->v = impl_->zero = Eigen::VectorXd::Zero(nv);
  impl_->J = pinocchio::Data::Matrix6x::Zero(6, nv);
  M = Eigen::MatrixXd::Zero(nv, nv);
  h = Eigen::VectorXd::Zero(nv);
  Ag = RowMat::Zero(6, nv);
  for (size_t i = 0; i < specs.size(); ++i) {
    FrameOut out;
    out.J6 = Eigen::Matrix<double, 6, Eigen::Dynamic>::Zero(6, nv);
    frames.push_back(out);
  }
}

PinState::~PinState() = default;

Eigen::VectorXd PinState::neutral() const { return pinocchio::neutral(impl_->model); }

void PinState::update(const Eigen::VectorXd& q_in, const Eigen::VectorXd& v_in) {
  pinocchio::Model& model = impl_->model;
  pinocchio::Data& data = impl_->data;
  impl_->q = q_in;  // owned copies: where the caller's memory lies does not matter
  impl_->v = v_in;
  const Ref q(impl_->q), v(impl_->v), zero(impl_->zero);
  pinocchio::crba(model, data, q, pinocchio::Convention::LOCAL);
  M = data.M;
  M.triangularView<Eigen::StrictlyLower>() = M.transpose().triangularView<Eigen::StrictlyLower>();
  h = pinocchio::nonLinearEffects(model, data, q, v);
  pinocchio::computeCentroidalMapTimeVariation(model, data, q, v);
  Ag = data.Ag;
  drift.noalias() = data.dAg * impl_->v;
  com = data.com[0];
  if (specs.empty()) return;
  pinocchio::forwardKinematics(model, data, q, v, zero);
  pinocchio::computeJointJacobians(model, data, q);
  pinocchio::updateFramePlacements(model, data);
  for (size_t i = 0; i < specs.size(); ++i) {
    const FrameSpec& spec = specs[i];
    FrameOut& out = frames[i];
    const auto id = static_cast<pinocchio::FrameIndex>(spec.id);
    impl_->J.setZero();
    pinocchio::getFrameJacobian(model, data, id, LWA, impl_->J);
    out.J6 = impl_->J;
    const pinocchio::SE3& placement = data.oMf[id];
    out.position = placement.translation();
    if (spec.spatial || spec.derivatives) {
      out.twist = pinocchio::getFrameVelocity(model, data, id, LWA).toVector();
      out.drift = pinocchio::getFrameClassicalAcceleration(model, data, id, LWA).toVector();
    }
    if (spec.spatial) out.rotation = placement.rotation();
  }
}

void PinState::difference(const Eigen::VectorXd& q, const Eigen::VectorXd& q_ref,
                          Eigen::VectorXd& out) const {
  pinocchio::difference(impl_->model, q, q_ref, out);
}

Eigen::Vector3d PinState::log3(const Eigen::Matrix3d& R) { return pinocchio::log3(R); }

}  // namespace bid_wbc_tick
