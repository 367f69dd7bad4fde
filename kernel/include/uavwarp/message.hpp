// What a model's message type must provide, and how the kernel digests its content.
//
//   struct Bid {
//     static constexpr uavwarp::MsgType kType = 3;
//     double cost; std::uint32_t target;
//     template <class A> void serialize(A& a) { a(cost, target); }  // padding: digest by fields
//   };
//
// Messages are trivially copyable (they are copied into pooled event storage, never allocated
// per event). Their digest feeds the fingerprint, so it must not read padding bytes: a type
// with a Cereal serialize() is digested field by field, a type without padding
// (std::has_unique_object_representations) byte by byte, and a type may opt into raw bytes with
// `static constexpr bool kDigestBytes = true;` when it knows it has no padding (doubles only).
#pragma once

#include <cereal/cereal.hpp>
#include <concepts>
#include <type_traits>

#include "uavwarp/digest.hpp"
#include "uavwarp/event.hpp"

namespace uavwarp {

// A Cereal output archive that feeds every arithmetic field into a Digest, skipping padding.
class DigestArchive : public cereal::OutputArchive<DigestArchive, cereal::AllowEmptyClassElision> {
 public:
  DigestArchive() : OutputArchive(this) {}
  void add_bytes(const void* p, std::size_t n) {
    digest.add_bytes({static_cast<const std::byte*>(p), n});
  }
  Digest digest;
};

template <class T>
requires std::is_arithmetic_v<T>
void CEREAL_SAVE_FUNCTION_NAME(DigestArchive& ar, const T& t) {
  if constexpr (std::is_floating_point_v<T>)
    ar.digest.add(static_cast<double>(t));
  else
    ar.digest.add(static_cast<std::uint64_t>(t));
}
template <class T>
void CEREAL_SERIALIZE_FUNCTION_NAME(DigestArchive& ar, cereal::NameValuePair<T>& t) {
  ar(t.value);
}
template <class T>
void CEREAL_SERIALIZE_FUNCTION_NAME(DigestArchive& ar, cereal::SizeTag<T>& t) {
  ar(t.size);
}
template <class T>
void CEREAL_SAVE_FUNCTION_NAME(DigestArchive& ar, const cereal::BinaryData<T>& bd) {
  ar.add_bytes(bd.data, static_cast<std::size_t>(bd.size));
}

template <class M>
concept CerealSavable = cereal::traits::is_output_serializable<M, DigestArchive>::value;

template <class M>
concept Message = std::is_trivially_copyable_v<M> && requires {
  { M::kType } -> std::convertible_to<MsgType>;
} &&(alignof(M) <= kPayloadAlign);

template <class M>
std::uint64_t message_digest(const M& m) {
  if constexpr (std::is_empty_v<M>) {
    return 0;
  } else if constexpr (CerealSavable<M>) {
    DigestArchive ar;
    ar(m);
    return ar.digest.value();
  } else if constexpr (std::has_unique_object_representations_v<M> ||
                       requires { requires M::kDigestBytes; }) {
    Digest d;
    d.add_bytes({reinterpret_cast<const std::byte*>(&m), sizeof(M)});
    return d.value();
  } else {
    static_assert(sizeof(M) == 0,
                  "message type may have padding or floating-point members: give it a Cereal "
                  "serialize() (or kDigestBytes = true if it has no padding) so its fingerprint "
                  "is deterministic");
    return 0;
  }
}

}  // namespace uavwarp
