#pragma once
// Fixed-size Eigen types used across Gannet. Fixed sizes keep every real-time path free of
// heap allocation; see math/frames.hpp for what the components of each vector mean.

#include <Eigen/Core>

namespace gannet::math {

using Vec2 = Eigen::Vector2d;
using Vec3 = Eigen::Vector3d;
using Mat2 = Eigen::Matrix2d;
using Mat3 = Eigen::Matrix3d;
using Vec4 = Eigen::Vector4d;
using Mat4 = Eigen::Matrix4d;

template <int N>
using Vec = Eigen::Matrix<double, N, 1>;
template <int R, int C>
using Mat = Eigen::Matrix<double, R, C>;

}  // namespace gannet::math
