// Cereal support for fixed-size Eigen matrices and vectors, so actor states and messages can hold
// Eigen::Vector3d and friends and still be saved (and digested) field by field.
#pragma once

#include <Eigen/Core>
#include <cereal/cereal.hpp>

namespace cereal {

template <class Archive, class S, int R, int C, int O, int MR, int MC>
requires(R != Eigen::Dynamic &&
         C != Eigen::Dynamic) void serialize(Archive& ar, Eigen::Matrix<S, R, C, O, MR, MC>& m) {
  for (Eigen::Index i = 0; i < m.size(); ++i) ar(m.data()[i]);
}

}  // namespace cereal
