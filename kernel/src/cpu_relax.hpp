#pragma once

// A hint to the core that this thread is spinning: on x86 it saves power and frees the sibling
// hyperthread, and it keeps a spin loop from flooding the memory system with loads.

namespace uavwarp::detail {

inline void cpu_relax() noexcept {
#if defined(__x86_64__) || defined(__i386__)
  __builtin_ia32_pause();
#elif defined(__aarch64__)
  asm volatile("yield" ::: "memory");
#endif
}

}  // namespace uavwarp::detail
