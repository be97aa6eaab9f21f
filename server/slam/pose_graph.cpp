#include "slam/pose_graph.h"

#include <ceres/ceres.h>

#include <array>
#include <stdexcept>

namespace semap::slam {
namespace {

// Storage per keyframe: translation (3), quaternion (x, y, z, w: Eigen's order), log scale.
struct PoseBlock {
  std::array<double, 3> translation;
  std::array<double, 4> rotation;
  std::array<double, 1> log_scale;
};

PoseBlock toBlock(const Sim3& s) {
  const Eigen::Quaterniond& q = s.rotation();
  return {{s.translation().x(), s.translation().y(), s.translation().z()},
          {q.x(), q.y(), q.z(), q.w()},
          {std::log(s.scale())}};
}

Sim3 fromBlock(const PoseBlock& b) {
  const Eigen::Quaterniond q(b.rotation[3], b.rotation[0], b.rotation[1], b.rotation[2]);
  return Sim3(q, Eigen::Vector3d(b.translation[0], b.translation[1], b.translation[2]),
              std::exp(b.log_scale[0]));
}

// Residual of one edge: the error transform E = measured^-1 * (world_from_a^-1 * world_from_b)
// written as (translation, 2 * quaternion vector, log scale), which equals E's Sim3
// logarithm to first order, divided by the edge's standard deviations.
struct Sim3EdgeCost {
  Sim3EdgeCost(const Sim3& measured, const PoseGraphEdge& edge)
      : inverse_measured(measured.inverse()), edge_(edge) {}

  template <typename T>
  bool operator()(const T* ta, const T* qa, const T* sa, const T* tb, const T* qb, const T* sb,
                  T* residual) const {
    using Quaternion = Eigen::Quaternion<T>;
    using Vector3 = Eigen::Matrix<T, 3, 1>;
    const Quaternion rot_a(qa[3], qa[0], qa[1], qa[2]), rot_b(qb[3], qb[0], qb[1], qb[2]);
    const Vector3 trans_a(ta[0], ta[1], ta[2]), trans_b(tb[0], tb[1], tb[2]);
    const T scale_a = ceres::exp(sa[0]), scale_b = ceres::exp(sb[0]);
    // a_from_b = world_from_a^-1 * world_from_b.
    const Quaternion inv_rot_a = rot_a.conjugate();
    const Quaternion rot_ab = inv_rot_a * rot_b;
    const Vector3 trans_ab = (inv_rot_a * (trans_b - trans_a)) / scale_a;
    const T scale_ab = scale_b / scale_a;
    // E = inverse_measured * a_from_b.
    const Quaternion m_rot = inverse_measured.rotation().cast<T>();
    const Vector3 m_trans = inverse_measured.translation().cast<T>();
    const T m_scale = T(inverse_measured.scale());
    const Quaternion e_rot = m_rot * rot_ab;
    const Vector3 e_trans = m_scale * (m_rot * trans_ab) + m_trans;
    const T e_log_scale = ceres::log(m_scale * scale_ab);
    const T sign = e_rot.w() < T(0) ? T(-1) : T(1);
    for (int k = 0; k < 3; ++k) {
      residual[k] = e_trans[k] / T(edge_.sigma_translation);
      residual[3 + k] = T(2) * sign * e_rot.vec()[k] / T(edge_.sigma_rotation);
    }
    residual[6] = e_log_scale / T(edge_.sigma_scale);
    return true;
  }

  Sim3 inverse_measured;
  PoseGraphEdge edge_;
};

}  // namespace

PoseGraphSummary optimisePoseGraph(std::map<int, Sim3>& poses,
                                   const std::vector<PoseGraphEdge>& edges, int fixed,
                                   int max_iterations) {
  std::map<int, PoseBlock> blocks;
  for (const auto& [id, pose] : poses) blocks[id] = toBlock(pose);
  ceres::Problem problem;
  for (const PoseGraphEdge& e : edges) {
    if (!blocks.count(e.a) || !blocks.count(e.b))
      throw std::invalid_argument("pose graph: edge to an unknown keyframe");
    PoseBlock& a = blocks[e.a];
    PoseBlock& b = blocks[e.b];
    auto* cost = new ceres::AutoDiffCostFunction<Sim3EdgeCost, 7, 3, 4, 1, 3, 4, 1>(
        new Sim3EdgeCost(e.a_from_b, e));
    problem.AddResidualBlock(cost, nullptr, a.translation.data(), a.rotation.data(),
                             a.log_scale.data(), b.translation.data(), b.rotation.data(),
                             b.log_scale.data());
  }
  for (auto& [id, block] : blocks) {
    if (!problem.HasParameterBlock(block.rotation.data())) continue;
    problem.SetManifold(block.rotation.data(), new ceres::EigenQuaternionManifold);
    if (id == fixed) {
      problem.SetParameterBlockConstant(block.translation.data());
      problem.SetParameterBlockConstant(block.rotation.data());
      problem.SetParameterBlockConstant(block.log_scale.data());
    }
  }
  PoseGraphSummary summary;
  if (problem.NumResidualBlocks() == 0) return summary;
  ceres::Solver::Options options;
  options.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
  options.max_num_iterations = max_iterations;
  options.num_threads = 1;  // deterministic
  options.logging_type = ceres::SILENT;
  ceres::Solver::Summary ceres_summary;
  ceres::Solve(options, &problem, &ceres_summary);
  summary.initial_cost = ceres_summary.initial_cost;
  summary.final_cost = ceres_summary.final_cost;
  summary.iterations = static_cast<int>(ceres_summary.iterations.size());
  for (auto& [id, pose] : poses) pose = fromBlock(blocks[id]);
  return summary;
}

}  // namespace semap::slam
