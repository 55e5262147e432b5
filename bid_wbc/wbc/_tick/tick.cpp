// The whole-body control tick of bid_wbc.wbc.multibody.MultibodyController in C++: Pinocchio on
// the measured state, the tasks, the QP's assembly, ProxQP and the torque recovery.
//
// It mirrors the Python reference (bid_wbc/wbc/state.py, tasks.py, contacts.py, qp.py,
// solver.py, multibody.py) operation for operation; the Python module bid_wbc.wbc.compiled
// builds it from a MultibodyController and checks the agreement (tests/test_compiled_tick.py).
// Pinocchio's algorithms are the same code as the Python bindings' (same headers, no fast
// math, no FMA on generic x86-64): their outputs are the Python path's to the bit.  The task
// and assembly products use Eigen instead of NumPy/OpenBLAS, whose sums run in another order,
// so the QP agrees to rounding (about 1e-15 relative), not to the bit.
//
// Reproducible: every array that Eigen or ProxQP reduces is owned by this object (Eigen's
// allocations are 16-byte aligned, the width of the SSE2 packets of a generic x86-64 build),
// and the inputs are copied in, so no sum depends on where the caller's memory lies.
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <limits>
#include <map>
#include <memory>
#include <string>
#include <tuple>
#include <vector>

#include <Eigen/Core>

#include <nanobind/nanobind.h>
#include <nanobind/eigen/dense.h>
#include <nanobind/ndarray.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/tuple.h>
#include <nanobind/stl/vector.h>

#include "dense_qp.hpp"
#include "pin_state.hpp"

namespace nb = nanobind;
using namespace nb::literals;

namespace {

using Vec = Eigen::VectorXd;
using Mat = Eigen::MatrixXd;
using RowMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
using bid_wbc_tick::DenseQp;
using bid_wbc_tick::FrameOut;
using bid_wbc_tick::FrameSpec;
using bid_wbc_tick::PinState;

constexpr double kInf = std::numeric_limits<double>::infinity();

// bits of the binding inequality groups (bid_wbc.wbc.compiled maps them to names)
constexpr int FORCE_LIMIT = 1, FRICTION = 2, TORQUE_LIMIT = 4;

using Frame = FrameOut;

// ---------------------------------------------------------------- tasks (tasks.py)
struct Weights {  // settings.WEIGHTS of one phase
  double w_momentum, w_angular_momentum, w_swing_foot, w_posture, w_torso, torso_yaw_weight,
      angular_momentum_yaw_weight, swing_yaw_weight, posture_leg_weight;
};

struct Foot {  // contacts.FootContact
  int n_points;
  bool spatial;
  int frame;                 // index into frames_ (the sole frame, or the point of a point foot)
  std::vector<int> points;   // without offsets: frames of the points
  bool has_offsets = false;
  Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor> offsets;  // (k, 3)
  double max_force, damping;
  RowMat in_force;           // (4k + 1, 3k), constant
};

struct Solver {  // one problem size of solver.QpSolver
  std::unique_ptr<DenseQp> qp;
  bool cold = false;   // the last solve failed: the next one starts cold
  long budget = -1;    // the iteration budget its settings hold
};

struct Builder {  // qp.QpBuilder for one set of contacts (torques eliminated)
  int n = 0, n_eq = 0, n_in = 0, nf = 0;
  std::vector<int> legs;
  std::vector<int> starts;       // first column of each contact's forces
  Mat H, A, C, H_const;
  Vec g, b, l, u;
  RowMat dynamics;               // [M | -J^T] (nv, nf), physical units
  Vec scale;                     // layout.scale
  Vec dynamics_scale, torque_row_scale;
  std::vector<int> in_groups;    // per inequality row: (lower bits) << 8 | upper bits
  bool built = false;
};

}  // namespace

class Tick {
 public:
  Tick(const Tick&) = delete;
  Tick& operator=(const Tick&) = delete;
  Tick(const std::string& model_text, double mass, int root_nv,
       const std::vector<std::tuple<long, bool, bool>>& frames,  // (id, spatial, derivatives)
       int torso_frame, const std::vector<int>& foot_frames,
       // feet: per leg (n_points, spatial, frame, point frames, offsets (k*3), max_force, damping)
       const std::vector<std::tuple<int, bool, int, std::vector<int>, std::vector<double>,
                                    double, double>>& feet,
       double mu, const Eigen::VectorXd& torque_limits, const Eigen::VectorXd& posture_ref,
       const std::vector<int>& leg_rows, const std::vector<double>& stance_weights,
       const std::vector<double>& flight_weights,
       // gains: swing kp kd, posture kp kd, torso kp kd, torso yaw kp kd (nan: none),
       // angular momentum kp kd, contact ramp time, the angular momentum error bound (inf: none)
       const std::vector<double>& gains, const std::vector<double>& regularisation,
       const std::vector<double>& scales, double eps_abs, long max_iter, double time_limit)
      : mass_(mass), root_nv_(root_nv), torso_(torso_frame), foot_frames_(foot_frames),
        mu_(mu), torque_limits_(torque_limits), q_ref_(posture_ref), leg_rows_(leg_rows),
        eps_abs_(eps_abs), max_iter_(max_iter), time_limit_(time_limit) {
    std::vector<FrameSpec> specs;
    for (const auto& [id, spatial, derivatives] : frames) specs.push_back({id, spatial, derivatives});
    pin_ = std::make_unique<PinState>(model_text, specs);
    nv_ = pin_->nv;
    q_ = pin_->neutral();
    v_ = Vec::Zero(nv_);
    diff_ = Vec::Zero(nv_);
    for (const auto& [k, spatial, frame, points, offsets, max_force, damping] : feet) {
      Foot foot;
      foot.n_points = k;
      foot.spatial = spatial;
      foot.frame = frame;
      foot.points = points;
      foot.max_force = max_force;
      foot.damping = damping;
      if (!offsets.empty()) {
        foot.has_offsets = true;
        foot.offsets.resize(k, 3);
        for (int i = 0; i < k; ++i)
          for (int j = 0; j < 3; ++j) foot.offsets(i, j) = offsets[3 * i + j];
      }
      // contacts._pyramid_rows per point, and one row for the foot: sum f_z <= max_force
      foot.in_force = RowMat::Zero(4 * k + 1, 3 * k);
      for (int i = 0; i < k; ++i) {
        const double rows[4][3] = {{1, 0, -mu}, {-1, 0, -mu}, {0, 1, -mu}, {0, -1, -mu}};
        for (int r = 0; r < 4; ++r)
          for (int c = 0; c < 3; ++c) foot.in_force(1 + 4 * i + r, 3 * i + c) = rows[r][c];
        foot.in_force(0, 3 * i + 2) = 1.0;
      }
      feet_.push_back(std::move(foot));
    }
    auto weights = [](const std::vector<double>& w) {
      return Weights{w[0], w[1], w[2], w[3], w[4], w[5], w[6], w[7], w[8]};
    };
    stance_ = weights(stance_weights);
    flight_ = weights(flight_weights);
    swing_kp_ = gains[0]; swing_kd_ = gains[1];
    posture_kp_ = gains[2]; posture_kd_ = gains[3];
    torso_kp_ = gains[4]; torso_kd_ = gains[5];
    torso_yaw_kp_ = gains[6]; torso_yaw_kd_ = gains[7];
    torso_yaw_gains_ = !std::isnan(gains[6]);
    am_kp_ = gains[8]; am_kd_ = gains[9];
    ramp_time_ = gains[10];
    am_error_max_ = gains[11];
    reg_ = {regularisation[0], regularisation[1], regularisation[2]};
    accel_scale_ = scales[0]; force_scale_ = scales[1]; torque_scale_ = scales[2];
    for (int j = 0; j < torque_limits_.size(); ++j)
      if (std::isfinite(torque_limits_[j])) limited_.push_back(j);
    last_tau_ = Vec::Zero(nv_ - root_nv_);
    stacked_A_ = RowMat::Zero(0, nv_);
    stacked_b_ = Vec::Zero(0);
  }

  // ------------------------------------------------------------ state.WbcState.update
  // false (nothing computed) when q or v has the wrong size or is not finite
  bool update(const Eigen::VectorXd& q, const Eigen::VectorXd& v) {
    if (q.size() != pin_->nq || v.size() != nv_ || !q.allFinite() || !v.allFinite()) return false;
    q_ = q;  // owned copies: where the caller's memory lies does not matter
    v_ = v;
    pin_->update(q_, v_);
    com_vel_ = (pin_->Ag.topRows<3>() * v_) / mass_;
    if (state_) {
      double* out = state_;
      for (int i = 0; i < 3; ++i) out[i] = pin_->com[i];
      for (int i = 0; i < 3; ++i) out[3 + i] = com_vel_[i];
      out += 6;
      for (const FrameOut& f : pin_->frames) {
        for (int i = 0; i < 3; ++i) out[i] = f.position[i];
        for (int r = 0; r < 3; ++r)
          for (int c = 0; c < 3; ++c) out[3 + 3 * r + c] = f.rotation(r, c);
        out += 12;
      }
    }
    return true;
  }

  // update() from the state buffer's q, v: the input buffer of update_bound
  bool update_bound(nb::ndarray<const double, nb::ndim<1>, nb::c_contig, nb::device::cpu> q,
                    nb::ndarray<const double, nb::ndim<1>, nb::c_contig, nb::device::cpu> v) {
    if (static_cast<int>(q.shape(0)) != pin_->nq || static_cast<int>(v.shape(0)) != nv_)
      return false;
    q_in_ = Eigen::Map<const Vec>(q.data(), pin_->nq);  // copies
    v_in_ = Eigen::Map<const Vec>(v.data(), nv_);
    return update(q_in_, v_in_);
  }
  Vec q() const { return q_; }
  Vec v() const { return v_; }

  Vec3 com() const { return pin_->com; }
  Vec3 com_velocity() const { return com_vel_; }
  Vec3 frame_position(int i) const { return pin_->frames.at(i).position; }
  Mat3 frame_rotation(int i) const { return pin_->frames.at(i).rotation; }
  Vec3 frame_velocity(int i) const { return pin_->frames.at(i).twist.head<3>(); }

  // ------------------------------------------------------------ multibody.solve
  // returns (tau, foot_force (2, 3), v_dot, solved, status name, iterations, active bits)
  // the command is read from the input buffer (see bind): f_com_des (3), contact_age (2),
  // heading, yaw_rate, swing_heading (nan: the heading), per leg its swing reference (rows
  // position, velocity, acceleration); tau, the foot forces (2, 3) and v_dot are written to the
  // output buffer; returns (solved, status, iterations, active bits)
  nb::tuple solve(int stance_mask, int swing_mask) {
    if (!in_ || !out_) throw std::runtime_error("Tick.solve: bind the buffers first");
    const auto t_begin = std::chrono::steady_clock::now();
    const double* in = in_;
    const Vec3 f_com_des(in[0], in[1], in[2]);
    const double contact_age[2] = {in[3], in[4]};
    const double heading = in[5], yaw_rate = in[6], swing_heading = in[7];
    Eigen::Matrix3d swing0, swing1;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) {
        swing0(r, c) = in[8 + 3 * r + c];
        swing1(r, c) = in[17 + 3 * r + c];
      }
    const bool stance = stance_mask != 0;
    const RowMat& Ag_ = pin_->Ag;
    const Eigen::Matrix<double, 6, 1>& drift_ = pin_->drift;
    const Mat& M_ = pin_->M;
    const Vec& h_ = pin_->h;
    const Weights& w = stance ? stance_ : flight_;
    std::vector<int> legs;
    for (int leg = 0; leg < 2; ++leg)
      if (stance_mask & (1 << leg)) legs.push_back(leg);
    const int key = stance_mask;
    Builder& builder = builder_for(key, legs);
    // ramps (multibody._prepare)
    ramp_upper_.assign(2, 0.0);
    for (int leg : legs) {
      double ramp = ramp_time_ <= 0 ? 1.0 : (contact_age[leg] + 1e-12) / ramp_time_;
      ramp_upper_[leg] = feet_[leg].max_force * std::min(std::max(ramp, 0.0), 1.0);
    }
    const Mat3 heading_R = yaw_rotation(heading);
    const Mat3 swing_R = std::isnan(swing_heading) ? heading_R : yaw_rotation(swing_heading);
    const Vec3 yaw_rate_v(0.0, 0.0, yaw_rate);

    // ---- cost: the constant regularisation, then the v_dot tasks stacked
    int rows = 0;
    auto stack = [&](int k) {
      if (rows + k > stacked_A_.rows()) {
        RowMat A = RowMat::Zero(std::max<Eigen::Index>(rows + k, 2 * stacked_A_.rows()), nv_);
        Vec b = Vec::Zero(A.rows());
        A.topRows(rows) = stacked_A_.topRows(rows);
        b.head(rows) = stacked_b_.head(rows);
        stacked_A_.swap(A);
        stacked_b_.swap(b);
      }
      int start = rows;
      rows += k;
      return start;
    };
    auto finish = [&](int start, int k, double weight, double unit) {
      const double root = std::sqrt(weight) / unit;
      stacked_A_.middleRows(start, k) *= root * accel_scale_;
      stacked_b_.segment(start, k) *= root;
    };
    const Frame& torso = pin_->frames[torso_];
    Vec3 torso_error = Vec3::Zero();
    const bool torso_needed = w.w_torso > 0 ||
        (w.w_angular_momentum > 0 && stance && (am_kp_ != 0 || am_kd_ != 0));
    if (torso_needed) torso_error = log3(heading_R * torso.rotation.transpose());
    if (w.w_torso > 0) {  // FrameOrientationTask on the torso
      int s = stack(3);
      orientation_rows(s, torso, torso_error, yaw_rate_v, torso_kp_, torso_kd_,
                       torso_yaw_gains_, w.torso_yaw_weight);
      finish(s, 3, w.w_torso, accel_scale_);
    }
    if (stance && w.w_momentum > 0) {  // LinearMomentumTask
      int s = stack(3);
      stacked_A_.middleRows<3>(s) = Ag_.topRows<3>();
      stacked_b_.segment<3>(s) = f_com_des - drift_.head<3>();
      finish(s, 3, w.w_momentum, force_scale_);
    }
    if (w.w_angular_momentum > 0) {  // AngularMomentumTask
      Vec3 target = Vec3::Zero();
      if (stance && (am_kp_ != 0 || am_kd_ != 0)) {
        const Mat3 inertia = Ag_.block<3, 3>(3, 3) * torso.rotation.transpose();
        const Vec3 momentum = Ag_.bottomRows<3>() * v_;
        Vec3 error = torso_error;  // roll and pitch bounded (MultibodyController._torso_error)
        error[0] = std::min(std::max(error[0], -am_error_max_), am_error_max_);
        error[1] = std::min(std::max(error[1], -am_error_max_), am_error_max_);
        const Vec3 a = am_kp_ * (inertia * error);
        const Vec3 c = momentum - inertia * yaw_rate_v;
        target = a - am_kd_ * c;
      }
      int s = stack(3);
      stacked_A_.middleRows<3>(s) = Ag_.bottomRows<3>();
      stacked_b_.segment<3>(s) = target - drift_.tail<3>();
      if (w.angular_momentum_yaw_weight != 1.0) {
        const double root = std::sqrt(w.angular_momentum_yaw_weight);
        stacked_A_.row(s + 2) *= root;
        stacked_b_[s + 2] *= root;
      }
      finish(s, 3, w.w_angular_momentum, torque_scale_);
    }
    if (w.w_swing_foot > 0) {
      for (int leg = 0; leg < 2; ++leg) {
        if (!(swing_mask & (1 << leg)) || (stance_mask & (1 << leg))) continue;
        const Eigen::Matrix3d& ref = leg == 0 ? swing0 : swing1;
        const Frame& f = pin_->frames[foot_frames_[leg]];
        int s = stack(3);  // FramePositionTask
        stacked_A_.middleRows<3>(s) = f.J6.topRows<3>();
        const Vec3 position = ref.row(0).transpose(), velocity = ref.row(1).transpose(),
                   acceleration = ref.row(2).transpose();
        const Vec3 desired = (acceleration + swing_kp_ * (position - f.position)) +
                             swing_kd_ * (velocity - f.twist.head<3>());
        stacked_b_.segment<3>(s) = desired - f.drift.head<3>();
        finish(s, 3, w.w_swing_foot, accel_scale_);
        if (flat_feet()) {  // FrameOrientationTask: flat, yaw = the swing heading
          int o = stack(3);
          const Vec3 error = log3(swing_R * f.rotation.transpose());
          orientation_rows(o, f, error, yaw_rate_v, swing_kp_, swing_kd_, false,
                           w.swing_yaw_weight);
          finish(o, 3, w.w_swing_foot, accel_scale_);
        }
      }
    }
    if (w.w_posture > 0) {  // PostureTask
      const int k = nv_ - root_nv_;
      int s = stack(k);
      auto A = stacked_A_.middleRows(s, k);
      A.setZero();
      A.rightCols(k).setIdentity();
      const bool legs_apart = w.posture_leg_weight != 1.0 && !leg_rows_.empty();
      const double root = std::sqrt(w.posture_leg_weight);
      if (legs_apart)
        for (int r : leg_rows_) A.row(r) *= root;
      pin_->difference(q_, q_ref_, diff_);
      auto b = stacked_b_.segment(s, k);
      b = posture_kp_ * diff_.tail(k) - posture_kd_ * v_.tail(k);
      if (legs_apart)
        for (int r : leg_rows_) b[r] *= root;
      finish(s, k, w.w_posture, accel_scale_);
    }
    builder.H = builder.H_const;
    builder.g.setZero();
    if (rows) {
      auto A_v = stacked_A_.topRows(rows);
      builder.H.topLeftCorner(nv_, nv_).noalias() += A_v.transpose() * A_v;
      builder.g.head(nv_).noalias() -= A_v.transpose() * stacked_b_.head(rows);
    }

    // ---- constraints (qp._build_constraints)
    const double inv_force = 1.0 / force_scale_;
    builder.dynamics.leftCols(nv_) = M_;
    int eq_row = root_nv_, in_row = 0;
    for (size_t index = 0; index < legs.size(); ++index) {
      const int leg = legs[index];
      Foot& foot = feet_[leg];
      const int cols = builder.starts[index], k = foot.n_points;
      point_jacobians(foot);
      builder.dynamics.middleCols(cols, 3 * k) = -point_J_.transpose();
      const Frame& f = pin_->frames[foot.frame];
      const int m = foot.spatial ? 6 : 3;
      const double ratio = accel_scale_ / accel_scale_;  // eq_unit = accel_scale
      builder.A.block(eq_row, 0, m, nv_) = f.J6.topRows(m) * ratio;
      Eigen::Matrix<double, 6, 1> rhs = f.twist * -foot.damping;
      rhs -= f.drift;
      builder.b.segment(eq_row, m) = rhs.head(m) * (1.0 / accel_scale_);
      eq_row += m;
      const int ni = 4 * k + 1;
      if (!builder.built) builder.C.block(in_row, cols, ni, 3 * k) = foot.in_force;
      builder.l.segment(in_row, ni).setConstant(-kInf * inv_force);
      builder.u[in_row] = ramp_upper_[leg] * inv_force;
      builder.u.segment(in_row + 1, ni - 1).setZero();
      in_row += ni;
    }
    const int nf = builder.nf;
    builder.A.topLeftCorner(root_nv_, nf) =
        (builder.dynamics.topRows(root_nv_).array().rowwise() *
         builder.dynamics_scale.transpose().array()).matrix();
    builder.b.head(root_nv_) = h_.head(root_nv_) * (-1.0 / force_scale_);
    const double inv_torque = 1.0 / torque_scale_;
    for (size_t r = 0; r < limited_.size(); ++r) {
      const int joint = root_nv_ + limited_[r];
      const int row = in_row + static_cast<int>(r);
      builder.C.row(row).head(nf) =
          (builder.dynamics.row(joint).array() * builder.torque_row_scale.transpose().array())
              .matrix();
      const double hj = h_[joint];
      builder.u[row] = (torque_limits_[limited_[r]] - hj) * inv_torque;
      builder.l[row] = (-torque_limits_[limited_[r]] - hj) * inv_torque;
    }
    builder.built = true;

    // ---- ProxQP (solver.QpSolver.solve)
    const auto t_assembled = std::chrono::steady_clock::now();
    auto [solved, status, iterations] = run_solver(builder);
    const auto t_solved = std::chrono::steady_clock::now();
    t_assembly_ += std::chrono::duration<double>(t_assembled - t_begin).count();
    t_solver_ += std::chrono::duration<double>(t_solved - t_assembled).count();
    Eigen::Matrix<double, 2, 3, Eigen::RowMajor> foot_force =
        Eigen::Matrix<double, 2, 3, Eigen::RowMajor>::Zero();
    last_key_ = key;
    if (solved) {
      const Vec x = x_.cwiseProduct(builder.scale);
      last_x_phys_ = x;
      for (size_t index = 0; index < legs.size(); ++index) {
        const int start = builder.starts[index], k = feet_[legs[index]].n_points;
        Vec3 sum = x.segment<3>(start);
        for (int i = 1; i < k; ++i) sum += x.segment<3>(start + 3 * i);
        foot_force.row(legs[index]) = sum.transpose();
      }
      Vec tau = builder.dynamics.bottomRows(nv_ - root_nv_) * x.head(nf);
      tau += h_.tail(nv_ - root_nv_);
      last_tau_ = tau;
      int active = 0;
      for (int row = 0; row < builder.n_in; ++row) {
        const double zr = z_[row];
        if (std::abs(zr) > 1e-7) {
          const int groups = builder.in_groups[row];
          active |= zr > 0 ? (groups & 0xff) : (groups >> 8);
        }
      }
      write_result(tau, foot_force, x.head(nv_));
      return nb::make_tuple(true, status, iterations, active);
    }
    write_result(last_tau_, foot_force, Vec::Zero(nv_));
    return nb::make_tuple(false, status, iterations, 0);
  }

  // the buffers of the Python side: in (26), out (n_actuated + 6 + nv), state (6 + 12 per
  // frame: com, com velocity, then per frame its position and rotation, row-major)
  void bind(nb::ndarray<double, nb::ndim<1>, nb::c_contig, nb::device::cpu> in,
            nb::ndarray<double, nb::ndim<1>, nb::c_contig, nb::device::cpu> out,
            nb::ndarray<double, nb::ndim<1>, nb::c_contig, nb::device::cpu> state) {
    const size_t n_out = (nv_ - root_nv_) + 6 + nv_;
    const size_t n_state = 6 + 12 * pin_->frames.size();
    if (in.shape(0) != 26 || out.shape(0) != n_out || state.shape(0) != n_state)
      throw std::invalid_argument("Tick.bind: buffer sizes");
    in_handle_ = in;
    out_handle_ = out;
    state_handle_ = state;
    in_ = in.data();
    out_ = out.data();
    state_ = state.data();
  }

  // the last tick's problem (H, g, A, b, C, l, u), normalised: strict mode and inspection
  nb::tuple problem() const {
    auto it = builders_.find(last_key_);
    if (it == builders_.end()) throw std::runtime_error("no problem built yet");
    const Builder& b = it->second;
    return nb::make_tuple(RowMat(b.H), b.g, RowMat(b.A), b.b, RowMat(b.C), b.l, b.u);
  }
  Vec last_x() const { return x_; }
  long n_init() const { return n_init_; }
  std::tuple<double, double> timings() const { return {t_assembly_, t_solver_}; }
  long n_timeouts() const { return n_timeouts_; }

 private:
  static Mat3 yaw_rotation(double yaw) {
    const double c = std::cos(yaw), s = std::sin(yaw);
    Mat3 R;
    R << c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0;
    return R;
  }
  static Vec3 log3(const Mat3& R) { return PinState::log3(R); }
  bool flat_feet() const {
    for (const Foot& f : feet_)
      if (!f.spatial) return false;
    return true;
  }

  // FrameOrientationTask.fill_vdot (before the builder's weighting)
  void orientation_rows(int s, const Frame& f, const Vec3& error, const Vec3& w_ref,
                        double kp, double kd, bool yaw_gains, double yaw_weight) {
    stacked_A_.middleRows<3>(s) = f.J6.bottomRows<3>();
    const Vec3 omega = f.twist.tail<3>();
    const Vec3 rate = w_ref - omega;
    // the angular acceleration reference is zero: (0 + kp e) + kd rate, as in Python
    Vec3 desired = (Vec3::Zero() + kp * error) + kd * rate;
    if (yaw_gains) desired[2] = (0.0 + torso_yaw_kp_ * error[2]) + torso_yaw_kd_ * rate[2];
    stacked_b_.segment<3>(s) = desired - f.drift.tail<3>();
    if (yaw_weight != 1.0) {
      const double root = std::sqrt(yaw_weight);
      stacked_A_.row(s + 2) *= root;
      stacked_b_[s + 2] *= root;
    }
  }

  // FootContact: the points' (3k, nv) Jacobian into point_J_
  void point_jacobians(const Foot& foot) {
    const int k = foot.n_points;
    point_J_.resize(3 * k, nv_);
    if (foot.has_offsets) {
      const Frame& f = pin_->frames[foot.frame];
      const Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor> arms =
          foot.offsets * f.rotation.transpose();
      for (int i = 0; i < k; ++i) {
        const double rx = arms(i, 0), ry = arms(i, 1), rz = arms(i, 2);
        point_J_.row(3 * i) = f.J6.row(0) - (ry * f.J6.row(5) - rz * f.J6.row(4));
        point_J_.row(3 * i + 1) = f.J6.row(1) - (rz * f.J6.row(3) - rx * f.J6.row(5));
        point_J_.row(3 * i + 2) = f.J6.row(2) - (rx * f.J6.row(4) - ry * f.J6.row(3));
      }
    } else {
      for (int i = 0; i < k; ++i) point_J_.middleRows<3>(3 * i) = pin_->frames[foot.points[i]].J6.topRows<3>();
    }
  }

  Builder& builder_for(int key, const std::vector<int>& legs) {
    auto it = builders_.find(key);
    if (it != builders_.end()) return it->second;
    Builder b;
    b.legs = legs;
    int start = nv_, n_eq = root_nv_, n_in = 0;
    for (int leg : legs) {
      b.starts.push_back(start);
      start += 3 * feet_[leg].n_points;
      n_eq += feet_[leg].spatial ? 6 : 3;
      n_in += 4 * feet_[leg].n_points + 1;
      b.in_groups.push_back(FORCE_LIMIT);  // (None, force_limit)
      for (int r = 0; r < 4 * feet_[leg].n_points; ++r) b.in_groups.push_back(FRICTION);
    }
    for (size_t r = 0; r < limited_.size(); ++r)
      b.in_groups.push_back(TORQUE_LIMIT << 8 | TORQUE_LIMIT);
    b.n = start;
    b.nf = start;
    b.n_eq = n_eq;
    b.n_in = n_in + static_cast<int>(limited_.size());
    b.H = Mat::Zero(b.n, b.n);
    b.g = Vec::Zero(b.n);
    b.A = Mat::Zero(b.n_eq, b.n);
    b.b = Vec::Zero(b.n_eq);
    b.C = Mat::Zero(b.n_in, b.n);
    b.l = Vec::Zero(b.n_in);
    b.u = Vec::Zero(b.n_in);
    b.dynamics = RowMat::Zero(nv_, b.nf);
    b.scale = Vec::Constant(b.n, force_scale_);
    b.scale.head(nv_).setConstant(accel_scale_);
    b.dynamics_scale = b.scale.head(b.nf) * (1.0 / force_scale_);
    b.torque_row_scale = b.scale.head(b.nf) * (1.0 / torque_scale_);
    // RegularisationTask (constant): diag (sqrt(w) / s * s)^2
    b.H_const = Mat::Zero(b.n, b.n);
    for (int i = 0; i < b.n; ++i) {
      const bool force = i >= nv_;
      const double s = force ? force_scale_ : accel_scale_;
      const double d = std::sqrt(force ? reg_[1] : reg_[0]) / s;
      const double a = d * s;
      b.H_const(i, i) = 0.0 + a * a;
    }
    return builders_.emplace(key, std::move(b)).first->second;
  }

  void limit(Solver& s, long budget) {
    if (s.budget == budget) return;
    budget = std::max(budget, 1L);
    long inner = std::max(static_cast<long>(std::sqrt(static_cast<double>(budget / 2))), 1L);
    while (inner * inner > budget / 2 && inner > 1) --inner;          // isqrt
    while ((inner + 1) * (inner + 1) <= budget / 2) ++inner;
    s.qp->set_limits(std::max(budget / inner, 1L), inner - 1);
    s.budget = budget;
  }

  void cold_solve(Solver& s) {
    s.qp->set_cold(true);
    s.qp->solve();
    s.qp->set_cold(false);
  }

  std::tuple<bool, std::string, long> run_solver(Builder& b) {
    const long key = (static_cast<long>(b.n) << 32) | (static_cast<long>(b.n_eq) << 16) | b.n_in;
    auto it = solvers_.find(key);
    const bool existed = it != solvers_.end();
    Solver& s = solvers_[key];
    const bool warm = existed && !s.cold;
    const auto started = std::chrono::steady_clock::now();
    if (!existed) {
      s.qp = std::make_unique<DenseQp>(b.n, b.n_eq, b.n_in);
      s.qp->configure(eps_abs_);
      limit(s, max_iter_);
      s.qp->init(b.H, b.g, b.A, b.b, b.C, b.l, b.u);
      ++n_init_;
      s.qp->solve();
    } else {
      s.qp->update(b.H, b.g, b.A, b.b, b.C, b.l, b.u);
      limit(s, max_iter_);
      if (warm)
        s.qp->solve();
      else
        cold_solve(s);
    }
    long iterations = s.qp->iterations();
    bool timed_out = false;
    if (warm && !s.qp->solved() && iterations < max_iter_) {
      const double elapsed =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
      if (time_limit_ > 0 && elapsed > time_limit_) {
        timed_out = true;
        ++n_timeouts_;
      } else {
        limit(s, max_iter_ - iterations);
        cold_solve(s);
        iterations += s.qp->iterations();
      }
    }
    x_ = s.qp->x();
    z_ = s.qp->z();
    if (s.qp->solved() && std::isfinite(x_.dot(x_))) {
      s.cold = false;
      return {true, "PROXQP_SOLVED", iterations};
    }
    s.cold = true;
    return {false, timed_out ? std::string("TIME_LIMIT") : s.qp->status(), iterations};
  }

  std::unique_ptr<PinState> pin_;
  int nv_ = 0;
  double mass_;
  int root_nv_;
  int torso_;
  std::vector<int> foot_frames_;
  double mu_;
  Vec torque_limits_, q_ref_;
  std::vector<int> leg_rows_, limited_;
  Weights stance_{}, flight_{};
  double swing_kp_, swing_kd_, posture_kp_, posture_kd_, torso_kp_, torso_kd_, torso_yaw_kp_,
      torso_yaw_kd_, am_kp_, am_kd_, ramp_time_, am_error_max_;
  bool torso_yaw_gains_ = false;
  std::array<double, 3> reg_{};
  double accel_scale_ = 1, force_scale_ = 1, torque_scale_ = 1;
  double eps_abs_;
  long max_iter_;
  double time_limit_;
  // state
  Vec q_, v_, diff_;
  Vec3 com_vel_ = Vec3::Zero();
  std::vector<Foot> feet_;
  std::vector<double> ramp_upper_;
  RowMat stacked_A_, point_J_;
  Vec stacked_b_;
  std::map<int, Builder> builders_;
  std::map<long, Solver> solvers_;
  Vec x_, z_, last_x_phys_, last_tau_, q_in_, v_in_;
  double* in_ = nullptr;
  double* out_ = nullptr;
  double* state_ = nullptr;
  nb::ndarray<double, nb::ndim<1>, nb::c_contig, nb::device::cpu> in_handle_, out_handle_,
      state_handle_;

  void write_result(const Vec& tau, const Eigen::Matrix<double, 2, 3, Eigen::RowMajor>& force,
                    const Vec& v_dot) {
    double* out = out_;
    for (Eigen::Index i = 0; i < tau.size(); ++i) *out++ = tau[i];
    for (int i = 0; i < 6; ++i) *out++ = force.data()[i];
    for (Eigen::Index i = 0; i < v_dot.size(); ++i) *out++ = v_dot[i];
  }
  int last_key_ = -1;
  long n_init_ = 0, n_timeouts_ = 0;
  double t_assembly_ = 0, t_solver_ = 0;
};

NB_MODULE(_tick, m) {
  m.doc() = "The compiled whole-body control tick of bid_wbc (see bid_wbc.wbc.compiled).";
  m.attr("PINOCCHIO_VERSION") = bid_wbc_tick::pinocchio_version();
  m.attr("PROXSUITE_VERSION") = bid_wbc_tick::proxsuite_version();
  m.attr("EIGEN_VERSION") = std::to_string(EIGEN_WORLD_VERSION) + "." +
                            std::to_string(EIGEN_MAJOR_VERSION) + "." +
                            std::to_string(EIGEN_MINOR_VERSION);
  m.attr("FORCE_LIMIT") = FORCE_LIMIT;
  m.attr("FRICTION") = FRICTION;
  m.attr("TORQUE_LIMIT") = TORQUE_LIMIT;
  nb::class_<Tick>(m, "Tick")
      .def(nb::init<const std::string&, double, int,
                    const std::vector<std::tuple<long, bool, bool>>&, int, const std::vector<int>&,
                    const std::vector<std::tuple<int, bool, int, std::vector<int>,
                                                 std::vector<double>, double, double>>&,
                    double, const Eigen::VectorXd&, const Eigen::VectorXd&,
                    const std::vector<int>&, const std::vector<double>&,
                    const std::vector<double>&, const std::vector<double>&,
                    const std::vector<double>&, const std::vector<double>&, double, long,
                    double>())
      .def("update", &Tick::update, "q"_a, "v"_a)
      .def("update_bound", &Tick::update_bound, "q"_a, "v"_a)
      .def("bind", &Tick::bind, "input"_a, "output"_a, "state"_a)
      .def("q", &Tick::q)
      .def("v", &Tick::v)
      .def("com", &Tick::com)
      .def("com_velocity", &Tick::com_velocity)
      .def("frame_position", &Tick::frame_position)
      .def("frame_rotation", &Tick::frame_rotation)
      .def("frame_velocity", &Tick::frame_velocity)
      .def("solve", &Tick::solve)
      .def("problem", &Tick::problem)
      .def("last_x", &Tick::last_x)
      .def("timings", &Tick::timings)
      .def_prop_ro("n_init", &Tick::n_init)
      .def_prop_ro("n_timeouts", &Tick::n_timeouts);
}
