// Pinocchio's quantities of one tick (bid_wbc/wbc/state.py), behind a header that includes
// Eigen only: pin_state.cpp is the one translation unit that includes Pinocchio's algorithms.
#pragma once
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace bid_wbc_tick {

using RowMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using Vec6 = Eigen::Matrix<double, 6, 1>;

struct FrameSpec {
  long id;
  bool spatial;      // 6D Jacobian, twist, drift and the rotation
  bool derivatives;  // velocity and drift (a linear frame)
};

struct FrameOut {
  Eigen::Matrix<double, 6, Eigen::Dynamic> J6;  // LOCAL_WORLD_ALIGNED, linear rows first
  Vec6 twist = Vec6::Zero();
  Vec6 drift = Vec6::Zero();                    // classical acceleration at v_dot = 0
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
};

std::string pinocchio_version();  // of the headers compiled in

class PinState {
 public:
  PinState(const std::string& model_text, const std::vector<FrameSpec>& frames);
  ~PinState();
  PinState(const PinState&) = delete;
  PinState& operator=(const PinState&) = delete;

  // crba (symmetrised), nonLinearEffects, computeCentroidalMapTimeVariation, and for the
  // frames forwardKinematics(q, v, 0), computeJointJacobians, updateFramePlacements
  void update(const Eigen::VectorXd& q, const Eigen::VectorXd& v);
  // pinocchio::difference(model, q, q_ref) into out (nv)
  void difference(const Eigen::VectorXd& q, const Eigen::VectorXd& q_ref, Eigen::VectorXd& out) const;
  Eigen::VectorXd neutral() const;
  static Eigen::Vector3d log3(const Eigen::Matrix3d& R);

  int nq = 0, nv = 0;
  Eigen::MatrixXd M;
  Eigen::VectorXd h;
  RowMat Ag;                  // (6, nv)
  Vec6 drift = Vec6::Zero();  // dAg v
  Eigen::Vector3d com = Eigen::Vector3d::Zero();
  std::vector<FrameSpec> specs;
  std::vector<FrameOut> frames;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace bid_wbc_tick
