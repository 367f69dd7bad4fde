// Saving vectors of trivially copyable records as one block of bytes, so a cell's state is
// saved and restored by a size and a memcpy, not record by record.
#pragma once

#include <cereal/cereal.hpp>
#include <type_traits>
#include <vector>

namespace uavwarp::uav {

template <class A, class T>
void save_pod(A& ar, const std::vector<T>& v) {
  static_assert(std::is_trivially_copyable_v<T>);
  ar(cereal::make_size_tag(static_cast<cereal::size_type>(v.size())));
  ar(cereal::binary_data(v.data(), v.size() * sizeof(T)));
}

template <class A, class T>
void load_pod(A& ar, std::vector<T>& v) {
  cereal::size_type n = 0;
  ar(cereal::make_size_tag(n));
  v.resize(static_cast<std::size_t>(n));
  ar(cereal::binary_data(v.data(), v.size() * sizeof(T)));
}

template <class A, class T>
void pod(A& ar, const T& x) {
  static_assert(std::is_trivially_copyable_v<T>);
  ar(cereal::binary_data(&x, sizeof(T)));
}
template <class A, class T>
void pod_in(A& ar, T& x) {
  ar(cereal::binary_data(&x, sizeof(T)));
}

}  // namespace uavwarp::uav
